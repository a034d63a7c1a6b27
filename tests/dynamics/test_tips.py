"""Tips of fold-of-cycles curves and edge folds: detection during the curve's run, refinement,
estimate, normal vector, side and manifold.

The analytic system (tests/support/toy_models.fold_tip_model) has folds of cycles where
φ(a) = (v − 2)², so its fold curves are parabolas with their tip at v = 2 on φ(a) = 0; the
dual-axle model's tips are checked against its continued fold curve and AUTO-07p's values.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dynamics import KMH, get_model
from dynamics.continuation import DEFAULT, FoldCurve, continue_fold, stability_report
from dynamics.continuation.critical import edge_point, tip_point, trace_manifold
from dynamics.continuation.pac import Bound
from dynamics.continuation.tips import (
    EdgeSystem,
    TipSystem,
    curve_tips,
    estimate_tip,
    fold_system,
    newton,
    tip_brackets,
)
from tests.support.toy_models import fold_tip_model

#: Probe settings for the analytic system (its threshold cycle has radius ~1).
TOY = DEFAULT.with_(n_probe=6, probe_excitations_rad=(1.8,), t_probe=20.0)


# ----------------------------------------------------------------------------- computed points
def _parabola_curve(v0: float = 29.22, q0: float = 0.740027, step: float = 1.7) -> FoldCurve:
    """A U-shaped curve q = q0 + 0.002 (v - v0)² sampled off-centre (no point at the tip)."""
    v = np.arange(10.0, 60.0, step) + 0.31
    q = q0 + 0.002 * (v - v0) ** 2
    return FoldCurve("caster", v, q, 0.4 + 0.001 * v, np.zeros((v.size, 1)), "complete", "")


def test_a_sign_change_of_the_parameters_tangent_brackets_each_tip():
    """Tangent components of q = (v − 2)² along the curve (dq/dv = 2(v − 2), v increasing)
    change sign once, at the minimum; negated, the curve is a cap with a maximum. The point
    named is the computed one nearer the extremum."""
    v = np.array([0.5, 1.2, 1.9, 2.4, 3.0])
    q = (v - 2.0) ** 2
    assert tip_brackets(q, 2 * (v - 2.0)) == [(2, "min")]
    assert tip_brackets(-q, -2 * (v - 2.0)) == [(2, "max")]
    assert tip_brackets(q, np.full(v.size, np.nan)) == [(2, "min")]  # chords stand in
    assert tip_brackets(2 * v, np.full(v.size, 2.0)) == []  # monotone: no tip


def test_the_estimate_lies_between_the_computed_points_and_beats_the_lowest_one():
    c = _parabola_curve()
    ((k, ext),) = tip_brackets(c.value, np.full(c.value.size, np.nan))
    assert ext == "min" and k == int(np.argmin(c.value))
    tip = estimate_tip(c, k, ext)
    assert abs(tip.value - 0.740027) < 1e-9 < abs(c.value[k] - 0.740027)
    assert abs(tip.speed - 29.22) < 1e-9
    assert tip.status == "estimated" and not tip.refined and "not refined" in tip.message


# ----------------------------------------------------------------------------- analytic system
@pytest.fixture(scope="module", params=[1.0, -1.0], ids=["min", "max"])
def toy(request):
    """φ = p1 a1 + 0.5 (a2 = 1): fold curve a1 = p1 ((v − 2)² − 0.5), its tip at v = 2."""
    p1 = request.param
    m = fold_tip_model()
    ps = m.param_set({"a1": 0.0, "a2": 1.0, "p1": p1})  # φ = 0.5: folds at v = 2 ± √0.5
    rep = stability_report(m, ps, 0.3, 3.7, settings=TOY)
    br = rep.branches[0]
    curve = continue_fold(m, ps, br.folds[0], "a1", 0.3, 3.7, -3.0, 3.0, scale=br.scale)
    return m, ps, rep, br, curve, p1


def test_analytic_tip_is_found_during_the_run_at_the_closed_form(toy):
    m, ps, rep, _, curve, p1 = toy
    assert rep.folds_kmh == pytest.approx([(2 - math.sqrt(0.5)) / KMH, (2 + math.sqrt(0.5)) / KMH])
    np.testing.assert_allclose(curve.value, p1 * ((curve.speed - 2.0) ** 2 - 0.5), atol=1e-7)
    (tip,) = curve.tips
    assert tip.kind == "tip" and tip.refined, tip.message
    assert tip.extremum == ("min" if p1 > 0 else "max")
    assert tip.value == pytest.approx(-0.5 * p1, abs=1e-8)
    assert tip.speed == pytest.approx(2.0, abs=1e-6)
    assert tip.period_s == pytest.approx(1.0, rel=1e-8)  # 2π/ω
    np.testing.assert_allclose(tip.amplitude, 1.0, atol=1e-6)  # the fold cycle r = 1
    # within the curve's resolution: beyond its extreme point, between that point's neighbours
    i = int(np.argmin(p1 * curve.value))
    assert p1 * tip.value <= p1 * curve.value[i] + 1e-10
    lo, hi = sorted((curve.speed[i - 1], curve.speed[i + 1]))
    assert lo < tip.speed < hi


def test_without_refinement_or_when_newton_fails_the_tip_is_estimated(toy):
    m, ps, _, br, curve, p1 = toy
    loose = continue_fold(
        m, ps, br.folds[0], "a1", 0.3, 3.7, -3.0, 3.0, scale=br.scale, refine=False
    )
    (est,) = loose.tips
    assert est.status == "estimated" and "not refined by Newton" in est.message
    assert est.value == pytest.approx(-0.5 * p1, abs=1e-2)  # the parabola through 3 points
    nan = np.full(curve.value.size, np.nan)
    (failed,) = curve_tips(m, ps, curve, nan, TOY.with_(tip_newton_max_iter=0))
    assert failed.status == "estimated"
    assert failed.message.startswith("Newton did not converge (Newton on the tip system failed")


def _tip2(m, ps, curve):
    """Tip system in (a1, a2) at the refined tip of the fixture's curve."""
    (tip,) = curve.tips
    fs, y = fold_system(
        m, ps, ["a1", "a2"], tip.x0, tip.period_s, tip.speed, [tip.value, 1.0], curve.scale
    )
    return TipSystem.at(fs, y), y


def test_analytic_tip_normal_points_to_coexistence(toy):
    m, ps, _, _, curve, p1 = toy
    ts, y = _tip2(m, ps, curve)
    cp = tip_point(ts, y, ("a1", "a2"))
    assert cp.kind == "tip" and cp.side_known and cp.critical
    # manifold φ = p1 a1 + 0.5 a2 = 0, coexistence where φ > 0: normal (p1, 0.5)/|.|
    np.testing.assert_allclose(cp.normal, np.array([p1, 0.5]) / math.hypot(1.0, 0.5), atol=1e-6)


def test_analytic_tip_manifold_is_the_line(toy):
    m, ps, _, _, curve, p1 = toy
    ts, y = _tip2(m, ps, curve)
    nx = m.nx
    bounds = [Bound(nx + 2, -2.0, 2.0, "a1"), Bound(nx + 3, -1.0, 3.0, "a2")]
    pts, msg = trace_manifold(ts, y, bounds, [0.1, 0.1], max_points=8)
    assert len(pts) >= 5, msg
    a1, a2 = pts[:, nx + 2], pts[:, nx + 3]
    np.testing.assert_allclose(p1 * a1 + 0.5 * a2, 0.0, atol=1e-7)
    np.testing.assert_allclose(pts[:, nx + 1], 2.0, atol=1e-6)  # every tip at v = 2
    assert a2.max() - a2.min() > 1.0


@pytest.mark.parametrize(
    ("v_lo", "v_hi", "low", "critical", "sign"),
    [(2.5, 4.0, True, True, -1), (0.3, 1.5, False, True, -1), (1.2, 2.5, True, False, 1)],
)
def test_analytic_edge_fold(v_lo, v_hi, low, critical, sign):
    """Circle φ = 1 − |a|² (p0 = 1, p3 = −1): the fold at the edge v_e sits on
    |a|² = 1 − (v_e − 2)². Its cycles exist for |v − 2| < √φ: outside the range at v_e = 2.5
    (low edge) and 1.5 (high edge), so those edge folds bound the coexistence region; at the
    low edge 1.2 the cycles lie inside the range and the edge fold is not critical. The normal
    points where the fold speed moves into the range: φ grows (−a) at 2.5 and 1.5, shrinks
    (+a) at 1.2."""
    m = fold_tip_model()
    ps = m.param_set({"p0": 1.0, "p1": 0.0, "p2": 0.0, "p3": -1.0})
    v_e = v_lo if low else v_hi
    r = math.sqrt(1.0 - (v_e - 2.0) ** 2)
    a = np.array([r * 0.6, r * 0.8])
    x0 = np.array([1.0, 0.0])
    fs, z = fold_system(m, ps, ["a1", "a2"], x0, 1.0, v_e, a * 1.01, np.ones(2))
    es = EdgeSystem(fs, v_e)
    y, _, res = newton(es, es.reduce(z), col_scale=np.ones(es.nz))
    assert y is not None, res
    cp = edge_point(es, y, ("a1", "a2"), low)
    assert cp.kind == "edge"
    np.testing.assert_allclose(np.hypot(*cp.alpha), r, atol=1e-7)
    assert cp.critical is critical, cp.message
    assert cp.side_known
    np.testing.assert_allclose(cp.normal, sign * cp.alpha / np.hypot(*cp.alpha), atol=1e-6)


# ----------------------------------------------------------------------------- dual-axle model
@pytest.fixture(scope="module")
def dual_report():
    model = get_model("dual_axle_9dof")
    ps = model.param_set()
    rep = stability_report(model, ps, 1 * KMH, 120 * KMH)
    up = max((s for s in rep.special if s.kind == "LPC"), key=lambda s: s.speed)
    br = next(b for b in rep.branches if up in b.special)
    return model, ps, up, br


def test_dual_axle_mu_tip(dual_report):
    """The μ tip at the default caster (μ = 0.8, M = 52.5 N·m) ≈ 0.4888, at its continued
    curve's lowest point to within the curve's resolution."""
    model, ps, up, br = dual_report
    curve = continue_fold(model, ps, up, "mu", 1 * KMH, 120 * KMH, 0.45, 0.85, scale=br.scale)
    tip = min((t for t in curve.tips if t.extremum == "min"), key=lambda t: t.value)
    assert tip.refined, tip.message
    assert tip.value == pytest.approx(0.4888, rel=3e-4)
    i = int(np.argmin(curve.value))
    assert tip.value <= curve.value[i] + 1e-12
    assert curve.value[i] - tip.value < 1e-3 * 0.4888
    lo, hi = sorted((curve.speed[i - 1], curve.speed[i + 1]))
    assert lo < tip.speed < hi


def test_the_stability_report_locates_the_caster_tip_where_auto07p_does():
    """shimmy analyze --mu 0.8 --fold-curves caster_deg: the (speed, caster) fold curve's tip,
    refined by Newton on the fold-of-the-fold system, is AUTO-07p's turning point 0.740027° at
    29.22 km/h (bench/vs_auto.py), not the lowest computed point."""
    from dynamics.analysis import run_analysis

    m = get_model()
    rep = run_analysis(m, m.param_set(), [5.0, 100.0], mu=0.8, fold_params=["caster_deg"])
    (fc,) = rep.fold_curves
    (tip,) = [s for s in fc.special_points if s.kind == "tip"]
    assert tip.refined and "Newton" in tip.message
    assert abs(tip.value - 0.740027) < 2e-6  # AUTO's printed digits
    assert abs(tip.speed_kmh - 29.22) < 0.01
    assert tip.value < min(fc.value)  # below every computed point of the curve
