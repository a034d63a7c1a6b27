"""Robust design: the distance to the critical manifold against closed forms, the design that
reaches √n, the box and its validation, and the brute-force audit.

Analytic system (tests/support/toy_models.fold_tip_model): coexistence where
0 < φ(a) − (v − 2)² < 1 with φ = p0 + p1 a1 + p2 a2 + p3 |a|²; over speeds that contain v = 2
the critical manifold is φ(a) = 0 (the fold curves' tips), in scaled coordinates
s = (a − c)/h a line or a circle whose distance from s = 0 is known in closed form.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dynamics import get_model
from dynamics.continuation import DEFAULT
from dynamics.units import KMH
from optimizer.audit import audit_points, run_audit
from optimizer.errors import BoundsError
from optimizer.robust_search import DISTANCE_BUFFER, RobustSearch
from optimizer.space import build_space
from optimizer.uncertainty import build_box, calibration_intervals, parse_uncertain_text
from tests.support.toy_models import fold_tip_model

TOY = DEFAULT.with_(n_probe=6, probe_excitations_rad=(1.8,), t_probe=20.0)
SPEEDS_KMH = (0.3 / KMH, 3.7 / KMH)  # 0.3 to 3.7 m/s: contains the tips at v = 2


def _search(overrides, box_given, design_bounds=None):
    m = fold_tip_model()
    ps = m.param_set(overrides)
    box = build_box(m, ps, None, box_given)
    space = build_space(m, ps, design_bounds, None, None)
    return RobustSearch(m, ps, box, space, SPEEDS_KMH, TOY), box, space


@pytest.fixture(scope="module")
def plane():
    """φ = a1 + 0.5 a2 (p0 = 0 nominal), box a1 ∈ [−3, −1], a2 ∈ [−1, 3]: φ(c) = −1.5, the
    manifold in s is s1 + s2 = 1.5, distance 1.5/√2 on the safe side."""
    return _search({}, {"a1": (-3.0, -1.0), "a2": (-1.0, 3.0)})


def test_distance_to_a_plane_and_its_normal(plane):
    R, box, space = plane
    ev = R.evaluate(space.to_scaled(space.nominal))
    cp = ev.closest
    assert cp is not None and cp.kind == "tip"
    assert ev.distance == pytest.approx(1.5 / math.sqrt(2.0), abs=1e-6)
    np.testing.assert_allclose(cp.alpha, [-1.25, 2.5], atol=1e-6)  # s* = (0.75, 0.75)
    np.testing.assert_allclose(cp.normal_scaled, [1 / math.sqrt(2), 1 / math.sqrt(2)], atol=1e-6)
    np.testing.assert_allclose(cp.normal, np.array([1.0, 0.5]) / math.hypot(1.0, 0.5), atol=1e-6)
    assert cp.speed == pytest.approx(2.0, abs=1e-6)
    assert cp.kkt_angle_deg < 1e-3
    # l = (1.5 − p0)/√2: dl/dp0 = −1/√2 (first-order shift of the manifold)
    assert ev.grad_u / space.width == pytest.approx([-1 / math.sqrt(2)], abs=1e-5)


def test_design_reaches_the_required_distance(plane):
    """min |p0| with l >= √2: p0 = 1.5 − √2·(√2 + buffer)."""
    R, box, space = plane
    ev, reached, limiting = R.design(box.required_distance)
    assert reached and not limiting
    assert ev.distance >= box.required_distance
    expected = 1.5 - math.sqrt(2) * (math.sqrt(2) + DISTANCE_BUFFER)
    assert ev.d[0] == pytest.approx(expected, abs=2e-3)


def test_unreachable_distance_names_the_limiting_parameter():
    """p0 >= −0.3 only: the best distance (1.5 + 0.3)/√2 < √2 at p0's lower bound."""
    R, box, space = _search({}, {"a1": (-3.0, -1.0), "a2": (-1.0, 3.0)}, {"p0": (-0.3, 1.0)})
    ev, reached, limiting = R.design(box.required_distance)
    assert not reached
    assert ev.distance == pytest.approx(1.8 / math.sqrt(2.0), abs=2e-3)
    assert limiting == ["p0"]


def test_distance_to_a_circle_from_outside_the_box():
    """φ = 1 − |a|² (coexistence inside the unit circle), box centre (2, 0), half-widths 0.5:
    in s the manifold is the circle of radius 2 about (−4, 0), distance 2, closest a = (1, 0);
    no probe of the box shows folds, the seek finds them further out."""
    R, box, space = _search(
        {"p0": 1.0, "p1": 0.0, "p2": 0.0, "p3": -1.0}, {"a1": (1.5, 2.5), "a2": (-0.5, 0.5)}
    )
    ev = R.evaluate(space.to_scaled(space.nominal))
    assert ev.closest is not None, ev.message
    assert ev.distance == pytest.approx(2.0, abs=1e-5)
    np.testing.assert_allclose(ev.closest.alpha, [1.0, 0.0], atol=1e-5)
    np.testing.assert_allclose(ev.closest.normal_scaled, [-1.0, 0.0], atol=1e-5)


def test_unsafe_nominal_has_a_negative_distance():
    """Centre inside the coexistence region (φ(c) = 0.5 > 0): l = −0.5/√2 in the plane case."""
    R, box, space = _search({}, {"a1": (-1.0, 1.0), "a2": (-1.0, 3.0)})
    ev = R.evaluate(space.to_scaled(space.nominal))
    # φ(c) = 0 + 0.5 = 0.5; manifold s1 + s2 = −0.5 in s (h = (1, 2)): distance 0.5/√2
    assert ev.distance == pytest.approx(-0.5 / math.sqrt(2.0), abs=1e-6)


# ----------------------------------------------------------------------------- the box
def test_box_scaling_and_corners():
    m = get_model("dual_axle_9dof")
    ps = m.param_set()
    box = build_box(m, ps, (0.4, 0.8), {"M": (40.0, 65.0)})
    assert box.labels == ("mu", "M")
    assert box.required_distance == pytest.approx(math.sqrt(2.0))
    s = box.to_scaled([[0.4, 40.0], [0.8, 65.0], [0.6, 52.5]])
    np.testing.assert_allclose(s, [[-1, -1], [1, 1], [0, 0]], atol=1e-12)
    assert len(box.corners()) == 4
    assert box.apply(ps, [0.5, 45.0]).values["mu3"] == 0.5
    per_axle = build_box(m, ps, [(0.4, 0.8), (0.5, 0.9)])
    assert per_axle.labels == ("mu_axle1", "mu_axle2")
    assert per_axle.params[1].names == ("mu3", "mu4")


@pytest.mark.parametrize(
    ("mu_range", "uncertain", "field"),
    [
        ((0.8, 0.4), None, "mu_range"),
        ((0.6, 0.6), None, "mu_range"),
        ((0.4, 1.5), None, "mu_range"),
        ((0.4, 0.8), {"Mx": (40, 65)}, "uncertain.Mx"),
        ((0.4, 0.8), {"M": (65, 40)}, "uncertain.M"),
        ((0.4, 0.8), {"M": (-1, 65)}, "uncertain.M"),
        ((0.4, 0.8), {"caster_deg": (1, 2)}, "uncertain.caster_deg"),
        ((0.4, 0.8), {"mu1": (0.4, 0.5)}, "uncertain.mu1"),
        (None, None, "uncertain"),
    ],
)
def test_box_rejects_bad_input_naming_the_field(mu_range, uncertain, field):
    m = get_model("dual_axle_9dof")
    with pytest.raises(BoundsError) as exc:
        build_box(m, m.param_set(), mu_range, uncertain)
    assert exc.value.field == field


def test_calibration_intervals():
    cal = {
        "parameters": {
            "M": {"value": 50.0, "ci95": [44.0, 56.0], "ci95_profile": [43.0, 58.0]},
            "c_l1": {"value": 100.0, "ci95": [90.0, 110.0], "ci95_profile": None},
        }
    }
    assert calibration_intervals(cal) == {"M": (43.0, 58.0), "c_l1": (90.0, 110.0)}
    m = get_model("dual_axle_9dof")
    box = build_box(m, m.param_set(), (0.4, 0.8), {"c_l1": (80, 120)}, cal)
    got = {p.label: (p.lo, p.hi, p.source) for p in box.params}
    assert got["M"] == (43.0, 58.0, "calibration")
    assert got["c_l1"] == (80.0, 120.0, "uncertain")  # explicit interval wins
    with pytest.raises(BoundsError) as exc:
        calibration_intervals({"parameters": {"M": {"value": 50.0, "ci95_profile": None}}})
    assert exc.value.field == "calibration.parameters.M"
    assert parse_uncertain_text(["M=40:65", "c_l1=90:110"]) == {"M": (40, 65), "c_l1": (90, 110)}
    with pytest.raises(BoundsError):
        parse_uncertain_text(["M=40"])


# ----------------------------------------------------------------------------- the audit
def test_audit_points_cover_box_and_corners():
    m = get_model("dual_axle_9dof")
    box = build_box(m, m.param_set(), (0.4, 0.8), {"M": (40.0, 65.0)})
    alpha, v, ns = audit_points(box, (5.0, 100.0), 64, seed=1)
    assert ns == 64 and len(v) == 64 + 4 * 20
    assert np.all((alpha >= box.lo) & (alpha <= box.hi))
    assert np.all((v >= 5.0) & (v <= 100.0))
    assert {tuple(c) for c in box.corners()} <= {tuple(a) for a in alpha[ns:]}


def test_audit_finds_coexistence_only_where_the_physics_has_it():
    """At 60-70 km/h the default design shows coexisting attractors at μ = 0.8 (spec) and none
    at μ <= 0.35 (they vanish at μ = 0.4): the audit counts them accordingly."""
    m = get_model("dual_axle_9dof")
    ps = m.param_set()
    hi = build_box(m, ps, (0.75, 0.8), {"M": (50.0, 55.0)})
    lo = build_box(m, ps, (0.3, 0.35), {"M": (50.0, 55.0)})
    kw = dict(n_samples=8, seed=0, t_min=20.0, t_max=60.0)
    a_hi = run_audit(m, ps, hi, (60.0, 70.0), {"caster_deg": 2.5}, **kw)
    a_lo = run_audit(m, ps, lo, (60.0, 70.0), {"caster_deg": 2.5}, **kw)
    assert a_hi.samples + a_hi.corner_points == 8 + 4 * 3
    assert a_hi.coexistence > 0 and a_hi.shimmy > 0 and a_hi.worst_amplitude_deg > 1.0
    assert a_lo.coexistence == 0 and a_lo.shimmy == 0 and a_lo.worst_amplitude_deg < 0.1
    assert a_hi.failed == 0 and a_lo.failed == 0
