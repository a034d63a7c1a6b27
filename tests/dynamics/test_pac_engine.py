"""The pseudo-arclength engine's building blocks: the quadratic predictor and the chord matrix
refreshed with the block the fold system's residual evaluates exactly."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dynamics import KMH, get_model
from dynamics.continuation import stability_report
from dynamics.continuation.pac import PacPoint, correct, quadratic_term
from dynamics.continuation.settings import DEFAULT
from dynamics.continuation.systems import FoldSystem
from dynamics.continuation.tips import fold_system as fold_system_at
from dynamics.orbits import get_shooter, orbit_scale
from tests.dynamics.test_continuation import _fold_model


def test_quadratic_term_reproduces_a_parabola():
    """z(σ) = z0 + σt + σ²c with ωt·c = 0: from the points at σ = 0 and σ = −h the term is
    exactly ds²c, so Euler + term lands on the curve at σ = ds."""
    omega = np.array([1.0, 4.0, 0.25])
    t = np.array([0.6, 0.2, 0.8])
    t /= math.sqrt(float(np.sum(omega * t * t)))
    c = np.array([0.1, -0.2, 0.05])
    c -= float(np.sum(omega * t * c)) * t  # ω-orthogonal to t
    z0 = np.array([1.0, 2.0, 3.0])

    def z(s):
        return z0 + s * t + s * s * c

    cur, prev = PacPoint(z(0.0), t, None), PacPoint(z(-0.3), None, None)
    ds = 0.2
    q = quadratic_term(cur, prev, ds, omega)
    np.testing.assert_allclose(q, ds * ds * c, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(cur.z + ds * t + q, z(ds), rtol=1e-12)
    # no previous point, a previous point ahead (σ > 0), or a sharp turn: the Euler predictor
    assert not np.any(quadratic_term(cur, None, ds, omega))
    assert not np.any(quadratic_term(cur, PacPoint(z(0.3), None, None), ds, omega))
    sharp = DEFAULT.with_(quadratic_predictor_max=0.1 * float(np.linalg.norm(ds * c)))
    assert not np.any(quadratic_term(cur, prev, ds, omega, sharp))


def _fold_system(m, ps, fold, param: str):
    """The minimally augmented fold system at a fold (SpecialPoint) of model m, with ``param``
    as the second free parameter (:func:`dynamics.continuation.tips.fold_system`); (system,
    z at the fold)."""
    sh = get_shooter(m)
    p = m.pvec(ps, fold.speed)
    _, X, _ = sh.trajectory(fold.x0, fold.period_s, p, sh.segments_for(fold.period_s))
    fs, z = fold_system_at(
        m, ps, [param], fold.x0, fold.period_s, fold.speed, [ps.values[param]], orbit_scale(X)
    )
    assert fs is not None
    return fs, z


@pytest.fixture(scope="module")
def fold_system():
    """The analytic fold of cycles (v = 1 m/s), the frequency as the second parameter."""
    m = _fold_model()
    ps = m.param_set()
    rep = stability_report(m, ps, 0.3, 3.0, n_probe=6, excitations_rad=(1.8,), t_probe=20.0)
    return _fold_system(m, ps, next(s for s in rep.special if s.kind == "LPC"), "om")


@pytest.fixture(scope="module")
def dual_fold_system():
    """The upper fold of the dual-axle model at μ = 0.8, caster as the second parameter."""
    m = get_model("dual_axle_9dof")
    ps = m.param_set()
    rep = stability_report(m, ps, 1 * KMH, 120 * KMH)
    upper = max((s for s in rep.special if s.kind == "LPC"), key=lambda s: s.speed)
    return _fold_system(m, ps, upper, "caster")


def test_refreshed_block_is_the_exact_jacobian(fold_system):
    fs, z = fold_system
    nu, nf = fs.nu, fs.cyc.neq
    z2 = z.copy()
    z2[: fs.cyc.nx] *= 1.01
    z2[fs.cyc.nx + 1] += 0.01
    assert fs.residual(z2) is not None
    J = np.zeros((fs.neq, fs.nz))
    fs.refresh_jacobian(z2, J)
    exact = fs.jacobian(z2)[1]
    np.testing.assert_allclose(J[:nf, :nu], exact[:nf, :nu], rtol=1e-12, atol=1e-12)
    assert not np.any(J[nf:]) and not np.any(J[:, nu:])  # g row, v and q columns: untouched
    other = np.zeros_like(J)
    fs.refresh_jacobian(z, other)  # z was not the last evaluation: nothing is written
    assert not np.any(other)


class _Plain:
    """The fold system without its refresh: what the corrector sees of a plain system."""

    def __init__(self, fs: FoldSystem) -> None:
        self.fs, self.nz = fs, fs.nz

    def residual(self, z):
        return self.fs.residual(z)

    def jacobian(self, z):
        return self.fs.jacobian(z)


def test_refresh_makes_the_chord_corrector_converge_faster(dual_fold_system):
    """The dual-axle fold at 3 % more caster, from the start's chord matrix: with the refreshed
    block the corrector needs fewer residuals than plain chord + Broyden, to the same point."""
    fs, z = dual_fold_system
    fs.reanchor(z)
    J0 = fs.jacobian(z)[1]
    iq = fs.cyc.nx + 2
    a = np.zeros(fs.nz)
    a[iq] = 1.0
    z_pred = z.copy()
    z_pred[iq] *= 1.03
    z_ref, its_ref = correct(fs, z_pred, a, float(z_pred[iq]), J0)
    z_plain, its_plain = correct(_Plain(fs), z_pred, a, float(z_pred[iq]), J0)
    assert z_ref is not None and z_plain is not None
    np.testing.assert_allclose(z_ref, z_plain, atol=1e-6)
    assert its_ref < its_plain


def test_reanchor_reuses_a_final_residual_exactly(fold_system):
    """After ``residual_final(z)`` the reanchoring at z evaluates nothing and leaves the same
    Jacobian as a fresh evaluation after the plain residual (only the phase row changes)."""
    fs, z = fold_system
    z2 = z.copy()
    z2[: fs.cyc.nx] *= 1.005
    b0, c0 = fs.b.copy(), fs.c.copy()

    def path(first):
        fs.b, fs.c = b0.copy(), c0.copy()
        fs.reanchor(z)  # the same section and borders before either path
        fs.b, fs.c = b0.copy(), c0.copy()
        first(z2)
        n0 = fs.cyc.n_evals
        fs.reanchor(z2)
        evals = fs.cyc.n_evals - n0
        return fs.jacobian(z2), evals, fs.b.copy(), fs.c.copy()

    (ga, ja, _), evals_a, ba, ca_ = path(fs.residual)
    (gb, jb, _), evals_b, bb, cb = path(fs.residual_final)
    assert evals_a == 1 and evals_b == 0
    np.testing.assert_allclose(bb, ba, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(cb, ca_, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(gb, ga, rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(jb, ja, rtol=1e-9, atol=1e-10)
