"""Physics of the example plug-in (examples/towed_wheel, loaded from the source tree).

Its closed-form Hopf boundary is re-derived here: sympy linearises the equations written in the
package README, Routh–Hurwitz on the cubic gives the boundary, and both are checked against the
numerical eigenvalues of the model's own CasADi Jacobian, the project's Hopf solver and the
nonlinear simulation (supercritical birth without friction, coexisting attractors with it).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from dynamics import KMH
from dynamics.linear import find_hopf_points
from dynamics.sweep import run_sweep
from tests.support.plugin import example_package

NAMES = ("J", "k", "c", "e", "sigma", "C_alpha", "Fz", "mu", "M", "sigma_r")


@pytest.fixture(scope="module")
def pkg():
    return example_package()


@pytest.fixture(scope="module")
def tw(pkg):
    return pkg.MODEL


@pytest.fixture(scope="module")
def boundary():
    """(A, coefficients, Hurwitz Δ2, speed symbol, parameter symbols) from the README equations."""
    J, k, c, e, s, C, Fz, mu, M, sr = sp.symbols(" ".join(NAMES), positive=True)
    v, lam = sp.symbols("v lambda")
    psi, w, al = sp.symbols("psi w alpha")
    fy = mu * Fz * sp.tanh(C * al / (mu * Fz))
    f = sp.Matrix(
        [
            w,
            (-k * psi - c * w - e * fy - M * sp.tanh(sr * w)) / J,
            (v * (sp.sin(psi) - al * sp.cos(psi)) + e * w) / s,
        ]
    )
    A = f.jacobian([psi, w, al]).subs({psi: 0, w: 0, al: 0})
    poly = sp.Poly(sp.expand((lam * sp.eye(3) - A).det() * J * s), lam)
    a3, a2, a1, a0 = poly.all_coeffs()
    syms = dict(zip(NAMES, (J, k, c, e, s, C, Fz, mu, M, sr)))
    return A, (a3, a2, a1, a0), sp.expand(a2 * a1 - a3 * a0), v, syms


def _subs(syms, values, friction_off=True):
    out = {syms[n]: values[n] for n in NAMES}
    if friction_off:
        out[syms["M"]] = 0.0
    return out


def _rh_speeds(boundary, values):
    """Positive real roots in v of Δ2(v) = a2 a1 − a3 a0 = 0 (friction excluded), sorted."""
    _, _, delta, v, syms = boundary
    roots = sp.Poly(delta.subs(_subs(syms, values)), v).nroots(n=30)
    return sorted(float(sp.re(r)) for r in roots if abs(sp.im(r)) < 1e-20 and sp.re(r) > 0)


def _abscissa(tw, ps, v):
    return np.linalg.eigvals(np.asarray(tw.jac_x(np.zeros(3), tw.pvec(ps, v)))).real.max()


def test_model_jacobian_is_the_linearisation_of_the_written_equations(tw, boundary):
    A, *_, v, syms = boundary
    rng = np.random.default_rng(5)
    for _ in range(6):
        ps = tw.param_set({s.name: rng.uniform(s.lo, s.hi) for s in tw.params})
        speed = rng.uniform(0.0, 60.0)
        want = np.array(A.subs({**_subs(syms, ps.values, False), v: speed}), dtype=float)
        got = np.asarray(tw.jac_x(np.zeros(3), tw.pvec(ps, speed)))
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_characteristic_polynomial_and_hurwitz_boundary_in_closed_form(pkg, boundary):
    """sympy's cubic equals the README's a3..a0, and Δ2 = a2 a1 − a3 a0 is the README's quadratic."""
    _, (a3, a2, a1, a0), delta, v, s = boundary
    J, k, c, e, sig, C = (s[n] for n in ("J", "k", "c", "e", "sigma", "C_alpha"))
    readme = (J * sig, c * sig + J * v, c * v + C * e**2 + k * sig, v * (k + C * e))
    for got, want in zip((a3, a2, a1, a0), readme):
        assert sp.simplify(got.subs(s["M"], 0) - want) == 0
    quadratic = (
        J * c * v**2 + (c**2 * sig + J * C * e * (e - sig)) * v + c * sig * (C * e**2 + k * sig)
    )
    assert sp.simplify(delta.subs(s["M"], 0) - quadratic) == 0
    ps = {n: 0.5 + i for i, n in enumerate(("J", "k", "c", "e", "sigma", "C_alpha"))}
    ps.update(Fz=1.0, mu=1.0, M=0.0, sigma_r=1.0)
    assert pkg.characteristic_coefficients(ps, 3.0) == pytest.approx(
        [float(x.subs({**_subs(s, ps), v: 3.0})) for x in (a3, a2, a1, a0)], rel=1e-14
    )


def test_closed_form_speeds_are_where_the_eigenvalues_cross(pkg, tw, boundary):
    ps = tw.param_set().copy(M=0.0)
    hopf = pkg.hopf_speeds(ps.values)
    assert [h[0] for h in hopf] == pytest.approx(_rh_speeds(boundary, ps.values), rel=1e-12)
    (v1, w1), (v2, w2) = hopf
    assert 20 * KMH < v1 < v2 < 120 * KMH  # the reference wheel shimmies inside the default range
    for vh, om in hopf:
        lam = np.linalg.eigvals(np.asarray(tw.jac_x(np.zeros(3), tw.pvec(ps, vh))))
        crit = lam[np.argmax(lam.imag)]
        assert abs(crit.real) < 1e-9 * abs(crit) and crit.imag == pytest.approx(om, rel=1e-12)
    assert _abscissa(tw, ps, 0.97 * v1) < 0 < _abscissa(tw, ps, 1.03 * v1)
    assert _abscissa(tw, ps, 0.97 * v2) > 0 > _abscissa(tw, ps, 1.03 * v2)


def test_closed_form_over_random_wheels(pkg, tw):
    """Random wheels: unstable exactly between the closed-form speeds (numerical spectra)."""
    rng = np.random.default_rng(2024)
    grid = np.linspace(0.2, 150.0, 300)
    seen = 0
    for _ in range(60):
        ps = tw.param_set(
            {
                "J": rng.uniform(0.2, 5.0),
                "k": rng.uniform(0.0, 5000.0),
                "c": rng.uniform(0.5, 60.0),
                "e": rng.uniform(0.01, 0.4),
                "sigma": rng.uniform(0.1, 1.0),
                "C_alpha": 10 ** rng.uniform(3.5, 5.5),
                "M": 0.0,
            }
        )
        hopf = [v for v, _ in pkg.hopf_speeds(ps.values)]
        unstable = np.array([_abscissa(tw, ps, v) > 1e-9 for v in grid])
        inside = np.zeros_like(unstable)
        if hopf:
            seen += 1
            inside = (grid > hopf[0]) & (grid < hopf[1])
        near = np.zeros_like(unstable)
        for vh in hopf:
            near |= np.abs(grid - vh) < 1e-3 * vh
        assert np.array_equal(unstable[~near], inside[~near]), ps.values
    assert seen >= 10  # the sample covers wheels that shimmy


def test_project_hopf_solver_finds_the_closed_form(pkg, tw):
    """dynamics.linear (Newton on the augmented system) reproduces both speeds to its 1e-11
    tolerance; friction included (M σ_r of extra damping) there is no Hopf point at all."""
    ps = tw.param_set()
    found = find_hopf_points(tw, ps, 0.05, 150 * KMH, friction="excluded")
    want = pkg.hopf_speeds(ps.values)
    assert [h.speed for h in found] == pytest.approx([v for v, _ in want], rel=1e-9)
    assert [h.omega for h in found] == pytest.approx([w for _, w in want], rel=1e-9)
    assert [h.direction for h in found] == ["stability_lost", "stability_regained"]
    assert pkg.hopf_speeds(ps.values, friction="included") == []
    assert find_hopf_points(tw, ps, 0.05, 150 * KMH, friction="included") == []


def test_supercritical_without_friction_coexistence_with_it(pkg, tw):
    """M = 0: shimmy only between the Hopf speeds, growing like √(v − v1) from zero and the same
    for every excitation (supercritical). M > 0: straight running stays stable, yet a large
    excitation ends on a shimmy cycle (coexisting attractors); lower adhesion shrinks it."""
    ps0 = tw.param_set({"M": 0.0})
    (v1, _), (v2, _) = pkg.hopf_speeds(ps0.values)
    v1k, v2k = v1 / KMH, v2 / KMH
    speeds = [v1k - 5, v1k + 1, v1k + 4, 60.0, v2k + 5]
    rep = run_sweep(tw, ps0, speeds, (0.5, 10.0))
    amp = np.array(rep.amplitude_deg["psi"], dtype=float)
    assert np.all(np.array(rep.converged))
    assert amp[0].max() < 1e-2 and amp[-1].max() < 1e-2
    assert np.all(amp[1:4] > 0.3) and np.allclose(amp[:, 0], amp[:, 1], rtol=2e-3, atol=1e-3)
    ratio = amp[2, 0] / amp[1, 0]
    assert ratio == pytest.approx(math.sqrt(4.0), rel=0.2)  # amplitude ~ √(v − v1) near v1
    rep_m = run_sweep(tw, tw.param_set(), [60.0], (0.5, 10.0))
    small, large = rep_m.amplitude_deg["psi"][0]
    assert small < 1e-2 < 1.0 < large
    low = run_sweep(tw, tw.param_set({"mu": 0.4}), [60.0], (10.0,)).amplitude_deg["psi"][0][0]
    assert 0.0 < low < large
