"""The robust recommendation on the dual-axle truck, end to end (slow: one robust
recommendation, its two audits of 2,048 Sobol points plus the box corners each).

``shimmy recommend --mu-range 0.4:0.8 --uncertain M=40:65 --json`` must return a design whose
certified distance reaches √2 (the circle around the scaled box), with no shimmy and no
coexistence anywhere in box × 5–100 km/h by brute-force simulation, while the per-μ design
at μ = 0.8 does show shimmy over the same box.
"""

from __future__ import annotations

import json
import math

import pytest

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def robust(tmp_path_factory):
    import contextlib
    import io

    from app.cli import main

    out = io.StringIO()
    argv = ["recommend", "--no-progress", "--mu-range", "0.4:0.8", "--uncertain", "M=40:65"]
    with contextlib.redirect_stdout(out):
        assert main([*argv, "--json"]) == 0
    (rec,) = json.loads(out.getvalue())["recommendations"]  # the API's result body
    return rec


def test_robust_design_reaches_the_circle_and_passes_its_audit(robust):
    rb = robust["robust"]
    assert {"mu", "recommended", "before", "after", "status"} <= set(robust)
    assert rb["required_distance"] == pytest.approx(math.sqrt(2))
    assert rb["distance"] >= rb["required_distance"]
    cc = rb["closest_critical"]
    assert cc["critical"] and cc["side_known"]
    # the distance is the scaled norm of the closest critical point (the nominal point is s = 0)
    assert math.hypot(*cc["scaled"].values()) == pytest.approx(rb["distance"], rel=1e-6)
    a = rb["audit"]
    assert a["samples"] >= 2000 and a["corner_points"] >= 4
    assert a["shimmy"] == 0 and a["coexistence"] == 0 and a["failed"] == 0
    assert a["worst_amplitude_deg"] < 1.0


def test_nominal_per_mu_design_shows_shimmy_over_the_same_box(robust):
    rb = robust["robust"]
    n = rb["nominal_audit"]
    assert n["samples"] == rb["audit"]["samples"]
    assert n["shimmy"] > 0 and n["worst_amplitude_deg"] > 1.0
    assert n["design"] != robust["recommended"]


def test_the_robust_block_matches_the_schema_the_api_publishes(robust):
    """The OpenAPI document types Recommendation.robust as optimizer.robust_result.RobustResult:
    the JSON of a real result must validate against it, strictly."""
    from pydantic import TypeAdapter

    from optimizer.robust_result import RobustResult

    TypeAdapter(RobustResult).validate_json(json.dumps(robust["robust"]), strict=True)
    counts = robust["evaluation_counts"]
    assert counts["distance_evaluations"] >= 1 and counts["nlp_solves"] >= 1
    assert robust["hopf_margin"]["definition"] and robust["hopf_margin"]["nominal"] is not None
