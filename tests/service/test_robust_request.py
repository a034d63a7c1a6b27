"""Robust recommendations on POST /v1/recommendations: bad boxes are 422 naming the field before
any job exists; a valid box becomes one job whose result carries ``robust``."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from types import SimpleNamespace

import pytest

from app.service.kind_registry import KindRegistry
from app.service.kinds import recommendation as rec_kind
from tests.support.polling import wait_state
from tests.support.service import client, registry

DUAL = "dual_axle_9dof"

ROOT = Path(__file__).resolve().parents[2]
BASE = {"model": DUAL, "speeds_kmh": {"lo": 5, "hi": 100}}


@dataclasses.dataclass
class FakeRobust:
    """Stand-in for a robust Recommendation (the fields the test reads)."""

    mu: list[float]
    status: str
    recommended: dict[str, float]
    robust: dict


def _registry() -> KindRegistry:
    return registry(rec_kind.make_kind(rec_kind.run, FakeRobust))


@pytest.mark.parametrize(
    ("extra", "field"),
    [
        ({"mu_range": [0.8, 0.4]}, "mu_range"),
        ({"mu_range": [0.6, 0.6]}, "mu_range"),
        ({"mu_range": [0.4, 1.5]}, "mu_range"),
        ({"mu_range": [0.4]}, "mu_range"),
        ({"mu_range": [0.4, 0.8], "uncertain": {"Mx": [40, 65]}}, "uncertain.Mx"),
        ({"mu_range": [0.4, 0.8], "uncertain": {"M": [65, 40]}}, "uncertain.M"),
        ({"mu_range": [0.4, 0.8], "uncertain": {"M": [-1, 65]}}, "uncertain.M"),
        ({"mu_range": [0.4, 0.8], "uncertain": {"caster_deg": [1, 2]}}, "uncertain.caster_deg"),
        ({"mu_range": [0.4, 0.8], "mu_cases": [0.8]}, "mu_range"),
        ({}, "mu_cases"),
        (
            {"calibration": {"parameters": {"M": {"ci95_profile": None}}}},
            "calibration.parameters.M",
        ),
        ({"mu_range": [0.4, 0.8], "audit_samples": 10}, "audit_samples"),
        (
            {"mu_range": [0.4, 0.8], "calibration_intervals": {"M": [65, 40]}},
            "calibration_intervals.M",
        ),
    ],
)
def test_bad_robust_requests_are_422_naming_the_field_and_queue_nothing(tmp_path, extra, field):
    with client(tmp_path, kinds=_registry()) as c:
        r = c.post("/v1/recommendations", json={**BASE, **extra})
        jobs = c.get("/v1/jobs").json()
    assert r.status_code == 422, r.text
    fields = [d["field"] for d in r.json()["detail"]]
    assert any(f == field or f.startswith(field + ".") for f in fields), fields
    assert jobs["items"] == []


def test_robust_request_is_one_job_with_the_box(tmp_path, monkeypatch):
    seen = {}

    def fake(model, ps, box, runner=None, audit_samples=0, progress=None, **kw):
        seen.update(box=box.to_dict(), audit_samples=audit_samples, speeds=kw["speeds_kmh"])
        progress(1.0)
        robust = {"box": box.to_dict(), "distance": 1.5, "required_distance": box.required_distance}
        out = {"mu": [0.6] * 4, "status": "ok", "recommended": {"caster_deg": 0.75}}
        return SimpleNamespace(to_dict=lambda: {**out, "robust": robust})

    monkeypatch.setattr(rec_kind, "recommend_robust", fake)
    body = {**BASE, "mu_range": [0.4, 0.8], "uncertain": {"M": [40, 65]}, "audit_samples": 64}
    with client(tmp_path, kinds=_registry()) as c:
        r = c.post("/v1/recommendations", json=body)
        assert r.status_code == 202, r.text
        st = wait_state(c, r.json()["id"])
        res = c.get(f"/v1/jobs/{st['id']}/result").json()
    assert st["state"] == "done", st
    (rec,) = res["result"]["recommendations"]
    assert rec["robust"]["box"]["M"]["lo"] == 40.0 and rec["robust"]["box"]["mu"]["hi"] == 0.8
    assert seen["audit_samples"] == 64 and seen["speeds"] == (5.0, 100.0)
    assert res["request"]["mu_range"] == [0.4, 0.8] and res["request"]["mu_cases"] is None


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["--mu-range", "0.8:0.4", "--uncertain", "M=40:65"], "mu_range"),
        (["--mu-range", "0.4-0.8"], "mu_range"),
        (["--mu-range", "0.4:0.8", "--uncertain", "Mx=40:65"], "uncertain.Mx"),
        (["--mu-range", "0.4:0.8", "--uncertain", "M=65:40"], "uncertain.M"),
        (["--mu-range", "0.4:0.8", "--uncertain", "k_t1=1e5:2e5"], "uncertain.k_t1"),
        (["--mu-range", "0.4:0.8", "--mu", "0.8"], "mu"),
        (["--calibration", "/nonexistent/fit.json"], "calibration"),
        (["--calibration", "NOCI"], "calibration.parameters.M"),
    ],
)
def test_cli_rejects_a_bad_box_before_any_work(argv, field, tmp_path, capsys):
    from app.cli import main

    noci = tmp_path / "fit.json"
    noci.write_text('{"parameters": {"M": {"value": 50.0, "ci95_profile": null}}}')
    argv = [str(noci) if a == "NOCI" else a for a in argv]
    rc = main(["recommend", "--no-progress", *argv])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith(f"shimmy: error: {field}: "), err


# ------------------------------------------------------------- a real calibration as the box
CAL_CSV = ROOT / "examples/calibration/synthetic_M.csv"


@pytest.fixture(scope="module")
def calibration_json(tmp_path_factory) -> Path:
    """What ``shimmy calibrate --json`` writes for the shipped synthetic data (M fitted, one
    start, with the profile interval): the file ``--calibration`` reads."""
    import contextlib
    import io

    from app.cli import main

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        rc = main(
            ["calibrate", "--no-progress", "--data", str(CAL_CSV), "--fit", "M", "--starts", "1"]
            + ["--json"]
        )
    assert rc == 0
    path = tmp_path_factory.mktemp("cal") / "fit.json"
    path.write_text(out.getvalue())
    return path


def _captured_box(monkeypatch) -> dict:
    """recommend_robust replaced by a stand-in that records the box it was given."""
    import optimizer.robust_recommend as rr

    seen: dict = {}

    def fake(model, ps, box, *a, **kw):
        seen["box"] = box.to_dict()
        raise SystemExit(0)

    monkeypatch.setattr(rr, "recommend_robust", fake)
    return seen


def test_cli_calibration_file_from_shimmy_calibrate_supplies_the_box(
    calibration_json, monkeypatch, tmp_path
):
    from app.cli import main

    fit = json.loads(calibration_json.read_text())["parameters"]["M"]
    lo, hi = fit["ci95_profile"]
    assert lo < fit["value"] < hi  # the synthetic data were made at M = 60 N·m
    seen = _captured_box(monkeypatch)
    argv = ["recommend", "--no-progress", "--mu-range", "0.4:0.8", "--json"]
    with pytest.raises(SystemExit):
        main([*argv, "--calibration", str(calibration_json)])
    M = seen["box"]["M"]
    assert (M["lo"], M["hi"], M["source"]) == (lo, hi, "calibration")
    assert seen["box"]["mu"]["lo"] == 0.4
    # a flat upper side (not identifiable there): its end is the fit's upper bound
    d = json.loads(calibration_json.read_text())
    d["parameters"]["M"].update(
        ci95_profile=[lo, None], ci95=None, identifiable=False, flat_side="upper"
    )
    flat = tmp_path / "flat.json"
    flat.write_text(json.dumps(d))
    with pytest.raises(SystemExit):
        main([*argv, "--calibration", str(flat)])
    assert (seen["box"]["M"]["lo"], seen["box"]["M"]["hi"]) == (lo, fit["bounds"][1])
    # an explicit interval wins over the calibration's
    with pytest.raises(SystemExit):
        main([*argv, "--calibration", str(calibration_json), "--uncertain", "M=40:65"])
    assert seen["box"]["M"]["lo"] == 40.0 and seen["box"]["M"]["source"] == "uncertain"


def test_service_robust_box_from_a_calibration_job(tmp_path, monkeypatch):
    """A finished calibration job named with mu_range, or alone without mu_cases, makes the
    request robust: its 95 % intervals join the box and its fitted value is the nominal one;
    named with mu_cases it stays a per-μ recommendation."""
    from app.service.kinds import calibration as cal_kind
    from tests.service.test_calibration_service import body as cal_body

    boxes, per_mu = [], []

    def fake(model, ps, box, runner=None, audit_samples=0, progress=None, **kw):
        boxes.append((box.to_dict(), ps.values["M"]))
        robust = {"box": box.to_dict(), "distance": 1.5, "required_distance": box.required_distance}
        out = {"mu": [0.6] * 4, "status": "ok", "recommended": {"caster_deg": 0.75}}
        return SimpleNamespace(to_dict=lambda: {**out, "robust": robust})

    monkeypatch.setattr(rec_kind, "recommend_robust", fake)
    monkeypatch.setattr(rec_kind, "recommend", lambda model, ps, **kw: per_mu.append(kw) or [])
    reg = _registry()
    reg.register(cal_kind.KIND)
    with client(tmp_path, kinds=reg) as c:
        cal = c.post("/v1/calibrations", json=cal_body()).json()["id"]
        assert wait_state(c, cal, timeout=120)["state"] == "done"
        fitted = c.get(f"/v1/jobs/{cal}/result").json()["result"]["parameters"]["M"]
        for extra in (
            {"mu_range": [0.4, 0.8], "audit_samples": 64},
            {},
            {"mu_cases": [0.8]},
        ):
            r = c.post("/v1/recommendations", json={**BASE, **extra, "calibration_job_id": cal})
            assert r.status_code == 202, r.text
            assert wait_state(c, r.json()["id"])["state"] == "done"
    lo, hi = fitted["ci95"]  # the job ran without profiles: Wald
    (with_mu, M_nom), (alone, _) = boxes
    assert set(with_mu) == {"mu", "M"} and set(alone) == {"M"}
    assert (with_mu["M"]["lo"], with_mu["M"]["hi"], with_mu["M"]["source"]) == (
        lo,
        hi,
        "calibration",
    )
    assert M_nom == fitted["value"]
    assert len(per_mu) == 1 and per_mu[0]["mu_cases"] == [0.8]
