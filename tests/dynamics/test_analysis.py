"""The stability report (`shimmy analyze`) cross-checked against the sweep protocol."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from app.cli import main
from dynamics.sweep import run_sweep


@pytest.fixture(scope="module")
def report():
    import io
    from contextlib import redirect_stdout

    buf = io.StringIO()
    with redirect_stdout(buf):
        assert (
            main(["analyze", "--no-progress", "--mu", "0.8", "--speeds", "1:120:1", "--json"]) == 0
        )
    return json.loads(buf.getvalue())


def _cycles_at(report, v_kmh):
    """Interpolated cycles of each stability run that spans v_kmh: list of (stable, amp, floq)."""
    out = []
    for br in report["cycle_branches"]:
        pts = br["points"]
        for a, b in zip(pts, pts[1:]):
            lo, hi = sorted((a["speed_kmh"], b["speed_kmh"]))
            if lo <= v_kmh <= hi and hi > lo:
                w = (v_kmh - a["speed_kmh"]) / (b["speed_kmh"] - a["speed_kmh"])
                amp = {
                    k: (1 - w) * a["amplitude_deg"][k] + w * b["amplitude_deg"][k]
                    for k in a["amplitude_deg"]
                }
                out.append(
                    (br["stable"], amp, (1 - w) * a["floquet_max_abs"] + w * b["floquet_max_abs"])
                )
    return out


def test_schema(report):
    for key in (
        "hopf_points",
        "cycle_branches",
        "folds_kmh",
        "coexistence_kmh",
        "trigger_threshold_deg",
    ):
        assert key in report
    h = report["hopf_points"][0]
    assert set(h) >= {
        "speed_kmh",
        "frequency_hz",
        "friction",
        "direction",
        "first_lyapunov",
        "kind",
    }
    p = report["cycle_branches"][0]["points"][0]
    assert set(p) >= {"speed_kmh", "period_s", "amplitude_deg", "floquet_max_abs"}
    assert set(p["amplitude_deg"]) == {"theta1", "theta2", "theta3", "theta4"}
    t = report["trigger_threshold_deg"][0]
    assert {"speed_kmh", "theta1_deg", "theta3_deg"} <= set(t)
    assert "NaN" not in json.dumps(report)


def test_friction_excluded_hopf_speeds_and_no_hopf_with_friction(report):
    ex = [
        h for h in report["hopf_points"] if h["friction"] == "excluded" and not h["other_unstable"]
    ]
    assert [round(h["speed_kmh"], 2) for h in ex] == [7.47, 118.55]  # spec, to 0.01 km/h
    assert all(h["first_lyapunov"] is not None for h in report["hopf_points"])
    assert not [h for h in report["hopf_points"] if h["friction"] == "included"]
    inc = next(e for e in report["equilibrium"] if e["friction"] == "included")
    assert max(inc["max_real_per_s"]) < 0  # straight running linearly stable (spec)


def test_65kmh_stable_and_unstable_cycle(report, dual):
    cyc = _cycles_at(report, 65.0)
    stable = [c for c in cyc if c[0]]
    unstable = [c for c in cyc if not c[0]]
    assert len(stable) == 1 and len(unstable) == 1
    # the large stable cycle is the sweep's 10-degree attractor
    sw = run_sweep(dual, dual.param_set(), [65.0], (10.0,), mu=0.8)
    for w in ("theta1", "theta3"):
        assert stable[0][1][w] == pytest.approx(sw.amplitude_deg[w][0][0], rel=0.01)
    assert stable[0][2] < 1.0 and unstable[0][2] > 1.0
    assert unstable[0][1]["theta3"] < stable[0][1]["theta3"]


def test_coexistence_edges_are_the_folds(report):
    edges = sorted(v for iv in report["coexistence_kmh"] for v in iv)
    assert edges and all(
        any(math.isclose(e, f, abs_tol=1e-6) for f in report["folds_kmh"]) for e in edges
    )


def test_protocol_intervals_lie_inside_coexistence(report, dual):
    speeds = np.arange(5.0, 100.0 + 1e-9, 2.5)
    sw = run_sweep(dual, dual.param_set(), speeds, (2.0, 10.0), mu=0.8)
    co = report["coexistence_kmh"]
    for axle, ivs in sw.protocol_coexistence_kmh.items():
        assert ivs, axle
        for lo, hi in ivs:
            assert any(a - 1e-9 <= lo and hi <= b + 1e-9 for a, b in co), (axle, lo, hi, co)
    # and continuation sees more than the protocol: at 40 km/h both 2 and 10 deg reach the big
    # cycle (no protocol flag), yet an unstable cycle still separates it from straight running
    i = sw.speeds_kmh.index(40.0)
    a2, a10 = sw.amplitude_deg["theta3"][i]
    assert abs(a2 - a10) < 0.05 and a10 > 1.0
    assert sorted(c[0] for c in _cycles_at(report, 40.0)) == [False, True]


def test_no_cycles_at_low_adhesion_is_reported(capsys):
    assert main(["analyze", "--no-progress", "--mu", "0.4", "--speeds", "5:100:5", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["cycle_branches"] == [] and rep["coexistence_kmh"] == []
    assert rep["message"]  # says why (no cycles found)


def test_plot_written(tmp_path, capsys):
    out = tmp_path / "an.png"
    assert (
        main(["analyze", "--no-progress", "--mu", "0.6", "--speeds", "5:80:1", "--plot", str(out)])
        == 0
    )
    assert out.stat().st_size > 20_000
    assert "folds of cycles" in capsys.readouterr().out
