"""Continuation of cycle branches: folds, coexistence, trigger threshold, fold curves."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from dynamics import KMH, Model, ParamSpec, get_model
from dynamics.continuation import (
    BRANCH_COMPLETE,
    BRANCH_INCOMPLETE,
    DEFAULT,
    coexistence_kmh,
    continue_cycles,
    continue_fold,
    cycles_at,
    equilibrium_stability,
    stability_report,
)
from dynamics.orbits import find_orbit, shoot
from dynamics.simulate import steady_state
from tests.support.toy_models import fold_tip_model, planar_model

DEG = math.pi / 180.0


# ----------------------------------------------------------------------------- analytic system
def _fold_model() -> Model:
    """ṙ = r(λ + 2r² − r⁴), θ̇ = ω with λ = v − 2 (v the "speed", m/s).

    Cycles r² = 1 ± sqrt(1 + λ): fold of cycles at λ = −1 (v = 1 m/s, r = 1); the inner
    (unstable) cycle shrinks to the subcritical Hopf point λ = 0 (v = 2 m/s); the outer one is
    stable with multiplier exp(4a(1 − a)T), a = r². x = 0 is stable for v < 2.
    """

    def eq(x, p, v):
        r2 = x[0] ** 2 + x[1] ** 2
        g = (v - 2.0) + 2.0 * r2 - r2**2
        om = p["om"]
        return [g * x[0] - om * x[1], om * x[0] + g * x[1]]

    params = (ParamSpec("om", "rad/s", 2 * math.pi, 0.1, 100.0, "frequency"),)
    return planar_model(
        "test_fold_cycles", "fold of cycles", params, eq, state_bounds=(100.0, 100.0)
    )


@pytest.fixture(scope="module")
def toy():
    m = _fold_model()
    ps = m.param_set()
    rep = stability_report(m, ps, 0.3, 3.0, n_probe=6, excitations_rad=(1.8,), t_probe=20.0)
    return m, ps, rep


def test_analytic_fold_of_cycles(toy):
    m, ps, rep = toy
    assert len(rep.branches) == 1
    br = rep.branches[0]
    folds = br.folds
    assert len(folds) == 1 and folds[0].refined
    assert folds[0].speed == pytest.approx(1.0, abs=1e-6)
    np.testing.assert_allclose(folds[0].amplitude, 1.0, atol=1e-6)
    assert rep.equilibrium.hopf[0][0] == pytest.approx(2.0, abs=1e-7)
    assert rep.equilibrium.hopf[0][1] == pytest.approx(2 * math.pi, rel=1e-9)
    # the inner branch ends at the Hopf point; the outer reaches the speed boundary
    assert br.points[-1].kind == "HB" or br.points[0].kind == "HB"
    assert "Hopf" in br.message and "boundary" in br.message
    # coexistence: x = 0 stable for v < 2 and the outer cycle for v > 1
    assert len(rep.coexistence_kmh) == 1
    lo, hi = rep.coexistence_kmh[0]
    assert lo == pytest.approx(3.6, abs=1e-5) and hi == pytest.approx(7.2, abs=1e-5)


def test_analytic_threshold_and_multipliers(toy):
    m, ps, rep = toy
    br = rep.branches[0]
    v, lam = 1.5, -0.5
    cyc = sorted(cycles_at(m, ps, br, v), key=lambda c: c.amplitude[0])
    assert len(cyc) == 2
    inner, outer = cyc
    a_in, a_out = 1 - math.sqrt(1 + lam), 1 + math.sqrt(1 + lam)
    assert inner.amplitude[0] == pytest.approx(math.sqrt(a_in), rel=1e-6)
    assert outer.amplitude[0] == pytest.approx(math.sqrt(a_out), rel=1e-6)
    T = 1.0
    for c, a in ((inner, a_in), (outer, a_out)):
        assert c.period_s == pytest.approx(T, rel=1e-9)
        assert c.multipliers[0].real == pytest.approx(math.exp(4 * a * (1 - a) * T), rel=1e-5)
    assert inner.n_unstable == 1 and outer.stable
    thr = rep.threshold.at(v / KMH)
    assert thr is not None
    assert thr[0] == pytest.approx(math.sqrt(a_in), rel=2e-2)  # linear interpolation on branch


def _isola_model() -> Model:
    """ṙ = r g, g = 1 − (v − 2)² − (r² − 1.5)² − (q − 1)², θ̇ = ω.

    At q = 1 the cycles r² = a form a closed curve (an isola) (v − 2)² + (a − 1.5)² = 1 in
    (v, a), with folds at v = 1 and v = 3 (a = 1.5); multiplier exp(−4a(a − 1.5)T), so the
    upper half is stable. The folds move on the circle (v − 2)² + (q − 1)² = 1 in (v, q).
    """

    def eq(x, p, v):
        a = x[0] ** 2 + x[1] ** 2
        g = 1.0 - (v - 2.0) ** 2 - (a - 1.5) ** 2 - (p["q"] - 1.0) ** 2
        om = p["om"]
        return [g * x[0] - om * x[1], om * x[0] + g * x[1]]

    params = (
        ParamSpec("om", "rad/s", 2 * math.pi, 0.1, 100.0, "frequency"),
        ParamSpec("q", "-", 1.0, 0.0, 2.0, "design parameter"),
    )
    return planar_model("test_isola", "isola of cycles", params, eq, state_bounds=(100.0, 100.0))


@pytest.fixture(scope="module")
def isola():
    m = _isola_model()
    ps = m.param_set()
    orb = shoot(m, ps, 2.0, np.array([math.sqrt(2.5), 0.0]), 1.1)
    assert orb.converged, orb.message
    return m, ps, orb, continue_cycles(m, ps, orb, 0.1, 4.0)


def test_isola_closes_on_itself(isola):
    m, ps, _, br = isola
    assert br.closed and br.message == "closed loop (isola)"
    assert br.status == BRANCH_COMPLETE
    a = br.amplitude[:, 0] ** 2
    np.testing.assert_allclose((br.speed - 2.0) ** 2 + (a - 1.5) ** 2, 1.0, atol=1e-6)
    assert br.speed.min() == pytest.approx(1.0, abs=1e-6)
    assert br.speed.max() == pytest.approx(3.0, abs=1e-6)
    folds = sorted(br.folds, key=lambda f: f.speed)
    assert len(folds) == 2 and all(f.refined for f in folds)
    assert [f.speed for f in folds] == pytest.approx([1.0, 3.0], abs=1e-6)
    regular = [p for p in br.points if not p.kind]
    assert all(p.stable == (p.amplitude[0] ** 2 > 1.5) for p in regular)
    # straight running is stable at every speed: two attractors wherever the isola lies
    eq = equilibrium_stability(m, ps, 0.1, 4.0)
    co = coexistence_kmh([br], eq, 0.1, 4.0)
    assert len(co) == 1 and co[0] == pytest.approx((3.6, 10.8), abs=1e-4)


def test_fold_curve_closes_on_its_circle(isola):
    m, ps, _, br = isola
    curve = continue_fold(m, ps, br.folds[0], "q", 0.1, 4.0)
    assert curve.status == BRANCH_COMPLETE and curve.message == "closed curve"
    v, q = curve.speed, curve.value
    np.testing.assert_allclose((v - 2.0) ** 2 + (q - 1.0) ** 2, 1.0, atol=1e-6)
    assert q.min() < 0.05 and q.max() > 1.95
    np.testing.assert_allclose(curve.amplitude[:, 0] ** 2, 1.5, atol=1e-6)


def test_settings_and_legacy_keywords_are_one_thing(isola):
    m, ps, orb, _ = isola
    legacy = continue_cycles(m, ps, orb, 0.1, 4.0, max_points=4, ds=0.05)
    tuned = continue_cycles(m, ps, orb, 0.1, 4.0, settings=replace(DEFAULT, max_points=4, ds=0.05))
    assert legacy.status == BRANCH_INCOMPLETE and "maximum of 4 points" in legacy.message
    np.testing.assert_array_equal(legacy.speed, tuned.speed)
    assert legacy.message == tuned.message
    with pytest.raises(TypeError):
        continue_cycles(m, ps, orb, 0.1, 4.0, no_such_setting=1.0)


# ----------------------------------------------------------------------------- dual-axle model
@pytest.fixture(scope="module")
def model():
    return get_model("dual_axle_9dof")


@pytest.fixture(scope="module")
def report08(model):
    ps = model.param_set()
    return stability_report(model, ps, 1 * KMH, 120 * KMH)


def test_dual_axle_folds_bound_the_coexistence(report08):
    rep = report08
    folds = [s for s in rep.special if s.kind == "LPC"]
    assert len(folds) >= 2
    assert all(s.refined for s in folds)
    fold_kmh = sorted(s.speed_kmh for s in folds)
    assert rep.folds_kmh == pytest.approx(fold_kmh)
    assert rep.coexistence_kmh
    for lo, hi in rep.coexistence_kmh:
        for edge in (lo, hi):
            assert min(abs(edge - f) for f in fold_kmh) < 1e-9 or edge in (1.0, 120.0)
    # spec: excitation-dependent attractors at 60-70 km/h; straight running stable everywhere
    assert any(lo < 65.0 < hi for lo, hi in rep.coexistence_kmh)
    assert rep.equilibrium.hopf == []
    # at a refined fold one non-trivial multiplier is 1 and the branch turns in speed
    for s in folds:
        assert np.min(np.abs(s.multipliers - 1.0)) < 2e-3
        br = next(b for b in rep.branches if s in b.special)
        assert abs(br.points[s.index].dv_ds) < 1e-3


def test_protocol_coexistence_lies_inside(model, report08):
    """Speeds where 2° and 10° excitations end on different attractors (simulation protocol)
    must lie in the coexistence intervals computed from the branches."""
    ps = model.param_set()
    speeds = np.array([5.0, 10, 20, 30, 40, 50, 60, 65, 70, 80, 90, 100, 110, 120])
    x0 = np.array([model.excite(a * DEG, ps) for a in (2.0, 10.0) for _ in speeds])
    p = np.array([model.pvec(ps, v * KMH) for _ in (0, 1) for v in speeds])
    ss = steady_state(model, x0, p, t_min=30.0, t_max=90.0)
    assert not np.any(ss.failed)
    cyc = np.max(ss.amplitude[:, :4], axis=1) > 0.1 * DEG
    small, large = cyc[: len(speeds)], cyc[len(speeds) :]
    coexist = speeds[small != large]
    assert coexist.size >= 3  # e.g. 60-70 km/h
    for v in coexist:
        assert any(lo <= v <= hi for lo, hi in report08.coexistence_kmh), v
    # where both excitations end on the cycle, that cycle is stable on a branch
    for v in speeds[small & large]:
        assert any(
            lo <= v * KMH <= hi and st for b in report08.branches for lo, hi, st in b.segments()
        )


def test_threshold_curve_is_the_saddle_cycle(model, report08):
    ps = model.param_set()
    thr = report08.threshold.at(65.0)
    assert thr is not None
    br = next(b for b in report08.branches if b.folds)
    sad = [c for c in cycles_at(model, ps, br, 65 * KMH) if c.n_unstable == 1]
    assert len(sad) == 1
    np.testing.assert_allclose(thr, sad[0].amplitude, rtol=0.02)
    assert np.all(thr < find_orbit(model, ps, 65 * KMH).amplitude)


def test_incomplete_branch_is_reported(model):
    ps = model.param_set()
    orb = find_orbit(model, ps, 65 * KMH)
    br = continue_cycles(model, ps, orb, 1 * KMH, 120 * KMH, max_points=3)
    assert br.status == BRANCH_INCOMPLETE
    assert "maximum of 3 points" in br.message
    bad = shoot(model, ps, 100 * KMH, np.zeros(model.nx), 0.5)
    assert continue_cycles(model, ps, bad, 1 * KMH, 120 * KMH).message.startswith("start orbit")


def test_fold_curve_in_speed_and_adhesion(model, report08):
    """Two-parameter continuation of the fold in (v, μ): at μ = 0.8 it passes both folds of the
    one-parameter branch; at μ = 0.6 it meets the folds of a fresh one-parameter run; it turns
    at a minimum μ between 0.4 and 0.6 (spec: the multiple attractors vanish at μ = 0.4)."""
    ps = model.param_set()
    upper = max((s for s in report08.special if s.kind == "LPC"), key=lambda s: s.speed)
    curve = continue_fold(model, ps, upper, "mu", 1 * KMH, 120 * KMH, q_min=0.45, q_max=0.85)
    assert curve.status == BRANCH_COMPLETE, curve.message
    assert curve.message.count("reached μ boundary") == 2, curve.message
    mu, v = curve.value, curve.speed_kmh
    assert mu[0] == pytest.approx(0.85) and mu[-1] == pytest.approx(0.85)  # both ends at q_max
    assert 0.45 < mu.min() < 0.6

    def crossings(level):
        i = np.nonzero((mu[:-1] - level) * (mu[1:] - level) <= 0)[0]
        x = [v[k] + (level - mu[k]) * (v[k + 1] - v[k]) / (mu[k + 1] - mu[k]) for k in i]
        return sorted(set(np.round(x, 6)))  # the start point is shared by two segments

    assert crossings(0.8) == pytest.approx(report08.folds_kmh, abs=0.05)
    rep06 = stability_report(model, model.with_adhesion(ps, 0.6), 1 * KMH, 120 * KMH)
    assert len(rep06.folds_kmh) == 2
    assert crossings(0.6) == pytest.approx(rep06.folds_kmh, abs=0.05)


def test_a_probe_in_the_ghost_of_a_fold_is_a_slow_transient_not_a_lost_cycle():
    """ṙ = r(λ + 2r² − r⁴) with λ = p0 − 1 − (v − 2)² (fold_tip_model, p0 = 0.5): cycles
    r² = 1 ± sqrt(1 + λ) exist for |v − 2| < sqrt(0.5) and fold at r = 1. Just past the fold
    (v = 2.72, λ + 1 = −0.0184) a run from r = 1 lingers for about π/(2·sqrt(0.0184)) ≈ 12 s
    and then decays: a transient, not a cycle. Inside (v = 2.5) the stable cycle r² = 1.5
    stays: not a transient."""
    from dynamics.continuation.report import _slow_transient

    m = fold_tip_model()
    ps = m.param_set({"p0": 0.5})
    s = DEFAULT
    x1 = np.array([1.0, 0.0])
    assert _slow_transient(m, x1, m.pvec(ps, 2.72), 1, s)
    x_cycle = np.array([np.sqrt(1.5), 0.0])
    assert not _slow_transient(m, x_cycle, m.pvec(ps, 2.5), 1, s)
    # over a recheck shorter than the passage the ghost still looks like a cycle
    assert not _slow_transient(m, x1, m.pvec(ps, 2.72), 1, s.with_(probe_recheck_s=6.0))
