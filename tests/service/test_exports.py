"""The export routes: ``POST /v1/exports/fmu`` (an FMU job and its download) and
``GET /v1/jobs/{id}/export.zip`` (result tables as files), with ownership and bad input."""

from __future__ import annotations

import hashlib
import io
import json
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile

import pytest

from app.service.executors import Executor, JobSink, Task
from app.service.kinds import fmu_export
from app.service.users import Users
from dynamics import get_model
from dynamics.fmu import find_compiler
from dynamics.fmu.errors import CompilerNotFoundError
from tests.support.polling import wait_state
from tests.support.service import client, registry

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
