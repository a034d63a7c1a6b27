"""From a log to a calibration: ``shimmy measure`` and ``shimmy calibrate --log``, and the censored
decay rows' one-sided term.

The example log was made by the model at M = 60 N·m (its default is 52.5); the fit must find it
again from the log alone, with a profile interval that covers it and a χ²/dof near 1.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from app.cli import main
from dynamics.simulate import steady_state
from dynamics.units import KMH
from optimizer.calibration import CalibrationSettings, parse_rows
from optimizer.calibration.fit import prepare
from optimizer.calibration.residuals import Problem
from optimizer.calibration.rows.decay import censored_met

ROOT = Path(__file__).resolve().parents[2]
EX = ROOT / "examples" / "measurements"
TRUTH = json.loads((EX / "truth.json").read_text())


def test_measure_list(capsys):
    assert main(["measure", str(EX / "synthetic_M60.mf4"), "--list", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert [c["name"] for c in d["channels"]] == [
        "VehSpd",
        "KpAng_A1R",
        "KpAng_A1L",
        "KpAng_A2R",
        "KpAng_A2L",
    ]
    for c in d["channels"]:
        assert c["rate_hz"] == pytest.approx(200.0) and c["duration_s"] > 300
    assert d["guessed_map"]["theta3"] == "KpAng_A2R"
    assert main(["measure", str(EX / "synthetic_M60.csv"), "--list"]) == 0
    out = capsys.readouterr().out
    assert "guessed map: --speed VehSpd --channel theta1=KpAng_A1R" in out


def test_measure_rows_table_and_plot(tmp_path, capsys):
    rows, fig = tmp_path / "rows.csv", tmp_path / "log.png"
    argv = ["measure", str(EX / "synthetic_M60.csv"), "--mu", "0.8", "--out", str(rows)]
    assert main(argv + ["--plot", str(fig)]) == 0
    out = capsys.readouterr().out
    assert "speed=VehSpd*" in out and "decayed" in out and "shimmy" in out
    assert fig.stat().st_size > 10000
    text = rows.read_text()
    assert text.startswith("# reduced from synthetic_M60.csv (sha256 ")
    assert text.count("amplitude_deg") == 24 and text.count("decay_kmh") == 4
    assert main(["measure", str(EX / "synthetic_M60.mf4"), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert len(d["holds"]) == len(TRUTH["holds"])
    assert d["file"]["sha256"] and d["file"]["size"] == (EX / "synthetic_M60.mf4").stat().st_size


def test_measure_bad_channel_is_a_clear_error(capsys):
    argv = ["measure", str(EX / "synthetic_M60.csv"), "--channel", "theta1=KpAng_A1X"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "no channel 'KpAng_A1X'" in err and "did you mean" in err


def _problem(dual, rows):
    data = parse_rows(rows, dual)
    ps, space = prepare(dual, dual.param_set(), ["M"], {}, 0.8)
    return Problem(dual, ps, data, space, CalibrationSettings()), space


def test_decay_row_is_one_sided_and_continuous(dual):
    """A decay row is met (residual 0) where the protocol decays; where it reaches shimmy its
    model value is the nearest speed where the kick decays, checked against protocol runs at
    the neighbouring speeds, and it moves continuously with M (no jump of A/σ)."""
    rows = [
        {"quantity": "decay_kmh", "value": 80.0, "excitation_deg": 10.0, "sigma": 1.0},
        {"quantity": "decay_kmh", "value": 55.0, "excitation_deg": 10.0, "sigma": 1.0},
    ]
    pr, space = _problem(dual, rows)
    th = space.to_scaled(np.array([60.0]))
    ev = pr.evaluate(th)
    assert ev.r[0] == 0.0 and ev.values[0].model == 80.0
    u = ev.values[1].model
    assert u is not None and u > 60.0 and "nearest speed where it decays" in ev.values[1].reason
    assert ev.r[1] == pytest.approx(u - 55.0) and censored_met(pr, ev) == 1
    ps = dual.with_adhesion(dual.param_set({"M": 60.0}), 0.8)
    x0 = dual.excite(math.radians(10.0), ps)
    P = np.array([dual.pvec(ps, v * KMH) for v in (u - 0.1, u)])
    ss = steady_state(dual, np.array([x0, x0]), P)
    amp = np.degrees(ss.amplitude[:, : len(dual.wheels)]).max(axis=1)
    assert amp[0] > 0.5 and amp[1] < 1e-3  # shimmy just below u, decay at u
    r = [pr.evaluate(space.to_scaled(np.array([m]))).r[1] for m in (59.0, 59.5, 60.0)]
    assert np.all(np.abs(np.diff(r)) < 1.0) and r[0] > r[2]  # the fold moves down with M


@pytest.mark.slow
@pytest.mark.parametrize("name", ["synthetic_M60.mf4"])
def test_calibrate_from_the_log_recovers_m(name, capsys):
    """The reduction and the fit in one call: M within 3 % of 60, the profile interval covers
    it, χ²/dof between 0.5 and 2, and a measurement section naming the file."""
    argv = ["calibrate", "--log", str(EX / name), "--fit", "M", "--mu", "0.8", "--starts", "2"]
    assert main(argv + ["--json", "--no-progress"]) == 0
    d = json.loads(capsys.readouterr().out)
    m = d["parameters"]["M"]
    assert abs(m["value"] - TRUTH["M"]) < 0.03 * TRUTH["M"]
    lo, hi = m["ci95_profile"]
    assert lo <= TRUTH["M"] <= hi
    assert 0.5 <= d["chi2_per_dof"] <= 2.0
    met = sum(r["quantity"] == "decay_kmh" and r["residual"] == 0 for r in d["residuals"])
    assert met == 4 and d["dof"] == len(d["residuals"]) - met - 1
    meas = d["measurement"]
    assert meas["file"]["name"] == name and len(meas["file"]["sha256"]) == 64
    assert len(meas["holds"]) == len(TRUTH["holds"])
