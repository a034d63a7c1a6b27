"""Tips of fold-of-cycles curves and edge folds: refinement, normal vector, side, manifold.

The analytic system (tests/support/toy_models.fold_tip_model) has folds of cycles where
φ(a) = (v − 2)², so its fold curves are parabolas with their tip at v = 2 on φ(a) = 0; the
dual-axle model's tips are checked against its continued fold curve and the published values.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dynamics import KMH, get_model
from dynamics.continuation import DEFAULT, continue_fold, stability_report
from dynamics.continuation.critical import edge_point, tip_point, trace_manifold
from dynamics.continuation.pac import Bound
from dynamics.continuation.tips import EdgeSystem, TipSystem, fold_system, newton, refine_tip
from tests.support.toy_models import fold_tip_model

#: Probe settings for the analytic system (its threshold cycle has radius ~1).
TOY = DEFAULT.with_(n_probe=6, probe_excitations_rad=(1.8,), t_probe=20.0)


@pytest.fixture(scope="module")
def toy():
    m = fold_tip_model()
    ps = m.param_set({"a1": 0.0, "a2": 1.0})  # φ = 0.5: folds at v = 2 ± √0.5
    rep = stability_report(m, ps, 0.3, 3.7, settings=TOY)
    br = rep.branches[0]
    curve = continue_fold(m, ps, br.folds[0], "a1", 0.3, 3.7, -3.0, 3.0, scale=br.scale)
    return m, ps, rep, curve


def test_analytic_tip_is_the_curves_extremum_and_the_closed_form(toy):
    m, ps, rep, curve = toy
    assert rep.folds_kmh == pytest.approx([(2 - math.sqrt(0.5)) / KMH, (2 + math.sqrt(0.5)) / KMH])
    # the continued curve is the parabola a1 = (v − 2)² − 0.5 (a2 = 1)
    np.testing.assert_allclose(curve.value, (curve.speed - 2.0) ** 2 - 0.5, atol=1e-7)
    tip = refine_tip(m, ps, curve)
    assert tip.converged, tip.message
    assert tip.extremum == "min"
    assert tip.value == pytest.approx(-0.5, abs=1e-8)
    assert tip.speed == pytest.approx(2.0, abs=1e-6)
    assert tip.period_s == pytest.approx(1.0, rel=1e-8)  # 2π/ω
    np.testing.assert_allclose(tip.amplitude, 1.0, atol=1e-6)  # the fold cycle r = 1
    # within the curve's resolution: below its lowest point, between that point's neighbours
    i = int(np.argmin(curve.value))
    assert tip.value <= curve.value[i] + 1e-10
    lo, hi = sorted((curve.speed[i - 1], curve.speed[i + 1]))
    assert lo < tip.speed < hi


def _tip2(m, ps, curve):
    """Tip system in (a1, a2) at the refined tip of the fixture's curve."""
    tip = refine_tip(m, ps, curve)
    fs, y = fold_system(
        m, ps, ["a1", "a2"], tip.x0, tip.period_s, tip.speed, [tip.value, 1.0], curve.scale
    )
    return TipSystem.at(fs, y), y


def test_analytic_tip_normal_points_to_coexistence(toy):
    m, ps, _, curve = toy
    ts, y = _tip2(m, ps, curve)
    cp = tip_point(ts, y, ("a1", "a2"))
    assert cp.side_known and cp.critical
    # manifold φ = a1 + 0.5 a2 = 0, coexistence where φ > 0: normal (1, 0.5)/|.|
    np.testing.assert_allclose(cp.normal, np.array([1.0, 0.5]) / math.hypot(1.0, 0.5), atol=1e-6)


def test_analytic_tip_manifold_is_the_line(toy):
    m, ps, _, curve = toy
    ts, y = _tip2(m, ps, curve)
    nx = m.nx
    bounds = [Bound(nx + 2, -2.0, 1.0, "a1"), Bound(nx + 3, -1.0, 3.0, "a2")]
    pts, msg = trace_manifold(ts, y, bounds, [0.1, 0.1], max_points=8)
    assert len(pts) >= 5, msg
    a1, a2 = pts[:, nx + 2], pts[:, nx + 3]
    np.testing.assert_allclose(a1 + 0.5 * a2, 0.0, atol=1e-7)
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


@pytest.mark.parametrize(
    ("param", "q_range", "expected", "speed_kmh"),
    [
        ("mu", (0.45, 0.85), 0.4888, None),  # issue 14: μ* at the default caster
        ("caster", (math.radians(0.5), math.radians(3.0)), math.radians(0.740027), 29.22),
    ],
)
def test_dual_axle_tip(dual_report, param, q_range, expected, speed_kmh):
    """Tips at μ = 0.8 (M = 52.5 N·m): the caster tip 0.740027° at 29.22 km/h (AUTO-07p),
    the μ tip ≈ 0.4888 at the default caster; each at its continued curve's lowest point to
    within the curve's resolution."""
    model, ps, up, br = dual_report
    curve = continue_fold(model, ps, up, param, 1 * KMH, 120 * KMH, *q_range, scale=br.scale)
    tip = refine_tip(model, ps, curve)
    assert tip.converged, tip.message
    assert tip.value == pytest.approx(expected, rel=3e-4)
    if speed_kmh is not None:
        assert tip.speed_kmh == pytest.approx(speed_kmh, abs=0.05)
    i = int(np.argmin(curve.value))
    assert tip.value <= curve.value[i] + 1e-12
    assert curve.value[i] - tip.value < 1e-3 * abs(expected)
    lo, hi = sorted((curve.speed[i - 1], curve.speed[i + 1]))
    assert lo < tip.speed < hi
