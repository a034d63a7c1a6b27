"""Detectors checked on analytic systems whose answer is known in closed form.

- Period doubling (PD): a planar map lifted to a flow. The unit circle of (x, y) is a cycle of
  period T = 2π/ω; the transverse plane (ρ = r − 1, z) turns by half a revolution per lap, so in
  that rotating frame the linear transverse dynamics is diag(a, b) and the monodromy back in
  (ρ, z) is R(π)·diag(e^{aT}, e^{bT}): multipliers −e^{aT} and −e^{bT} (the lift of the map
  (ξ, η) ↦ (−e^{a}ξ, −e^{b}η)). With a = v − 1, b = −1 a real multiplier passes −1 at v = 1.
- Neimark–Sacker (NS, torus): the stable unit cycle of ṙ = r(1 − r²) times the oscillator
  u̇ = (v − 1)u − βw − |u|²u, ẇ = βu + (v − 1)w − |u|²w: multipliers e^{−2T} and
  e^{(v−1)T}e^{±iβT}, a complex pair leaving the unit circle at v = 1 (a torus is born).
- Trigger threshold, "exactly one unstable multiplier": the fold of cycles of
  ṙ = r(λ + 2r² − r⁴), λ = v − 2 (inner, saddle cycle r² = 1 − sqrt(v − 1)), times an
  oscillator with rate g(r²) = 10(0.15² − (r² − 0.45)²) and rotation β. g > 0 for
  r² ∈ (0.3, 0.6), i.e. on the inner branch for v ∈ (1.16, 1.49): there the cycle has three
  unstable multipliers (NS at both ends) and is no trigger threshold.
- The simulator's default convergence rule (README, sweep protocol): two successive 3-s
  windows agree within 1e-3° + 5e-4 × amplitude; a linear oscillator decaying at rate σ, with
  ω T_window a multiple of 2π, has window amplitudes in the exact ratio e^{−3σ}, so the time at
  which the rule fires follows in closed form.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dynamics import KMH, ParamSpec
from dynamics.continuation import continue_cycles, equilibrium_stability, trigger_threshold
from dynamics.orbits import shoot
from dynamics.simulate import steady_state
from tests.support.toy_models import flow_model

OM = 2 * math.pi  # rad/s: period T = 1 s
T = 1.0
BETA = 0.3 * OM  # transverse rotation per lap 0.6π: far from strong resonances
PARAMS = (
    ParamSpec("om", "rad/s", OM, 0.1, 100.0, "cycle frequency"),
    ParamSpec("beta", "rad/s", BETA, 0.1, 100.0, "transverse rotation"),
)
#: Bound on a refined PD/NS speed (m/s). The refinement is regula falsi on |μ| − 1 along the
#: branch, stopped at |φ| < crossing_tol = 1e-6 or after crossing_max_iter = 5 steps; on these
#: systems dφ/dv = T e^{(v−1)T} = 1 at the crossing, so the speed error is |φ| ≈ 2e-6 (observed
#: 1.7e-6: the convex φ keeps one end of the bracket fixed). An unrefined (chord-interpolated)
#: point would be 0.02 m/s off.
CROSSING_TOL = 1e-5


def _pd_equations(x, p, v):
    """PD system (module docstring); cos θ, sin θ → x, y and ρ → (r² − 1)/2 change only terms
    of second order in the distance to the cycle, so the linearisation on it is exact."""
    X, Y, Z = x[0], x[1], x[2]
    om = p["om"]
    a, b = v - 1.0, -1.0
    c, d = 0.5 * (a + b), 0.5 * (a - b)
    r2 = X**2 + Y**2
    rho = 0.5 * (r2 - 1.0)
    F = (c + d * X) * rho + (d * Y - 0.5 * om) * Z  # ρ' (radial)
    G = (d * Y + 0.5 * om) * rho * r2 + (c - d * X) * Z  # z'; the r² factor keeps f(0) = 0
    return [-om * Y + X * F, om * X + Y * F, G]


def _ns_equations(x, p, v):
    X, Y, U, W = x[0], x[1], x[2], x[3]
    om, be = p["om"], p["beta"]
    r2, s2, a = X**2 + Y**2, U**2 + W**2, v - 1.0
    return [
        -om * Y + X * (1.0 - r2),
        om * X + Y * (1.0 - r2),
        a * U - be * W - s2 * U,
        be * U + a * W - s2 * W,
    ]


def _threshold_equations(x, p, v):
    X, Y, U, W = x[0], x[1], x[2], x[3]
    om, be = p["om"], p["beta"]
    a = X**2 + Y**2
    g1 = (v - 2.0) + 2.0 * a - a**2
    g2 = 10.0 * (0.15**2 - (a - 0.45) ** 2)
    return [g1 * X - om * Y, om * X + g1 * Y, g2 * U - be * W, be * U + g2 * W]


def _branch(eqs, states, name, x0, v0, v_min, v_max, **kw):
    m = flow_model(name, name, PARAMS, eqs, states)
    ps = m.param_set()
    orb = shoot(m, ps, v0, np.asarray(x0, float), T)
    assert orb.converged, orb.message
    return m, ps, orb, continue_cycles(m, ps, orb, v_min, v_max, **kw)


def _regular(br):
    return [p for p in br.points if not p.kind]


def test_period_doubling_detected_at_its_analytic_location():
    _, _, orb, br = _branch(_pd_equations, ("x", "y", "z"), "test_pd", [1, 0, 0], 0.5, 0.3, 1.8)
    assert orb.period_s == pytest.approx(T, rel=1e-9)
    assert br.status == "complete", br.message
    for p in _regular(br):  # Floquet multipliers of a 3-D flow against −e^{aT}, −e^{bT}
        want = np.sort([-math.exp((p.speed - 1.0) * T), -math.exp(-T)])
        np.testing.assert_allclose(np.sort(p.multipliers.real), want, rtol=1e-6)
        np.testing.assert_allclose(p.multipliers.imag, 0.0, atol=1e-9)
        np.testing.assert_allclose(p.amplitude[:2], 1.0, rtol=1e-9)  # the cycle stays r = 1
        assert p.n_unstable == (1 if p.speed > 1.0 else 0)
    assert [s.kind for s in br.special] == ["PD"]
    pd = br.special[0]
    assert pd.refined
    assert pd.speed == pytest.approx(1.0, abs=CROSSING_TOL)
    assert np.min(np.abs(pd.multipliers + 1.0)) < CROSSING_TOL  # a multiplier at −1


def test_neimark_sacker_detected_at_its_analytic_location():
    states = ("x", "y", "u", "w")
    _, _, _, br = _branch(_ns_equations, states, "test_ns", [1, 0, 0, 0], 0.5, 0.3, 1.8)
    assert br.status == "complete", br.message
    for p in _regular(br):
        pair = math.exp((p.speed - 1.0) * T) * np.exp(1j * BETA * T)
        want = np.sort_complex(np.array([pair, pair.conjugate(), math.exp(-2 * T)]))
        np.testing.assert_allclose(np.sort_complex(p.multipliers), want, rtol=1e-6, atol=1e-9)
        assert p.n_unstable == (2 if p.speed > 1.0 else 0)
    assert [s.kind for s in br.special] == ["NS"]
    ns = br.special[0]
    assert ns.refined
    assert ns.speed == pytest.approx(1.0, abs=CROSSING_TOL)
    cplx = ns.multipliers[np.abs(ns.multipliers.imag) > 0.1]
    np.testing.assert_allclose(np.abs(cplx), 1.0, atol=CROSSING_TOL)  # the pair on the circle


def test_trigger_threshold_keeps_cycles_with_exactly_one_unstable_multiplier():
    m = flow_model("test_thr", "test_thr", PARAMS, _threshold_equations, ("x", "y", "u", "w"))
    ps = m.param_set()
    v0 = 1.75
    orb = shoot(m, ps, v0, np.array([math.sqrt(1 + math.sqrt(v0 - 1)), 0, 0, 0]), T)
    assert orb.converged and orb.stable  # the outer cycle
    eq = equilibrium_stability(m, ps, 0.3, 3.0)
    assert [h[0] for h in eq.hopf] == pytest.approx([2.0], abs=1e-9)  # subcritical, λ = 0
    br = continue_cycles(m, ps, orb, 0.3, 3.0, hopf=eq.hopf, ref_amplitude=orb.amplitude[0])
    assert br.status == "complete", br.message
    for p in _regular(br):
        a = p.amplitude[0] ** 2
        inner = a < 1.0
        g = 10.0 * (0.15**2 - (a - 0.45) ** 2)
        assert p.n_unstable == (1 if inner else 0) + (2 if g > 0 else 0), (p.speed, a)
    # NS where g(r²) = 0 on the inner branch: r² = 0.6 (v = 1.16) and r² = 0.3 (v = 1.49);
    # same regula falsi refinement as above, with dφ/dv ≈ 3.8 and 1.8 here
    ns = sorted(s.speed for s in br.special if s.kind == "NS")
    assert ns == pytest.approx([1.16, 1.49], abs=CROSSING_TOL)
    thr = trigger_threshold([br], eq)
    assert thr.segments
    for v, _ in thr.segments:  # never where the inner cycle has three unstable multipliers
        assert np.all((v * KMH <= 1.16 + 1e-6) | (v * KMH >= 1.49 - 1e-6)), v
    for vv in (1.2, 1.3, 1.4):
        assert thr.at(vv / KMH) is None, vv
    # elsewhere the threshold is the saddle cycle; linear interpolation between branch points
    # (sag of a chord of r(v) = sqrt(1 − sqrt(v − 1)) at these steps: 0.3 %)
    for vv in (1.08, 1.75):
        got = thr.at(vv / KMH)
        assert got is not None, vv
        assert got[0] == pytest.approx(math.sqrt(1 - math.sqrt(vv - 1)), rel=1e-2)


# ----------------------------------------------------------------------------- convergence rule
ATOL = math.radians(1e-3)  # README: windows agree within 1e-3° + 5e-4 relative
RTOL = 5e-4
WINDOW, T_MIN, T_EXTEND, T_MAX = 3.0, 30.0, 15.0, 120.0  # README: 3-s windows, 30 s .. 120 s


def _decay_equations(x, p, v):
    """x' = −σx − ωy, y' = ωx − σy with σ = v (the "speed", 1/s): r = r0 e^{−σt}."""
    om = p["om"]
    return [-v * x[0] - om * x[1], om * x[0] - v * x[1]]


def _agree_time(a0: float, sigma: float) -> float:
    """First check time t = T_MIN + k·T_EXTEND at which the windows agree (inf: none by T_MAX).

    The last window starts at t − 3 s with |x| = a0 e^{−σ(t−3)} (ω·3 s is a multiple of 2π) and
    the one before holds e^{3σ} times that, so the rule is a(e^{3σ} − 1 − RTOL) <= ATOL."""
    q = math.exp(WINDOW * sigma) - 1.0
    t = T_MIN
    while t <= T_MAX + 1e-9:
        if a0 * math.exp(-sigma * (t - WINDOW)) * (q - RTOL) <= ATOL:
            return t
        t += T_EXTEND
    return math.inf


def test_default_convergence_tolerance_fires_when_the_readme_says():
    m = flow_model("test_decay", "test_decay", PARAMS[:1], _decay_equations, ("x", "y"))
    ps = m.param_set()
    s_abs = 0.04  # the absolute part decides: a(e^{0.12} − 1) ~ ATOL at t ≈ 47.5 s
    s_rel = math.log(1 + 1.5 * RTOL) / WINDOW  # e^{3σ} − 1 = 1.5 RTOL: the relative part decides
    a_abs = ATOL / (math.exp(WINDOW * s_abs) - 1 - RTOL) * math.exp(s_abs * (47.5 - WINDOW))
    cases = [  # (σ, initial amplitude rad, expected end time s)
        (s_abs, a_abs, 60.0),  # 2 × ATOL would stop at 45 s, ATOL / 2 at 75 s
        (s_rel, math.radians(3.0), 30.0),  # RTOL / 2 would never agree
        (s_rel, math.radians(5.0), math.inf),  # 2 × RTOL would agree at 30 s
    ]
    for sigma, a0, want in cases:
        assert _agree_time(a0, sigma) == want  # the closed form puts each case where claimed
    x0 = np.array([[a0, 0.0] for _, a0, _ in cases])
    p = np.array([m.pvec(ps, sigma) for sigma, _, _ in cases])
    ss = steady_state(m, x0, p)  # the defaults under test
    for k, (sigma, a0, want) in enumerate(cases):
        if math.isfinite(want):
            assert ss.converged[k] and ss.t_end[k] == pytest.approx(want), (k, ss.message[k])
            # the amplitude reported is the last window's: its first sample, one 1-ms step after
            # the window starts (RK4's own error at 1 ms is ~1e-12 here)
            dt = 1e-3
            last = a0 * math.exp(-sigma * (want - WINDOW + dt)) * math.cos(OM * dt)
            assert ss.amplitude[k, 0] == pytest.approx(last, rel=1e-8)
        else:
            assert not ss.converged[k] and not ss.failed[k]
            assert ss.t_end[k] == pytest.approx(T_MAX)
            assert ss.message[k] == "not converged after 120 s"
