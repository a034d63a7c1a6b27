"""Continuation results as files (``shimmy analyze --export``) and restarts from them (``--from``).

The round trip: the folds of the exported branch, restarted from an exported LPC, are found
again within 1e-6 km/h. Both are Newton solutions of the fold system on the same (finer)
shooting mesh from different starts, so they agree to about 1e-9 km/h; a restart on another
branch or a wrong state would miss by orders of magnitude more (the two folds are 61 km/h
apart). The invariants checked besides: at a fold of cycles a Floquet multiplier crosses the
unit circle (the largest non-trivial modulus is 1 there), a regular cycle is stable exactly
when every non-trivial multiplier is inside the unit circle, and the files hold the analysis's
folds and Hopf points.
"""

from __future__ import annotations

import csv
import json

import pytest

from app.cli import main

WHEELS = ["theta1_deg", "theta2_deg", "theta3_deg", "theta4_deg"]


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    d = tmp_path_factory.mktemp("results")
    argv = ["analyze", "--mu", "0.8", "--speeds", "1:120:1", "--export", str(d)]
    return d, argv


@pytest.fixture(scope="module")
def analysis(exported):
    d, argv = exported
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        assert main([*argv, "--json", "--no-progress"]) == 0
    return json.loads(out.getvalue())


def _csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_files_columns_and_units(exported, analysis):
    d, _ = exported
    assert sorted(p.name for p in d.iterdir()) == [
        "branches.csv",
        "branches.json",
        "special_points.csv",
        "special_points.json",
    ]
    rows = _csv(d / "branches.csv")
    assert list(rows[0]) == [
        "branch",
        "point",
        "label",
        "speed_kmh",
        "period_s",
        *WHEELS,
        "stable",
        "floquet_1_abs",
        "floquet_2_abs",
        "floquet_3_abs",
    ]
    js = json.loads((d / "branches.json").read_text())
    assert len(js["rows"]) == len(rows)
    # the analysis splits each branch into runs of one stability, the junction in both
    runs = [b for b in analysis["cycle_branches"] if b["branch"] == 0]
    assert len(rows) == sum(len(b["points"]) for b in runs) - (len(runs) - 1)
    for r, j in zip(rows, js["rows"]):  # the CSV is the JSON's rows
        assert float(r["speed_kmh"]) == j["speed_kmh"] and r["label"] == j["label"]
        assert len(j["state"]) == 22
    sp = _csv(d / "special_points.csv")
    assert list(sp[0])[:5] == ["id", "label", "branch", "point", "speed_kmh"]
    assert {"period_s", *WHEELS, "floquet_1_abs"} <= set(sp[0])
    assert [r["id"] for r in sp] == ["HB1", "HB2", "HB3", "HB4", "LPC1", "LPC2"]


def test_files_hold_the_analysis(exported, analysis):
    d, _ = exported
    sp = _csv(d / "special_points.csv")
    hb = sorted(float(r["speed_kmh"]) for r in sp if r["label"] == "HB")
    assert hb == sorted(h["speed_kmh"] for h in analysis["hopf_points"])
    lpc = sorted(float(r["speed_kmh"]) for r in sp if r["label"] == "LPC")
    # polished on the finer mesh: within the continuation's own mesh error of its folds
    assert lpc == pytest.approx(sorted(analysis["folds_kmh"]), abs=1e-4)


def test_multiplier_invariants(exported):
    d, _ = exported
    for r in _csv(d / "special_points.csv"):
        if r["label"] == "LPC":
            assert abs(float(r["floquet_1_abs"]) - 1.0) < 1e-3, r["id"]
    for r in _csv(d / "branches.csv"):
        if not r["label"]:
            assert (r["stable"] == "True") == (float(r["floquet_1_abs"]) < 1.0), r


@pytest.mark.parametrize("label", ["LPC1", "LPC2"])
def test_restart_from_a_fold_finds_the_same_folds(exported, analysis, capsys, label):
    d, _ = exported
    exported_folds = sorted(
        float(r["speed_kmh"]) for r in _csv(d / "special_points.csv") if r["label"] == "LPC"
    )
    capsys.readouterr()
    assert main(["analyze", "--from", f"{d}:{label}", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "complete" and out["message"] == "closed loop (isola)"
    assert len(out["folds_kmh"]) == 2
    for got, want in zip(out["folds_kmh"], exported_folds):
        assert abs(got - want) < 1e-6


@pytest.mark.parametrize(
    "spec, message",
    [
        ("{d}:LPC9", "no special point LPC9"),
        ("{d}:LPC", "LPC is ambiguous"),
        ("{d}/missing:LPC1", "cannot read"),
        ("{d}", "use DIR:LABEL"),
    ],
)
def test_bad_restart_is_a_clear_error(exported, analysis, capsys, spec, message):
    d, _ = exported
    assert main(["analyze", "--from", spec.format(d=d)]) == 2
    assert message in capsys.readouterr().err


def test_export_to_an_unusable_directory_fails_before_the_work(tmp_path, capsys):
    f = tmp_path / "a-file"
    f.write_text("")
    assert main(["analyze", "--export", str(f)]) == 2
    assert "cannot create" in capsys.readouterr().err
