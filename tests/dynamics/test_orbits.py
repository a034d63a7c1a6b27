"""Periodic orbits by shooting: agreement with simulation, Floquet multipliers, failures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dynamics import KMH, Model, ParamSpec, get_model
from dynamics.continuation import continue_cycles, cycles_at
from dynamics.orbits import (
    ORBIT_BAD_SEED,
    find_orbit,
    floquet_multipliers,
    get_shooter,
    seed_from_simulation,
    shoot,
)
from dynamics.simulate import simulate, steady_state, trajectory
from tests.support.toy_models import planar_model

DEG = math.pi / 180.0
V65 = 65 * KMH


@pytest.fixture(scope="module")
def model():
    return get_model("dual_axle_9dof")


@pytest.fixture(scope="module")
def ps(model):
    return model.param_set()


@pytest.fixture(scope="module")
def big_cycle(model, ps):
    orb = find_orbit(model, ps, V65, excitation_rad=10 * DEG)
    assert orb.converged, orb.message
    return orb


def _finite(orb):
    vals = [orb.speed, orb.period_s, orb.floquet_max_abs, orb.residual]
    arrays = [orb.x0, orb.amplitude, orb.half_p2p, orb.multipliers]
    return all(math.isfinite(v) for v in vals) and all(np.all(np.isfinite(a)) for a in arrays)


def test_large_cycle_matches_simulated_attractor(model, ps, big_cycle):
    """The 10-degree attractor at 65 km/h (spec: max|θ1| 1.74°, max|θ3| 5.68°) is the stable
    cycle found by shooting: amplitudes within 2e-3° (the simulator's own convergence test is
    1e-3° + 5e-4 relative) and the same period (from zero crossings of a long record)."""
    p = model.pvec(ps, V65)
    ss = steady_state(model, model.excite(10 * DEG, ps)[None], p[None])
    assert ss.converged[0], ss.message[0]
    amp_sim = np.degrees(ss.amplitude[0, :4])
    assert amp_sim[0] == pytest.approx(1.740, abs=0.01)
    assert amp_sim[2] == pytest.approx(5.683, abs=0.01)
    amp_orb = np.degrees(big_cycle.amplitude[:4])
    np.testing.assert_allclose(amp_orb, amp_sim, atol=2e-3)
    # period from upward zero crossings of θ3 over 20 s of the settled simulation
    t, X, msg = trajectory(model, ss.xf[0], p, 20.0, record_every=1)
    assert msg == "ok"
    th3 = X[:, 3]
    i = np.nonzero((th3[:-1] < 0) & (th3[1:] >= 0))[0]
    tc = t[i] - th3[i] * (t[i + 1] - t[i]) / (th3[i + 1] - th3[i])
    period_sim = (tc[-1] - tc[0]) / (len(tc) - 1)
    assert big_cycle.period_s == pytest.approx(period_sim, abs=2e-5)
    assert big_cycle.stable and big_cycle.n_unstable == 0
    assert big_cycle.floquet_max_abs < 1.0
    assert abs(big_cycle.trivial_multiplier - 1.0) < 1e-3
    assert big_cycle.n_steps * 1e-3 >= big_cycle.period_s  # RK4 step <= 1 ms


def test_monodromy_matches_finite_differences(model, ps, big_cycle):
    """Floquet multipliers from the exact sensitivities vs. a central-difference monodromy of
    the C ensemble simulator (same RK4 steps); the FD monodromy has a multiplier ≈ 1."""
    orb = big_cycle
    p = model.pvec(ps, V65)
    N = orb.n_steps
    dt = orb.period_s / N
    nx = model.nx
    sh = get_shooter(model)
    _, X, _ = sh.trajectory(orb.x0, orb.period_s, p, N // sh.K)
    scale = np.max(np.abs(X), axis=0)
    eps = 1e-6 * np.maximum(scale, 1e-3 * scale.max())
    x0 = np.vstack([orb.x0 + np.diag(eps), orb.x0 - np.diag(eps)])
    res = simulate(model, x0, p[None], orb.period_s, dt=dt, window=orb.period_s)
    assert np.all(res.ok)
    assert res.window_max.shape[1] == 1
    M_fd = (res.xf[:nx] - res.xf[nx:]).T / (2 * eps[None, :])
    ev = np.linalg.eigvals(M_fd)
    i1 = np.argmin(np.abs(ev - 1.0))
    assert abs(ev[i1] - 1.0) < 1e-3  # trivial multiplier
    # same Poincaré-section reduction of the FD monodromy as of the exact one
    fd, _ = floquet_multipliers(M_fd, sh.rhs(orb.x0, p), scale)
    big = np.sort_complex(fd[np.abs(fd) > 1e-3])
    mine = orb.multipliers[np.abs(orb.multipliers) > 1e-3]
    assert len(big) == len(mine) >= 3
    np.testing.assert_allclose(np.sort_complex(mine), big, atol=5e-6)
    # plain eigenvalues of M without the trivial one: equal up to the RK4 defect of M f = f
    ev = np.delete(ev, i1)
    np.testing.assert_allclose(np.sort_complex(ev[np.abs(ev) > 1e-3]), big, atol=1e-4)


def test_unstable_cycle_is_the_excitation_threshold(model, ps, big_cycle):
    """At 65 km/h there is a saddle cycle (exactly one multiplier outside the unit circle).

    The excitation θ1..θ4 = A is one direction in the 22-dimensional state space, not the
    cycle's shape (axle 2 swings ~2.8 times axle 1), so A* cannot equal "the" amplitude. The
    honest relations tested: (1) A* lies between the saddle cycle's smallest and largest wheel
    amplitude; (2) the trajectory started at the threshold lies on the saddle's stable manifold:
    it shadows the saddle cycle before leaving it, so its window amplitudes match the cycle's
    within 1.5 % (after ~8 s the stable components have decayed to <1 % and the unstable
    deviation, 1e-5 relative at the start, grows by 1.37 per 0.47-s period to ~1e-3).
    """
    br = continue_cycles(model, ps, big_cycle, 1 * KMH, 120 * KMH)
    cyc = [c for c in cycles_at(model, ps, br, V65) if c.n_unstable == 1]
    assert len(cyc) == 1
    sad = cyc[0]
    assert sad.converged and not sad.stable
    assert int(np.sum(np.abs(sad.multipliers) > 1.0)) == 1
    assert sad.floquet_max_abs > 1.0
    assert np.abs(sad.multipliers[1]) < 1.0
    amp = np.degrees(sad.amplitude[:4])

    p = model.pvec(ps, V65)
    lo, hi = 2.0, 10.0  # spec: 2 deg decays, 10 deg grows
    for _ in range(5):
        A = np.linspace(lo, hi, 16)
        x0 = np.array([model.excite(a * DEG, ps) for a in A])
        r = simulate(model, x0, p[None], 45.0, window=3.0)
        fin = np.degrees(
            np.maximum(np.abs(r.window_max[:, -1, :4]), np.abs(r.window_min[:, -1, :4]))
        ).max(axis=1)
        decayed, grown = np.nonzero(fin < 0.5)[0], np.nonzero(fin > 4.0)[0]
        assert decayed.size and grown.size
        lo, hi = A[decayed.max()], A[grown.min()]
    a_star = 0.5 * (lo + hi)
    assert amp.min() < a_star < amp.max()
    x0 = np.array([model.excite(a * DEG, ps) for a in (lo, hi)])
    r = simulate(model, x0, p[None], 12.0, window=1.0)
    win = np.degrees(np.maximum(np.abs(r.window_max[:, 8, :4]), np.abs(r.window_min[:, 8, :4])))
    np.testing.assert_allclose(win, np.vstack([amp, amp]), rtol=0.015)


# ----------------------------------------------------------------------------- analytic system
def _hopf_normal_form() -> Model:
    """ż = (λ + iω) z − |z|² z: limit cycle of radius sqrt(λ), period 2π/ω, multiplier
    exp(−2λT)."""

    def eq(x, p, v):
        r2 = x[0] ** 2 + x[1] ** 2
        lam, om = p["lam"], p["om"]
        return [lam * x[0] - om * x[1] - r2 * x[0], om * x[0] + lam * x[1] - r2 * x[1]]

    params = (
        ParamSpec("lam", "1/s", 0.5, -5.0, 5.0, "growth rate"),
        ParamSpec("om", "rad/s", 2 * math.pi, 0.1, 100.0, "frequency"),
    )
    return planar_model("test_hopf_nf", "Hopf normal form", params, eq, state_bounds=(100.0, 100.0))


def test_shooting_finds_analytic_cycle_exactly():
    m = _hopf_normal_form()
    ps = m.param_set({"lam": 0.5, "om": 2 * math.pi})
    lam, T = 0.5, 1.0
    orb = shoot(m, ps, 1.0, np.array([0.9 * math.sqrt(lam), 0.2]), 1.15 * T)
    assert orb.converged, orb.message
    assert orb.period_s == pytest.approx(T, rel=1e-9)
    np.testing.assert_allclose(orb.amplitude, math.sqrt(lam), rtol=1e-7)
    np.testing.assert_allclose(orb.half_p2p, math.sqrt(lam), rtol=1e-7)
    assert orb.multipliers.shape == (1,)
    assert orb.multipliers[0].real == pytest.approx(math.exp(-2 * lam * T), rel=1e-6)
    assert abs(orb.trivial_multiplier - 1.0) < 1e-8
    assert orb.stable and orb.n_unstable == 0


def test_failures_are_reported_not_raised(model, ps):
    # no cycle at 100 km/h: the 10-degree run decays, there is nothing to seed from
    orb = find_orbit(model, ps, 100 * KMH)
    assert not orb.converged and orb.message and _finite(orb)
    # bad seeds: the equilibrium itself, a non-finite state, a non-positive period
    bad = shoot(model, ps, V65, np.zeros(model.nx), 0.5)
    assert not bad.converged and bad.status == ORBIT_BAD_SEED and "equilibrium" in bad.message
    assert _finite(bad)
    x_nan = np.full(model.nx, np.nan)
    assert shoot(model, ps, V65, x_nan, 0.5).status == ORBIT_BAD_SEED
    assert shoot(model, ps, V65, model.excite(DEG, ps), -1.0).status == ORBIT_BAD_SEED
    # a small disturbance at 100 km/h: Newton cannot find a cycle (none exists)
    x0 = model.excite(1 * DEG, ps)
    res = shoot(model, ps, 100 * KMH, x0, 0.45, max_iter=8)
    assert not res.converged and res.message and _finite(res)
    assert res.amplitude.shape == (model.ny,)


def test_seed_from_simulation_reports_decay(model, ps):
    seed = seed_from_simulation(model, ps, 65 * KMH, excitation_rad=2 * DEG)
    assert not seed.ok and seed.message
