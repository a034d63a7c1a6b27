"""Fold-curve tips: the turning point of a computed curve is located between its points (not
the lowest computed point), and a refiner plugs in through refine_tip."""

from __future__ import annotations

import numpy as np

from dynamics import get_model
from dynamics.continuation import FoldCurve
from dynamics.fold_tips import TipPoint, fold_curve_tips, turning_indices


def _parabola_curve(v0: float = 29.22, q0: float = 0.740027, step: float = 1.7) -> FoldCurve:
    """A U-shaped curve q = q0 + 0.002 (v - v0)² sampled off-centre (no point at the tip)."""
    v = np.arange(10.0, 60.0, step) + 0.31
    q = q0 + 0.002 * (v - v0) ** 2
    return FoldCurve("caster", v, q, 0.4 + 0.001 * v, np.zeros((v.size, 1)), "complete", "")


def test_the_tip_lies_between_the_computed_points_and_beats_the_lowest_one():
    c = _parabola_curve()
    (k,) = turning_indices(c)
    lowest = float(c.value[k])
    m = get_model()
    (tip,) = fold_curve_tips(m, m.param_set(), c)
    assert abs(tip.value - 0.740027) < 1e-9 < abs(lowest - 0.740027)
    assert abs(tip.speed - 29.22) < 1e-9
    assert not tip.converged and "not refined" in tip.message


def test_a_monotone_curve_has_no_tip_and_a_refiner_is_used_when_given():
    c = _parabola_curve()
    mono = FoldCurve("q", c.speed, c.speed * 2, c.period_s, c.amplitude, "complete", "")
    m = get_model()
    assert turning_indices(mono) == [] and fold_curve_tips(m, m.param_set(), mono) == []

    def refine(model, ps, curve, index):
        return TipPoint(curve.param, 0.5, 30.0, 0.41, True, "Newton: 3 iterations")

    (tip,) = fold_curve_tips(m, m.param_set(), c, refine)
    assert tip.converged and tip.value == 0.5

    def fails(model, ps, curve, index):
        return TipPoint(curve.param, 0.0, 0.0, 0.0, False, "singular Jacobian")

    (tip,) = fold_curve_tips(m, m.param_set(), c, fails)
    assert not tip.converged and "singular Jacobian" in tip.message
    assert abs(tip.value - 0.740027) < 1e-9


def test_the_stability_report_locates_the_caster_tip_where_auto07p_does():
    """shimmy analyze --mu 0.8 --fold-curves caster_deg: the (speed, caster) fold curve's tip,
    refined by Newton on the fold-of-the-fold system (the default), is AUTO-07p's turning
    point 0.740027° at 29.22 km/h (issue 17; bench/vs_auto.py), not the lowest computed point."""
    from dynamics.analysis import run_analysis

    m = get_model()
    rep = run_analysis(m, m.param_set(), [5.0, 100.0], mu=0.8, fold_params=["caster_deg"])
    (fc,) = rep.fold_curves
    (tip,) = [s for s in fc.special_points if s.kind == "tip"]
    assert tip.refined and "Newton" in tip.message
    assert abs(tip.value - 0.740027) < 2e-6  # AUTO's printed digits
    assert abs(tip.speed_kmh - 29.22) < 0.01
    assert tip.value < min(fc.value)  # below every computed point of the curve
