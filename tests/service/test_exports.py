"""The export routes: ``POST /v1/exports/fmu`` (an FMU job and its download) and
``GET /v1/jobs/{id}/export.zip`` (result tables as files), with ownership and bad input."""

from __future__ import annotations

import csv
import hashlib
import io
import json
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile

import pytest
from fmpy.validation import validate_fmu

from app.service.executors import Executor, JobSink, Task
from app.service.export_files import _with_unit
from app.service.kinds import analysis, fmu_export
from app.service.kinds import map as map_kind
from app.service.users import Users
from dynamics import get_model
from dynamics.fmu import find_compiler
from dynamics.fmu.errors import CompilerNotFoundError
from tests.support.polling import wait_state
from tests.support.service import client, fake_recommendation, registry

DUAL = "dual_axle_9dof"
FMU = "/v1/exports/fmu"


def _has_compiler() -> bool:
    try:
        find_compiler()
    except CompilerNotFoundError:
        return False
    return True


needs_cc = pytest.mark.skipif(not _has_compiler(), reason="no C compiler (gcc) on this machine")


class HoldExecutor(Executor):
    """Keeps every job queued (nothing runs): the states before a job is done."""

    name = "hold"

    def start(self, sink: JobSink) -> None:
        self.sink = sink

    def submit(self, task: Task) -> None:
        pass

    def cancel(self, job_id: str) -> None:
        self.sink.job_cancelled(job_id)

    def shutdown(self) -> list[str]:
        return []


@pytest.fixture
def tmpdir_of_jobs(tmp_path, monkeypatch):
    """The temporary directory the export jobs build in (empty again after every job)."""
    d = tmp_path / "tmp"
    d.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(d))
    return d


def kinds():
    return registry(fmu_export.KIND, sweep=False)


def bearer(key: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {key}"}


def done_job(c, kind: str, request: dict, result: dict, owner: str | None = None) -> str:
    """A finished job of ``kind`` with ``result``, written straight into the store."""
    store = c.app.state.service.manager.store
    rec = store.create(kind, request, owner=owner)
    assert store.mark_running(rec.id) and store.complete(rec.id, result)
    return rec.id


def export(c, body: dict, headers=None) -> dict:
    r = c.post(FMU, json=body, headers=headers)
    assert r.status_code == 202, r.text
    return wait_state(c, r.json()["id"], headers=headers, timeout=300)


def fmu_file(c, job_id: str, headers=None) -> zipfile.ZipFile:
    r = c.get(f"/v1/jobs/{job_id}/fmu", headers=headers)
    assert r.status_code == 200, r.text
    assert r.headers["content-type"] == "application/octet-stream"
    assert "attachment" in r.headers["content-disposition"]
    return r, zipfile.ZipFile(io.BytesIO(r.content))


def starts(zf: zipfile.ZipFile) -> dict[str, tuple[str, float | None]]:
    """name -> (causality, start) of every variable of modelDescription.xml."""
    root = ET.fromstring(zf.read("modelDescription.xml"))
    out = {}
    for sv in root.iter("ScalarVariable"):
        real = sv.find("Real")
        start = real.get("start") if real is not None else None
        out[sv.get("name")] = (sv.get("causality"), None if start is None else float(start))
    return out


def problem_fields(r) -> list[str]:
    assert r.status_code == 422, r.text
    return [e["field"] for e in r.json()["detail"]]


@needs_cc
def test_the_fmu_of_a_parameter_set_is_the_jobs_download(tmp_path, tmpdir_of_jobs):
    with client(tmp_path, kinds=kinds()) as c:
        body = {"model": DUAL, "parameters": {"caster_deg": 2.0}, "kind": "cs"}
        st = export(c, body)
        assert st["state"] == "done", st
        r, zf = fmu_file(c, st["id"])
        result = c.get(f"/v1/jobs/{st['id']}/result").json()["result"]
    assert f'filename="{DUAL}-cs.fmu"' in r.headers["content-disposition"]
    assert hashlib.sha256(r.content).hexdigest() == result["sha256"]
    assert len(r.content) == result["size_bytes"]
    names = zf.namelist()
    assert f"binaries/linux64/{DUAL}.so" in names and "resources/provenance.json" in names
    root = ET.fromstring(zf.read("modelDescription.xml"))
    assert root.find("CoSimulation") is not None and root.find("ModelExchange") is None
    var = starts(zf)
    assert var["caster_deg"] == ("parameter", 2.0)  # the request's value, in its edge unit
    assert var["speed_kmh"][0] == "input" and var["theta1_deg"][0] == "output"
    prov = json.loads(zf.read("resources/provenance.json"))
    assert prov["overrides"] == {"caster_deg": 2.0} and prov["calibration"] is None
    assert result["source"] == "request"
    assert list(tmpdir_of_jobs.iterdir()) == []  # nothing of the build left behind
    path = tmp_path / result["file_name"]
    path.write_bytes(r.content)
    assert validate_fmu(str(path)) == []  # FMPy finds nothing wrong with the served file


@needs_cc
def test_a_recommendation_jobs_design_and_a_calibrations_fit_go_into_the_fmu(
    tmp_path, tmpdir_of_jobs
):
    model = get_model(DUAL)
    ref = model.param_set().edge_dict()
    with client(tmp_path, kinds=kinds()) as c:
        rec = done_job(
            c,
            "recommendation",
            {"model": DUAL, "parameters": {"k_t1": 300000.0}},
            {"recommendations": [{"mu": [0.6, 0.6, 0.7, 0.7], "recommended": {"caster_deg": 1.5}}]},
        )
        value = ref["k_t1"] * 1.25
        cal = done_job(
            c,
            "calibration",
            {"model": DUAL},
            {"status": "ok", "parameters": {"k_t1": {"value": value}}},
        )
        st_rec = export(c, {"model": DUAL, "recommendation_job_id": rec, "kind": "me"})
        st_cal = export(
            c, {"model": DUAL, "calibration_job_id": cal, "parameters": {"caster_deg": 3.0}}
        )
        assert st_rec["state"] == st_cal["state"] == "done", (st_rec, st_cal)
        _, zf_rec = fmu_file(c, st_rec["id"])
        _, zf_cal = fmu_file(c, st_cal["id"])
    var = starts(zf_rec)
    root = ET.fromstring(zf_rec.read("modelDescription.xml"))
    assert root.find("ModelExchange") is not None
    assert var["caster_deg"][1] == 1.5  # the recommended design
    assert var["k_t1"][1] == 300000.0  # on the parameter set the recommendation was made for
    assert [var[f"mu{k}"][1] for k in range(1, 5)] == [0.6, 0.6, 0.7, 0.7]  # its adhesion case
    assert f"recommendation job {rec}" in root.get("description")
    var = starts(zf_cal)
    assert var["k_t1"][1] == pytest.approx(value, rel=1e-12)  # the fitted value
    assert var["caster_deg"][1] == 3.0  # a parameter given in the request wins
    prov = json.loads(zf_cal.read("resources/provenance.json"))
    assert prov["calibration"]["source"] == f"calibration job {cal}"


def test_bad_parameters_and_source_jobs_are_refused_before_anything_is_queued(tmp_path):
    with client(tmp_path, kinds=kinds(), executor=HoldExecutor()) as c:
        users = Users(c.app.state.service.store.engine)
        alice = users.add("alice")
        users.add("bob")
        hdr = bearer(alice)
        r = c.post(FMU, json={"model": DUAL, "parameters": {"castor_deg": 2.0}}, headers=hdr)
        assert problem_fields(r) == ["parameters.castor_deg"]
        r = c.post(FMU, json={"model": DUAL, "parameters": {"caster_deg": 90.0}}, headers=hdr)
        assert problem_fields(r) == ["parameters.caster_deg"]
        r = c.post(FMU, json={"model": DUAL, "kind": "fmi3"}, headers=hdr)
        assert problem_fields(r) == ["kind"]

        bobs = done_job(c, "recommendation", {"model": DUAL}, {"recommendations": []}, "bob")
        r = c.post(FMU, json={"model": DUAL, "recommendation_job_id": bobs}, headers=hdr)
        nobody = uuid.uuid4().hex
        r2 = c.post(FMU, json={"model": DUAL, "recommendation_job_id": nobody}, headers=hdr)
        assert r.status_code == r2.status_code == 404, r.text
        assert r.json()["detail"].replace(bobs, nobody) == r2.json()["detail"]

        store = c.app.state.service.manager.store
        queued = store.create("calibration", {"model": DUAL}, owner="alice").id
        r = c.post(FMU, json={"model": DUAL, "calibration_job_id": queued}, headers=hdr)
        assert r.status_code == 409 and "queued" in r.json()["detail"], r.text

        sweep = done_job(c, "sweep", {"model": DUAL}, {"cases": []}, "alice")
        r = c.post(FMU, json={"model": DUAL, "calibration_job_id": sweep}, headers=hdr)
        assert problem_fields(r) == ["calibration_job_id"]
        seven = done_job(
            c,
            "recommendation",
            {"model": "whole_vehicle_7dof"},
            {"recommendations": [{"mu": [0.8], "recommended": {}}]},
            "alice",
        )
        r = c.post(FMU, json={"model": DUAL, "recommendation_job_id": seven}, headers=hdr)
        assert problem_fields(r) == ["recommendation_job_id"]
        out_of_range = done_job(
            c,
            "recommendation",
            {"model": DUAL},
            {"recommendations": [{"mu": [0.8] * 4, "recommended": {"caster_deg": 99.0}}]},
            "alice",
        )
        r = c.post(FMU, json={"model": DUAL, "recommendation_job_id": out_of_range}, headers=hdr)
        assert r.status_code == 422 and "caster_deg" in r.text, r.text
        r = c.post(
            FMU,
            json={"model": DUAL, "recommendation_job_id": out_of_range, "recommendation_index": 1},
            headers=hdr,
        )
        assert problem_fields(r) == ["recommendation_index"]
        r = c.post(FMU, json={"model": DUAL, "applied": {"caster_deg": 1.0}}, headers=hdr)
        assert problem_fields(r) == ["applied"]
        jobs = c.get("/v1/jobs", params={"kind": "fmu_export"}, headers=hdr).json()
        assert jobs["total"] == 0  # nothing was queued


def test_the_download_waits_for_the_job_and_belongs_to_its_owner(tmp_path):
    with client(tmp_path, kinds=kinds(), executor=HoldExecutor()) as c:
        users = Users(c.app.state.service.store.engine)
        alice, bob = users.add("alice"), users.add("bob")
        r = c.post(FMU, json={"model": DUAL}, headers=bearer(alice))
        assert r.status_code == 202, r.text
        job = r.json()["id"]
        r = c.get(f"/v1/jobs/{job}/fmu", headers=bearer(alice))
        assert r.status_code == 409 and "queued" in r.json()["detail"]
        r = c.get(f"/v1/jobs/{job}/fmu", headers=bearer(bob))
        assert r.status_code == 404
        r = c.get(f"/v1/jobs/{job}/fmu")
        assert r.status_code == 401
        sweep = done_job(c, "sweep", {"model": DUAL}, {"cases": []}, "alice")
        r = c.get(f"/v1/jobs/{sweep}/fmu", headers=bearer(alice))
        assert r.status_code == 409 and "no FMU" in r.json()["detail"]


def test_without_a_compiler_the_job_fails_with_that_reason(tmp_path, tmpdir_of_jobs, monkeypatch):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    with client(tmp_path, kinds=kinds()) as c:
        st = export(c, {"model": DUAL})
        assert st["state"] == "failed", st
        assert "not an executable C compiler" in st["error"]["reason"], st
        r = c.get(f"/v1/jobs/{st['id']}/fmu")
        assert r.status_code == 409 and "not an executable C compiler" in r.json()["detail"]
    assert list(tmpdir_of_jobs.iterdir()) == []


# --------------------------------------------------------------------------- export.zip
def files_kinds():
    return registry(analysis.KIND, map_kind.KIND, fake_recommendation(), fmu_export.KIND)


def export_zip(c, job_id: str, headers=None) -> dict[str, str]:
    r = c.get(f"/v1/jobs/{job_id}/export.zip", headers=headers)
    assert r.status_code == 200, r.text
    assert r.headers["content-type"] == "application/octet-stream"
    zf = zipfile.ZipFile(io.BytesIO(r.content))
    return {n: zf.read(n).decode() for n in zf.namelist()}


def table(text: str) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(text)))


def job_of(c, path: str, body: dict) -> tuple[str, dict]:
    r = c.post(path, json=body, headers={"Prefer": "respond-async"})
    assert r.status_code == 202, r.text
    st = wait_state(c, r.json()["id"], timeout=600)
    assert st["state"] == "done", st
    return st["id"], c.get(f"/v1/jobs/{st['id']}/result").json()["result"]


def test_a_sweeps_files_are_its_amplitude_table_with_units(tmp_path):
    speeds, excitations = [40.0, 65.0], [2.0, 10.0]
    with client(tmp_path, kinds=files_kinds()) as c:
        body = {"model": DUAL, "speeds_kmh": speeds, "excitations_deg": excitations}
        job, result = job_of(c, "/v1/sweeps", body)
        files = export_zip(c, job)
    assert set(files) == {"amplitudes.csv", "coexistence.csv", "result.json"}
    rows = table(files["amplitudes.csv"])
    wheels = [f"{w}_deg" for w in get_model(DUAL).wheels]
    assert list(rows[0])[:2] == ["speed_kmh", "excitation_deg"]
    assert set(wheels) <= set(rows[0])
    assert [(float(r["speed_kmh"]), float(r["excitation_deg"])) for r in rows] == [
        (v, e) for v in speeds for e in excitations
    ]
    for r in rows:  # every amplitude is a finite angle, as stored
        i, j = speeds.index(float(r["speed_kmh"])), excitations.index(float(r["excitation_deg"]))
        for w in get_model(DUAL).wheels:
            assert float(r[f"{w}_deg"]) == result["amplitude_deg"][w][i][j]
    co = table(files["coexistence.csv"])
    assert all(float(x["lo_kmh"]) <= float(x["hi_kmh"]) for x in co)
    stored = json.loads(files["result.json"])
    assert stored["request"]["speeds_kmh"] == speeds and stored["result"] == result


def test_an_analysis_gives_branches_and_labelled_special_points(tmp_path):
    with client(tmp_path, kinds=files_kinds()) as c:
        body = {"model": DUAL, "speeds_kmh": {"lo": 5.0, "hi": 100.0, "step": 5.0}}
        job, result = job_of(c, "/v1/analyses", body)
        files = export_zip(c, job)
    assert {"branches.csv", "special_points.csv", "branches.json", "special_points.json"} <= set(
        files
    )
    branches = table(files["branches.csv"])
    points = sum(len(b["points"]) for b in result["cycle_branches"])
    assert len(branches) == points > 0
    lo, hi = result["speed_range_kmh"]
    for r in branches:
        assert lo - 1e-9 <= float(r["speed_kmh"]) <= hi + 1e-9
        assert float(r["period_s"]) > 0 and float(r["floquet_1_abs"]) >= 0
        # stable runs have every non-trivial multiplier inside the unit circle
        if r["stable"] == "True":
            assert float(r["floquet_1_abs"]) < 1 + 1e-6
    special = table(files["special_points.csv"])
    labels = [r["label"] for r in special]
    assert set(labels) <= {"HB", "LPC", "PD", "NS", "TIP"}
    assert labels.count("HB") == len(result["hopf_points"]) > 0
    assert labels.count("LPC") == sum(s["kind"] == "LPC" for s in result["special_points"])
    for label in set(labels):  # numbered per label in file order: HB1, HB2, ...
        ids = [r["id"] for r in special if r["label"] == label]
        assert ids == [f"{label}{k}" for k in range(1, len(ids) + 1)]
    for r in special:
        if r["label"] == "HB":  # a Hopf point's period is the inverse of its frequency
            assert float(r["period_s"]) * float(r["frequency_hz"]) == pytest.approx(1.0)
    rows = json.loads(files["special_points.json"])["rows"]
    assert [r["id"] for r in rows] == [r["id"] for r in special]


def test_a_maps_files_are_one_row_per_axle_and_grid_point(tmp_path):
    body = {
        "model": DUAL,
        "x": {"name": "caster_deg", "lo": 1.5, "hi": 3.5, "step": 1.0},
        "y": {"name": "mu", "lo": 0.6, "hi": 0.8, "step": 0.2},
        "speeds_kmh": [65.0],
        "excitations_deg": [2.0, 10.0],
    }
    with client(tmp_path, kinds=files_kinds()) as c:
        job, result = job_of(c, "/v1/maps", body)
        files = export_zip(c, job)
    rows = table(files["map.csv"])
    summary = result["summary"]
    assert list(rows[0])[:3] == ["axle", "caster_deg", "mu"]
    assert len(rows) == len(summary["axles"]) * 3 * 2
    assert {(float(r["caster_deg"]), float(r["mu"])) for r in rows} == {
        (x, y) for x in (1.5, 2.5, 3.5) for y in (0.6, 0.8)
    }
    for axle in summary["axles"]:  # the summary's maximum is the table's
        got = max(float(r["max_amplitude_deg"]) for r in rows if r["axle"] == axle)
        assert got == pytest.approx(summary["max_amplitude_deg"][axle], rel=1e-6)
    assert "npz_base64" not in json.loads(files["result.json"])["result"]


def test_a_recommendations_files_and_the_routes_answers(tmp_path):
    with client(tmp_path, kinds=files_kinds()) as c:
        job, result = job_of(c, "/v1/recommendations", {"model": DUAL, "mu_cases": [0.6, 0.8]})
        files = export_zip(c, job)
        fmu_job = done_job(c, "fmu_export", {"model": DUAL}, {"model": DUAL})
        r = c.get(f"/v1/jobs/{fmu_job}/export.zip")
        assert r.status_code == 409 and "no result files" in r.json()["detail"]
    rows = table(files["recommendations.csv"])
    assert [r["mu"] for r in rows] == ["0.6", "0.8"]  # one row per case, its adhesion
    assert [float(r["recommended_caster_deg"]) for r in rows] == [
        x["recommended"]["caster_deg"] for x in result["recommendations"]
    ]
    with client(tmp_path / "users", kinds=files_kinds(), executor=HoldExecutor()) as c:
        users = Users(c.app.state.service.store.engine)
        alice, bob = users.add("alice"), users.add("bob")
        r = c.post(
            "/v1/sweeps",
            json={"model": DUAL, "speeds_kmh": [40.0]},
            headers={**bearer(alice), "Prefer": "respond-async"},
        )
        assert r.status_code == 202, r.text
        queued = r.json()["id"]
        r = c.get(f"/v1/jobs/{queued}/export.zip", headers=bearer(alice))
        assert r.status_code == 409 and "queued" in r.json()["detail"]
        r = c.get(f"/v1/jobs/{queued}/export.zip", headers=bearer(bob))
        assert r.status_code == 404


def test_units_go_into_column_names_that_lack_them():
    assert _with_unit("caster_deg", "deg") == "caster_deg"
    assert _with_unit("nominal_k_t1", "N/m") == "nominal_k_t1 [N/m]"
    assert _with_unit("mu", "") == "mu"
    assert _with_unit("r_amplitude", "deg/s") == "r_amplitude [deg/s]"
