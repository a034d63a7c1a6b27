"""The request's tyre object: applied at the model's load, stored with the job, 422 naming the
file's line and key when unusable."""

from __future__ import annotations

import json
from pathlib import Path

from dynamics import get_model
from dynamics.sweep import run_sweep
from dynamics.tyres import apply_tyre, parse_tir
from tests.service.test_service import DUAL, client, strip, sweep_body, wait_state

PAC = Path(__file__).resolve().parents[2] / "examples" / "tyres" / "pac2002_185_80R14.tir"
TYRE = {"name": PAC.name, "text": PAC.read_text()}


def test_sync_sweep_with_a_tyre_equals_run_sweep_with_the_reduced_tyre(tmp_path):
    m = get_model(DUAL)
    body = sweep_body(speeds_kmh=[60.0], excitations_deg=[10.0], tyre=TYRE)
    body["parameters"] = {"sigma": 0.9}
    with client(tmp_path) as c:
        r = c.post("/v1/sweeps", json=body)
    assert r.status_code == 200, r.text
    ps, red = apply_tyre(DUAL, m.param_set({"sigma": 0.9}), parse_tir(TYRE["text"]), ["sigma"])
    assert ps["sigma"] == 0.9 and ps["e"] == red.trail and ps["mf_C"] == red.C
    ref = run_sweep(m, ps, [60.0], [10.0]).to_dict()
    assert strip(r.json()) == strip(json.loads(json.dumps(ref)))


def test_the_tyre_is_stored_with_the_job(tmp_path):
    body = sweep_body(speeds_kmh=[60.0], excitations_deg=[10.0], tyre=TYRE)
    with client(tmp_path) as c:
        r = c.post("/v1/sweeps", json=body, headers={"Prefer": "respond-async"})
        assert r.status_code == 202, r.text
        assert wait_state(c, r.json()["id"])["state"] == "done"
        res = c.get(f"/v1/jobs/{r.json()['id']}/result").json()
    assert res["request"]["tyre"] == TYRE


def test_an_unusable_tyre_is_422_naming_line_and_key(tmp_path):
    bad = {
        "name": "bad.tir",
        "text": TYRE["text"].replace("PKY2                     = 1.3856", "PKY2 = x"),
    }
    with client(tmp_path) as c:
        r = c.post("/v1/sweeps", json=sweep_body(tyre=bad))
        r2 = c.post("/v1/sweeps", json=sweep_body(tyre={"text": "no tyre here"}))
    assert r.status_code == 422, r.text
    (d,) = r.json()["detail"]
    assert d["field"] == "tyre" and "bad.tir, line " in d["msg"] and "PKY2" in d["msg"]
    assert r2.status_code == 422 and "not a .tir file" in r2.json()["detail"][0]["msg"]


def test_report_tyre_section_and_provenance():
    import hashlib

    from app.report.content import Report
    from app.report.html import to_html
    from app.report.tyre import tyre_meta, tyre_section

    request = {"model": DUAL, "parameters": {"sigma": 0.9}, "tyre": TYRE}
    sha = hashlib.sha256(TYRE["text"].encode()).hexdigest()
    assert tyre_meta(request) == [("tyre file", f"{PAC.name}, SHA-256 {sha}")]
    assert tyre_meta({"model": DUAL}) == [] and tyre_section({"model": DUAL}) is None
    sec = tyre_section(request)
    assert sha in sec.paragraphs[0] and "PAC2002" in sec.paragraphs[0]
    values, params = sec.tables
    assert ["Dt0", "0.0594759", "m"] in values.rows
    assert "sigma" not in [r[0] for r in params.rows]  # given in parameters: kept
    assert ["e", "0.059475913"] in params.rows
    (fig,) = [f.make() for f in sec.figures]
    assert len(fig.axes[0].get_lines()) == 4  # the two curves and the two axes lines
    html = to_html(Report("t", "s", tyre_meta(request), [sec]))
    assert sha in html and "Reduced values" in html


def test_reduction_route_gives_values_parameters_and_curve(tmp_path):
    body = {"model": DUAL, "parameters": {"Fz": 5000.0}, "tyre": TYRE}
    with client(tmp_path) as c:
        r = c.post("/v1/tyres/reduction", json=body)
        bad = c.post(
            "/v1/tyres/reduction", json={**body, "tyre": {"text": "[MODEL]\nFITTYP = 5\n"}}
        )
        unknown = c.post("/v1/tyres/reduction", json={**body, "parameters": {"nope": 1.0}})
    assert r.status_code == 200, r.text
    d = r.json()
    red = apply_tyre(DUAL, get_model(DUAL).param_set({"Fz": 5000.0}), parse_tir(TYRE["text"]))[1]
    assert d["fz_n"] == 5000.0 and d["D_n"] == red.D and d["sigma_m"] == red.sigma
    assert d["parameters"]["e"] == red.trail and d["formulation"] == "PAC2002"
    curve = d["curve"]
    assert len(curve["slip_deg"]) == len(curve["file_n"]) == len(curve["reduced_n"]) == 81
    assert curve["reduced_n"][40] == 0.0 and curve["reduced_n"][-1] > 3000.0
    assert bad.status_code == 422 and bad.json()["detail"][0]["field"] == "tyre"
    assert "supported: 61 (MF 6.1)" in bad.json()["detail"][0]["msg"]
    assert unknown.status_code == 422
