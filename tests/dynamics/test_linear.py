"""Tests of dynamics.linear: Lyapunov coefficients against analytic values, Hopf points of toy
systems with known answers, the dual-axle model against its spec, and the normal-form amplitude
against simulation.

Convention used for analytic values (derived here, not taken from the code): for the real form
(x, y) = (Re u, Im u) of u' = (λ + iω)u + (α + iβ)|u|²u the eigenvector of A = [[0, −ω], [ω, 0]]
for iω is q ∝ (1, −i). Kuznetsov's normalisation ⟨q, q⟩ = 1 gives q = (1, −i)/√2, hence
x = z q + z̄ q̄ means u = √2 z and z' = iωz + 2(α + iβ)|z|²z: c1 = 2(α + iβ), l1 = Re c1/ω = 2α/ω.
For a general planar system x' = −ωy + f, y' = ωx + g the Guckenheimer–Holmes coefficient
a (their eq. 3.4.11) is Re c1 in the coordinate u = x + iy, so again l1 = 2a/ω.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
import sympy as sp
from scipy.optimize import brentq

from dynamics import KMH, get_model
from dynamics.errors import ParameterError
from dynamics.linear import (
    eigenvalues,
    find_hopf_points,
    first_lyapunov_coefficient,
    hopf_margin,
    small_cycle_amplitude,
    spectral_abscissa,
    stacked_eigvals,
)
from dynamics.model import Model
from dynamics.params import ParamSpec
from dynamics.simulate import steady_state
from tests.support.toy_models import planar_model


# --------------------------------------------------------------------------- helpers
def toy_model(rhs, params: dict[str, float], friction: tuple[str, ...] = ()) -> Model:
    """Unregistered 2-state Model; rhs(x, p, v) -> [x1', x2']."""
    specs = tuple(ParamSpec(k, "-", v, -1e3, 1e3, k) for k, v in params.items())
    names = ("x1", "x2")
    return planar_model(
        "toy",
        "toy",
        specs,
        rhs,
        states=names,
        excitation=lambda a, ps: np.full(2, a),
        friction_params=friction,
    )


def planar(fexpr, gexpr, omega):
    """CasADi f(x, p) of x' = −ωy + f(x, y), y' = ωx + g(x, y) from sympy expressions."""
    xs, ys = sp.symbols("x y")
    X = ca.SX.sym("X", 2)
    P = ca.SX.sym("P", 1)
    to_ca = sp.lambdify((xs, ys), [fexpr(xs, ys), gexpr(xs, ys)], modules=[{"exp": ca.exp}])
    fv, gv = to_ca(X[0], X[1])
    rhs = ca.vertcat(-omega * X[1] + fv, omega * X[0] + gv)
    return ca.Function("planar", [X, P], [rhs])


def gh_coefficient(fexpr, gexpr, omega) -> float:
    """Guckenheimer–Holmes (3.4.11) cubic coefficient a at (0, 0), by sympy differentiation."""
    x, y = sp.symbols("x y")
    f, g = fexpr(x, y), gexpr(x, y)

    def d(e, *v):
        return float(sp.diff(e, *v).subs({x: 0, y: 0}))

    a = (d(f, x, x, x) + d(f, x, y, y) + d(g, x, x, y) + d(g, y, y, y)) / 16.0
    a += (
        d(f, x, y) * (d(f, x, x) + d(f, y, y))
        - d(g, x, y) * (d(g, x, x) + d(g, y, y))
        - d(f, x, x) * d(g, x, x)
        + d(f, y, y) * d(g, y, y)
    ) / (16.0 * omega)
    return a


# --------------------------------------------------------------------------- Lyapunov coefficient
@pytest.mark.parametrize(
    "alpha, beta, omega", [(-1.0, 0.5, 1.0), (0.3, -2.0, 2.5), (-0.05, 0.0, 13.0), (2.0, 1.0, 0.4)]
)
def test_lyapunov_normal_form(alpha, beta, omega):
    def f(x, y):
        return (alpha * x - beta * y) * (x**2 + y**2)

    def g(x, y):
        return (beta * x + alpha * y) * (x**2 + y**2)

    fun = planar(f, g, omega)
    l1 = first_lyapunov_coefficient(fun, np.zeros(2), np.zeros(1), omega)
    assert l1 == pytest.approx(2.0 * alpha / omega, rel=1e-10)
    assert np.sign(l1) == np.sign(alpha)
    # any scaling/phase of given eigenvectors is renormalised to the same convention
    q = 3.0 * np.exp(0.7j) * np.array([1.0, -1.0j])
    padj = np.array([1.0, -1.0j]) * (0.2 - 0.5j)
    l1b = first_lyapunov_coefficient(fun, np.zeros(2), np.zeros(1), omega, q=q, p_adj=padj)
    assert l1b == pytest.approx(l1, rel=1e-12)


@pytest.mark.parametrize("omega", [1.0, 3.3])
def test_lyapunov_with_quadratic_terms_matches_guckenheimer_holmes(omega):
    # quadratic terms contribute through both B-terms of Kuznetsov's formula
    def f(x, y):
        return 0.7 * x**2 - 1.1 * x * y + 0.4 * y**2 - 0.3 * x**3 + 0.2 * x * y**2

    def g(x, y):
        return -0.5 * x**2 + 0.9 * x * y + 0.6 * y**2 + 0.1 * x**2 * y - 0.8 * y**3

    fun = planar(f, g, omega)
    a = gh_coefficient(f, g, omega)
    l1 = first_lyapunov_coefficient(fun, np.zeros(2), np.zeros(1), omega)
    assert abs(a) > 0.05
    assert l1 == pytest.approx(2.0 * a / omega, rel=1e-9)


def test_lyapunov_generic_equilibrium_and_smooth_nonpolynomial():
    # shifted equilibrium and transcendental terms: x' = −ω(y−1) + sin(x)−x, y' = ωx + (y−1)³
    omega = 2.0

    def f(x, y):
        return sp.sin(x) - x if isinstance(x, sp.Basic) else ca.sin(x) - x

    def g(x, y):
        return y**3

    a = gh_coefficient(f, g, omega)  # f_xxx = −1, g_yyy = 6
    assert a == pytest.approx(5.0 / 16.0)
    X, P = ca.SX.sym("X", 2), ca.SX.sym("P", 1)
    y = X[1] - P[0]
    fun = ca.Function(
        "F", [X, P], [ca.vertcat(-omega * y + ca.sin(X[0]) - X[0], omega * X[0] + y**3)]
    )
    l1 = first_lyapunov_coefficient(fun, np.array([0.0, 1.0]), np.array([1.0]), omega)
    assert l1 == pytest.approx(2.0 * a / omega, rel=1e-10)


def test_lyapunov_rejects_bad_omega():
    fun = planar(lambda x, y: x**3, lambda x, y: 0 * x, 1.0)
    with pytest.raises(ParameterError):
        first_lyapunov_coefficient(fun, np.zeros(2), np.zeros(1), -1.0)


# --------------------------------------------------------------------------- toy Hopf points
V0, V1, K0, K1, A = 3.7, 12.3, 4.0, 0.5, 0.8


def rayleigh(x, p, v):
    """x'' − [(v − v0)(v1 − v) − M] x' + a x² x' + (k0 + k1 v) x = 0; friction param M."""
    mu = (v - p["v0"]) * (p["v1"] - v) - p["M"]
    return [x[1], -(p["k0"] + p["k1"] * v) * x[0] + mu * x[1] - p["a"] * x[0] ** 2 * x[1]]


RAYLEIGH = toy_model(
    rayleigh, {"v0": V0, "v1": V1, "k0": K0, "k1": K1, "a": A, "M": 0.5}, friction=("M",)
)


def test_toy_hopf_points_located_precisely():
    hs = find_hopf_points(RAYLEIGH, None, 0.1, 20.0, n_grid=41)
    assert [h.converged for h in hs] == [True, True]
    for h, v, direction in zip(hs, (V0, V1), ("stability_lost", "stability_regained")):
        assert h.speed == pytest.approx(v, abs=1e-10)
        assert h.speed_kmh == pytest.approx(v * 3.6, abs=1e-9)
        assert h.omega == pytest.approx(math.sqrt(K0 + K1 * v), rel=1e-12)
        assert h.frequency_hz == pytest.approx(h.omega / (2 * math.pi))
        assert h.direction == direction
        assert h.kind == "supercritical" and h.first_lyapunov < 0
        assert h.other_unstable == 0
        # Re λ = μ(v)/2  =>  d Re λ / dv = (v0 + v1 − 2v)/2
        assert h.dre_dv == pytest.approx((V0 + V1 - 2 * v) / 2, rel=1e-9)
        assert h.friction == "excluded"


def test_toy_friction_included_shifts_hopf_points():
    # (v − v0)(v1 − v) = M  =>  v = mid ± sqrt(half² − M)
    mid, half, m = (V0 + V1) / 2, (V1 - V0) / 2, 0.5
    hs = find_hopf_points(RAYLEIGH, None, 0.1, 20.0, friction="included", n_grid=41)
    assert [h.speed for h in hs] == pytest.approx(
        [mid - math.sqrt(half**2 - m), mid + math.sqrt(half**2 - m)], abs=1e-10
    )
    assert all(h.friction == "included" for h in hs)


def test_toy_small_cycle_amplitude_matches_averaging():
    # averaging: energy balance μ<x'²> = a<x² x'²> gives r² = 4μ/a for x = r cos(ωt)
    (h0, h1) = find_hopf_points(RAYLEIGH, None, 0.1, 20.0, n_grid=41)
    for h, dv in ((h0, 1e-5), (h1, -1e-5)):
        v = h.speed + dv
        mu = (v - V0) * (V1 - v)
        amp = small_cycle_amplitude(h, v)
        r = 2.0 * math.sqrt(mu / A)
        assert amp[0] == pytest.approx(r, rel=1e-4)
        assert amp[1] == pytest.approx(r * h.omega, rel=1e-4)
        # no small cycle on the stable side
        assert small_cycle_amplitude(h, h.speed - dv) is None


def normal_form_model(alpha, quintic=0.0, c=0.0, b=0.0, omega=2.0):
    """λ = v − v0; x' = λx − ωy + c x² + b x y + (αx)(x²+y²) + quintic x r⁴, y' = ... (rotated)."""

    def rhs(x, p, v):
        lam, r2 = v - p["v0"], x[0] ** 2 + x[1] ** 2
        return [
            lam * x[0]
            - omega * x[1]
            + c * x[0] ** 2
            + b * x[0] * x[1]
            + alpha * x[0] * r2
            + quintic * x[0] * r2**2,
            omega * x[0] + lam * x[1] + alpha * x[1] * r2 + quintic * x[1] * r2**2,
        ]

    return toy_model(rhs, {"v0": 1.5})


@pytest.mark.parametrize("alpha, kind", [(-0.4, "supercritical"), (0.25, "subcritical")])
def test_normal_form_kind_and_exact_amplitude(alpha, kind):
    (h,) = find_hopf_points(normal_form_model(alpha), None, 0.0, 4.0, n_grid=21)
    assert h.speed == pytest.approx(1.5, abs=1e-12) and h.omega == pytest.approx(2.0, rel=1e-12)
    assert h.kind == kind
    assert h.first_lyapunov == pytest.approx(2 * alpha / 2.0, rel=1e-10)
    # exact cycle of the normal form: r² = −λ/α on the side where it exists
    dv = 0.01 if alpha < 0 else -0.01
    amp = small_cycle_amplitude(h, 1.5 + dv)
    assert amp == pytest.approx([math.sqrt(-dv / alpha)] * 2, rel=1e-9)


def test_bautin_degenerate():
    # cubic coefficient zero, quintic nonzero
    (h,) = find_hopf_points(normal_form_model(0.0, quintic=-1.0), None, 0.0, 4.0, n_grid=21)
    assert h.converged and h.kind == "degenerate" and abs(h.first_lyapunov) < 1e-12
    assert small_cycle_amplitude(h, 1.6) is None
    # cubic coefficient cancelled by quadratic terms: GH a = α + bc/(8ω) = 0
    c, b, om = 0.9, -0.6, 2.0
    alpha0 = -b * c / (8 * om)

    def f(x, y):
        return c * x**2 + b * x * y + alpha0 * x * (x**2 + y**2)

    def g(x, y):
        return alpha0 * y * (x**2 + y**2)

    assert gh_coefficient(f, g, om) == pytest.approx(0.0, abs=1e-15)
    (h,) = find_hopf_points(
        normal_form_model(alpha0, c=c, b=b, omega=om), None, 0.0, 4.0, n_grid=21
    )
    assert h.converged and h.kind == "degenerate" and abs(h.first_lyapunov) < 1e-12
    # ... while a small detuning of the cubic term is detected: a = −1e-3
    model = normal_form_model(alpha0 - 1e-3, c=c, b=b, omega=om)
    (h,) = find_hopf_points(model, None, 0.0, 4.0, n_grid=21)
    assert h.kind == "supercritical"
    assert h.first_lyapunov == pytest.approx(2 * -1e-3 / om, rel=1e-6)


def test_newton_failure_is_reported_not_raised():
    # brackets where the pair is complex at both nodes; one Newton step cannot converge
    hs = [
        *find_hopf_points(RAYLEIGH, None, 3.3, 4.0, n_grid=2, max_iter=1),
        *find_hopf_points(RAYLEIGH, None, 12.0, 12.7, n_grid=2, max_iter=1),
    ]
    assert len(hs) == 2
    for h in hs:
        assert not h.converged and "Newton failed" in h.message
        assert h.first_lyapunov is None and h.kind is None and h.dre_dv is None
        assert all(math.isfinite(x) for x in (h.speed, h.speed_kmh, h.omega, h.frequency_hz))
        assert small_cycle_amplitude(h, h.speed + 0.1) is None
    assert [h.direction for h in hs] == ["stability_lost", "stability_regained"]
    # the same brackets with the default iteration cap converge
    assert find_hopf_points(RAYLEIGH, None, 3.3, 4.0, n_grid=2)[0].converged


def test_bad_arguments():
    with pytest.raises(ParameterError):
        eigenvalues(RAYLEIGH, None, [1.0], friction="partly")
    with pytest.raises(ParameterError):
        find_hopf_points(RAYLEIGH, None, 5.0, 1.0)
    with pytest.raises(ParameterError):
        hopf_margin(RAYLEIGH, None, [])


# --------------------------------------------------------------------------- dual-axle model
@pytest.fixture(scope="module")
def dual():
    m = get_model("dual_axle_9dof")
    ps = m.param_set()
    return m, ps, find_hopf_points(m, ps, 1.0 * KMH, 150.0 * KMH, n_grid=150)


def _abscissa_numpy(m, ps, v):
    """Second path for the algorithm (not for the equations): the model's own jac_x Function
    and numpy eigenvalues, M = 0."""
    p = m.pvec(ps.copy(M=0.0), v)
    return np.linalg.eigvals(np.asarray(m.jac_x(np.zeros(m.nx), p)))


def test_dual_axle_hopf_points_friction_excluded(dual):
    m, ps, hs = dual
    assert all(h.converged for h in hs)
    primary = [h for h in hs if h.other_unstable == 0]  # straight running changes stability
    assert [round(h.speed_kmh, 2) for h in primary] == pytest.approx([7.47, 118.55], abs=0.01)
    assert [h.frequency_hz for h in primary] == pytest.approx([1.35, 2.40], abs=0.005)
    assert [h.direction for h in primary] == ["stability_lost", "stability_regained"]
    for h in primary:
        assert isinstance(h.first_lyapunov, float) and math.isfinite(h.first_lyapunov)
        assert h.kind in ("supercritical", "subcritical", "degenerate")
    # any other Hopf points occur while straight running is already unstable
    for h in hs:
        if h not in primary:
            assert 7.47 < h.speed_kmh < 118.55 and h.other_unstable >= 1

    # second method: brentq on the numpy spectral abscissa, brackets from the spec's neighbourhood
    def sa(v):
        return _abscissa_numpy(m, ps, v).real.max()

    for h, (lo, hi) in zip(primary, ((5.0, 10.0), (100.0, 130.0))):
        root = brentq(sa, lo * KMH, hi * KMH, xtol=1e-12)
        assert h.speed == pytest.approx(root, abs=1e-7)
        lam = _abscissa_numpy(m, ps, root)
        assert h.omega == pytest.approx(abs(lam[np.argmax(lam.real)].imag), rel=1e-6)
        # d Re λ / dv by a central difference of numpy eigenvalues (test-side only)
        dv = 1e-4
        slope = (sa(root + dv) - sa(root - dv)) / (2 * dv)
        assert h.dre_dv == pytest.approx(slope, rel=1e-4)
        # l1 itself is checked by methods that do not compute it: the normal-form amplitude
        # against simulation (test_dual_axle_small_cycle_vs_simulation) and against shot cycles
        # (tests/dynamics/test_whole_vehicle.py); the equations behind this Jacobian against
        # the spec by finite differences (tests/dynamics/test_dual_axle.py)


def test_dual_axle_spectrum_and_margin(dual):
    m, ps, _ = dual
    v = np.array([5.0, 60.0, 125.0]) * KMH
    lam = eigenvalues(m, ps, v)
    assert lam.shape == (3, m.nx) and lam.dtype == complex
    assert np.all(np.diff(lam.real, axis=1) <= 0)
    for k in range(3):
        ref = _abscissa_numpy(m, ps, v[k])
        assert np.sort_complex(lam[k]) == pytest.approx(np.sort_complex(ref), rel=1e-9, abs=1e-9)
    sa = spectral_abscissa(m, ps, v)
    assert sa[0] < 0 < sa[1] and sa[2] < 0
    grid = np.linspace(1.0, 150.0, 150) * KMH
    margin = hopf_margin(m, ps, grid)
    assert margin.abscissa == pytest.approx(spectral_abscissa(m, ps, grid).max())
    assert margin.abscissa > 0 and 7.47 < margin.speed_kmh < 118.55
    assert margin.speed == pytest.approx(margin.speed_kmh * KMH)
    # the friction-excluded margin ignores M; "included" with M = 0 equals "excluded"
    ps0 = ps.copy(M=0.0)
    assert eigenvalues(m, ps0, v, "included") == pytest.approx(eigenvalues(m, ps, v))


def test_dual_axle_friction_included_no_hopf(dual):
    m, ps, _ = dual
    assert ps["M"] == 52.5
    assert find_hopf_points(m, ps, 1.0 * KMH, 120.0 * KMH, friction="included") == []
    sa = spectral_abscissa(m, ps, np.linspace(1.0, 120.0, 239) * KMH, friction="included")
    assert np.all(sa < 0)


def test_dual_axle_small_cycle_vs_simulation(dual):
    """Supercritical Hopf at 7.47 km/h: the stable cycle just above it, from a 0.1° kick.

    The prediction is first order in √(v − v_H), so its relative error is O(v − v_H).
    Tolerances: 5 % at +0.1 km/h, 15 % at +0.4 km/h, and the error must shrink by at least
    40 % between the two (first order predicts a factor 4).
    """
    m, _, hs = dual
    h = next(h for h in hs if h.other_unstable == 0 and h.direction == "stability_lost")
    assert h.kind == "supercritical"  # else no small stable cycle above v_H
    ps = m.param_set({"M": 0})
    dks = (0.1, 0.4)
    p = np.array([m.pvec(ps, h.speed + dk * KMH) for dk in dks])
    x0 = np.array([m.excite(math.radians(0.1), ps)] * len(dks))
    ss = steady_state(
        m, x0, p, t_min=60.0, t_extend=30.0, t_max=900.0, atol=math.radians(1e-6), rtol=1e-4
    )
    assert ss.converged.all(), ss.message
    wheels = [m.state_index(w) for w in m.wheels]
    errs = []
    for k, dk in enumerate(dks):
        pred = small_cycle_amplitude(h, h.speed + dk * KMH)[wheels]
        sim = ss.amplitude[k]
        assert np.all(sim > math.radians(0.5))  # a real cycle, not decay to 0
        errs.append(np.max(np.abs(pred / sim - 1.0)))
    assert errs[0] < 0.05 and errs[1] < 0.15
    assert errs[0] < 0.6 * errs[1]
    # below the Hopf point x = 0 is stable: no small cycle predicted
    assert small_cycle_amplitude(h, h.speed - 0.1 * KMH) is None


def _blocks(sig: np.ndarray, om: np.ndarray) -> np.ndarray:
    """Block-diagonal real matrices (k, 2m, 2m) with blocks [[σ, ω], [−ω, σ]] rotated by a random
    orthogonal similarity: eigenvalues σ ± iω exactly."""
    k, m = sig.shape
    rng = np.random.default_rng(3)
    A = np.zeros((k, 2 * m, 2 * m))
    for j in range(m):
        A[:, 2 * j, 2 * j] = A[:, 2 * j + 1, 2 * j + 1] = sig[:, j]
        A[:, 2 * j, 2 * j + 1], A[:, 2 * j + 1, 2 * j] = om[:, j], -om[:, j]
    Q, _ = np.linalg.qr(rng.standard_normal((2 * m, 2 * m)))
    return Q @ A @ Q.T


def test_stacked_eigvals_split_over_threads_gives_the_analytic_spectra():
    rng = np.random.default_rng(0)
    sig, om = rng.uniform(-5, 1, (600, 5)), rng.uniform(1, 80, (600, 5))
    A = _blocks(sig, om)
    lam = stacked_eigvals(A.reshape(3, 200, 10, 10), nthreads=2).reshape(600, 10)
    want = np.sort_complex(np.concatenate([sig + 1j * om, sig - 1j * om], axis=1))
    assert np.allclose(np.sort_complex(lam), want, atol=1e-9)
    # the same values as one LAPACK call per matrix, in its order
    assert np.array_equal(lam, np.linalg.eigvals(A))


def _child(conn) -> None:
    A = _blocks(np.full((400, 2), -1.0), np.full((400, 2), 10.0))
    conn.send(float(np.max(stacked_eigvals(A, nthreads=2).real)))


def test_stacked_eigvals_works_in_a_forked_child_of_a_process_that_used_its_threads():
    import multiprocessing as mp

    stacked_eigvals(np.tile(np.eye(4), (512, 1, 1)), nthreads=2)  # the pool exists
    ctx = mp.get_context("fork")
    parent, child = ctx.Pipe()
    proc = ctx.Process(target=_child, args=(child,))
    proc.start()
    proc.join(60)
    alive = proc.is_alive()
    if alive:
        proc.kill()
    assert not alive, "the forked child hung on the parent's thread pool"
    assert parent.poll(1) and parent.recv() == pytest.approx(-1.0)
