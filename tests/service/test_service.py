"""In-process tests of the HTTP service (TestClient; tiny sweeps; fake job kinds)."""

from __future__ import annotations

import dataclasses
import json
import math
import re
import time

import pytest

from app.service.executors import LocalProcessExecutor
from app.service.kind_registry import REGISTRY, KindRegistry
from app.service.kinds import load as load_kinds
from app.service.schemas.results import result_dataclasses
from dynamics import get_model, list_models
from dynamics.sweep import MAX_CASES, SweepReport, run_sweep
from tests.support.jobs import fake_analysis_job
from tests.support.polling import wait_state
from tests.support.service import client

DUAL = "dual_axle_9dof"


def sweep_body(**kw):
    body = {"model": DUAL, "speeds_kmh": [40.0, 60.0], "excitations_deg": [2.0, 10.0]}
    body.update(kw)
    return body


def strip(rep: dict) -> dict:
    return {k: v for k, v in rep.items() if k != "wall_seconds"}


# ----------------------------------------------------------------------------- models
def test_models_lists_every_parameter_from_the_specs(tmp_path):
    with client(tmp_path) as c:
        r = c.get("/v1/models")
    assert r.status_code == 200
    body = r.json()
    assert sorted(m["name"] for m in body["models"]) == list_models()
    for m in body["models"]:
        model = get_model(m["name"])
        assert m == json.loads(json.dumps(model.info()))  # exactly Model.info(), nothing lost
        names = [p["name"] for p in m["parameters"]]
        assert names == [s.edge_name for s in model.params]
    dual = next(m for m in body["models"] if m["name"] == DUAL)
    caster = next(p for p in dual["parameters"] if p["si_name"] == "caster")
    assert caster["name"] == "caster_deg" and caster["unit"] == "deg"
    assert math.isclose(caster["max"], 10.0)
    assert body["limits"]["max_cases"] == MAX_CASES


def test_request_schema_is_generated_from_the_param_specs(tmp_path):
    with client(tmp_path) as c:
        schema = c.get("/openapi.json").json()["components"]["schemas"]
    for name in list_models():
        model = get_model(name)
        comp = next(
            v
            for k, v in schema.items()
            if k.endswith("Parameters") and k.lower().startswith(name.replace("_", "")[:6])
        )
        assert comp["additionalProperties"] is False
        assert list(comp["properties"]) == [s.edge_name for s in model.params]
        for s in model.params:
            prop = comp["properties"][s.edge_name]
            assert math.isclose(prop["minimum"], s.to_edge(s.lo), abs_tol=1e-12)
            assert math.isclose(prop["maximum"], s.to_edge(s.hi), abs_tol=1e-12)
            unit = s.edge_unit or s.unit
            assert prop.get("x-unit") == (None if unit == "-" else unit)
            assert prop["examples"] == [prop["default"]] and prop["description"]


# ----------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    "body, field",
    [
        (sweep_body(parameters={"no_such_param": 1.0}), "parameters.no_such_param"),
        (sweep_body(parameters={"caster": 0.04}), "parameters.caster"),  # SI name: edge is _deg
        (sweep_body(parameters={"I1": -1.0}), "parameters.I1"),  # negative inertia
        (sweep_body(parameters={"J2": 0.0}), "parameters.J2"),
        (sweep_body(parameters={"caster_deg": 11.0}), "parameters.caster_deg"),
        (sweep_body(parameters={"caster_deg": "2.5"}), "parameters.caster_deg"),  # wrong type
        (sweep_body(parameters={"caster_deg": True}), "parameters.caster_deg"),
        (sweep_body(mu=1.5), "mu"),  # out-of-range μ
        (sweep_body(mu=0.0), "mu"),
        (sweep_body(mu=[0.8, 0.8]), "mu"),  # neither one nor one per wheel
        (sweep_body(mu=[0.8, 0.8, 0.8, 2.0]), "mu.3"),
        (sweep_body(mu="0.8"), "mu"),
        (sweep_body(speeds_kmh={"lo": 0, "hi": 400, "step": 0.001}), "speeds_kmh"),
        (
            sweep_body(speeds_kmh={"lo": 0, "hi": 400, "step": 0.04}, excitations_deg=[2, 10]),
            "speeds_kmh",
        ),  # 10001 × 2 cases: oversized grid
        (sweep_body(speeds_kmh=[50.0] * (MAX_CASES + 1)), "speeds_kmh"),
        (sweep_body(speeds_kmh={"lo": 50, "hi": 40, "step": 1}), "speeds_kmh"),
        (sweep_body(speeds_kmh=[500.0]), "speeds_kmh.0"),
        (sweep_body(speeds_kmh=[]), "speeds_kmh"),
        (sweep_body(excitations_deg=[0.0]), "excitations_deg.0"),
        (sweep_body(excitations_deg=[60.0]), "excitations_deg.0"),
        (sweep_body(preset="no_such_preset"), "preset"),
        (sweep_body(extra_field=1), "extra_field"),
        ({"speeds_kmh": [40.0]}, "model"),
        (sweep_body(model="no_such_model"), "model"),
    ],
)
def test_invalid_requests_are_422_naming_the_field(tmp_path, body, field):
    with client(tmp_path) as c:
        r = c.post("/v1/sweeps", json=body)
    assert r.status_code == 422, r.text
    fields = [d["field"] for d in r.json()["detail"]]
    assert field in fields, fields
    assert all(d["loc"][0] == "body" for d in r.json()["detail"])


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity", "1e999"])
def test_non_finite_numbers_are_422_naming_the_field(tmp_path, literal):
    head = '{"model": "dual_axle_9dof", "speeds_kmh": [40], '
    raw = head + '"parameters": {"caster_deg": ' + literal + "}}"
    raw_mu = head + '"mu": ' + literal + "}"
    hdr = {"content-type": "application/json"}
    with client(tmp_path) as c:
        r = c.post("/v1/sweeps", content=raw, headers=hdr)
        r2 = c.post("/v1/sweeps", content=raw_mu, headers=hdr)
    assert r.status_code == 422
    assert [d["field"] for d in r.json()["detail"]] == ["parameters.caster_deg"]
    assert r2.status_code == 422 and r2.json()["detail"][0]["field"].startswith("mu")


def test_schema_bounds_match_what_the_numerics_accept():
    m = get_model(DUAL)
    from dynamics.errors import ParameterError

    with pytest.raises(ParameterError):
        run_sweep(m, m.param_set(), [400.01], [2.0])
    with pytest.raises(ParameterError):
        run_sweep(m, m.param_set(), [40.0], [45.01])


def test_recommendation_checks_mu_cases_and_bounds(tmp_path):
    body = {"model": DUAL, "mu_cases": [[0.8, 0.8, 0.8]], "speeds_kmh": {"lo": 5, "hi": 100}}
    with client(tmp_path) as c:
        r = c.post("/v1/recommendations", json=body)
        r2 = c.post(
            "/v1/recommendations",
            json={**body, "mu_cases": [0.8], "speeds_kmh": {"lo": 50, "hi": 40}},
        )
    assert r.status_code == 422
    assert r.json()["detail"][0]["field"] == "mu_cases.0"
    assert r2.status_code == 422 and r2.json()["detail"][0]["field"] == "speeds_kmh"


# ----------------------------------------------------------------------------- sweeps
def test_small_sweep_is_synchronous_and_equals_run_sweep(tmp_path):
    m = get_model(DUAL)
    body = sweep_body(parameters={"caster_deg": 3.0}, mu=[0.8, 0.8, 0.6, 0.6])
    with client(tmp_path) as c:
        r = c.post("/v1/sweeps", json=body)
    assert r.status_code == 200, r.text
    ref = run_sweep(
        m, m.param_set({"caster_deg": 3.0}), [40.0, 60.0], [2.0, 10.0], mu=[0.8, 0.8, 0.6, 0.6]
    ).to_dict()
    assert strip(r.json()) == strip(json.loads(json.dumps(ref)))


def test_large_sweep_is_a_job_and_its_result_equals_the_sync_answer(tmp_path):
    body = sweep_body(speeds_kmh={"lo": 40, "hi": 60, "step": 20})
    with client(tmp_path, sync_limits={"sweep": 3}) as c:
        r = c.post("/v1/sweeps", json=body)
        assert r.status_code == 202, r.text
        job = r.json()
        assert r.headers["location"] == f"/v1/jobs/{job['id']}" == job["links"]["self"]
        assert job["state"] == "queued" and job["kind"] == "sweep"
        st = wait_state(c, job["id"])
        assert st["state"] == "done" and st["progress"] == 1.0
        assert st["started_at"] and st["finished_at"]
        res = c.get(f"/v1/jobs/{job['id']}/result").json()
        assert res["kind"] == "sweep" and res["request"]["speeds_kmh"] == {
            "lo": 40.0,
            "hi": 60.0,
            "step": 20.0,
        }
        assert res["request"]["parameters"] == {}
    with client(tmp_path / "b") as c:
        sync = c.post("/v1/sweeps", json=body).json()
    assert strip(res["result"]) == strip(sync)


def test_prefer_respond_async_forces_a_job(tmp_path):
    with client(tmp_path) as c:
        r = c.post(
            "/v1/sweeps", json=sweep_body(speeds_kmh=[40.0]), headers={"Prefer": "respond-async"}
        )
        assert r.status_code == 202
        assert wait_state(c, r.json()["id"])["state"] == "done"


# ----------------------------------------------------------------------------- job kinds
def test_recommendation_is_always_a_job_with_location(tmp_path):
    body = {"model": DUAL, "mu_cases": [0.3, 0.8], "speeds_kmh": {"lo": 5, "hi": 100}}
    with client(tmp_path) as c:
        r = c.post("/v1/recommendations", json=body)
        assert r.status_code == 202, r.text
        job_id = r.json()["id"]
        assert r.headers["location"] == f"/v1/jobs/{job_id}"
        events = sse(c, job_id)
        assert events[-1]["state"] == "done"
        res = c.get(f"/v1/jobs/{job_id}/result").json()
    assert res["kind"] == "recommendation"
    assert [x["mu"] for x in res["result"]["recommendations"]] == [[0.3], [0.8]]
    assert res["request"]["mu_cases"] == [0.3, 0.8]


def test_numerical_failure_is_a_failed_job_with_reason_not_a_500(tmp_path):
    with client(tmp_path) as c:
        r = c.post("/v1/test-fail", json={"reason": "continuation did not converge at 61 km/h"})
        st = wait_state(c, r.json()["id"])
        res = c.get(f"/v1/jobs/{st['id']}/result")
    assert st["state"] == "failed"
    assert st["error"] == {
        "type": "ShimmyError",
        "reason": "continuation did not converge at 61 km/h",
    }
    assert res.status_code == 409 and "continuation did not converge" in res.json()["detail"]


def test_a_kind_built_on_another_run_function_serves_its_route_and_schema(tmp_path):
    """make_kind takes the numerics as arguments: a fake run function and result type give
    POST /v1/analyses with that result schema, synchronous and as a job."""
    from app.service.kinds import analysis as analysis_kind

    @dataclasses.dataclass
    class StabilityReport:
        """Fake stability report."""

        model: str
        hopf_speeds_kmh: list[float]
        n_speeds: int

    reg = KindRegistry(
        [REGISTRY["sweep"], analysis_kind.make_kind(fake_analysis_job, StabilityReport)]
    )
    with client(tmp_path, kinds=reg) as c:
        ok = c.post("/v1/analyses", json={"model": DUAL, "speeds_kmh": [40.0, 50.0]})
        job = c.post(
            "/v1/analyses",
            json={"model": DUAL, "speeds_kmh": [40.0, 50, 60], "fold_params": ["caster_deg"]},
        )
        st = wait_state(c, job.json()["id"])
        res = c.get(f"/v1/jobs/{st['id']}/result").json()
        spec = c.get("/openapi.json").json()
    assert ok.status_code == 200 and ok.json()["hopf_speeds_kmh"] == [40.0]
    assert job.status_code == 202 and st["state"] == "done"
    assert res["result"] == {"model": DUAL, "hopf_speeds_kmh": [40.0], "n_speeds": 3}
    assert spec["paths"]["/v1/analyses"]["post"]["operationId"] == "create_analysis"
    assert "StabilityReport" in spec["components"]["schemas"]


# ----------------------------------------------------------------------------- events
def sse(c, job_id, last_event_id=None):
    headers = {} if last_event_id is None else {"Last-Event-ID": str(last_event_id)}
    out, ids = [], []
    with c.stream("GET", f"/v1/jobs/{job_id}/events", headers=headers) as s:
        assert s.status_code == 200
        assert s.headers["content-type"].startswith("text/event-stream")
        for line in s.iter_lines():
            if line.startswith("data: "):
                out.append(json.loads(line[6:]))
            elif line.startswith("id: "):
                ids.append(int(line[4:]))
    assert ids == [e["seq"] for e in out]
    return out


def test_events_stream_progress_and_resume_with_last_event_id(tmp_path):
    with client(tmp_path) as c:
        job_id = c.post("/v1/test-slow", json={"steps": 5, "dt": 0.01}).json()["id"]
        events = sse(c, job_id)
        assert [e["state"] for e in events if e["type"] == "state"] == ["queued", "running", "done"]
        progress = [e["progress"] for e in events if e["type"] == "progress"]
        assert progress == sorted(progress) and progress[-1] == 1.0 and len(progress) >= 2
        assert [e["seq"] for e in events] == list(range(1, len(events) + 1))
        resumed = sse(c, job_id, last_event_id=2)
        assert resumed == events[2:]
        assert sse(c, job_id, last_event_id=events[-1]["seq"]) == []
        assert c.get("/v1/jobs/" + "0" * 32 + "/events").status_code == 404


# ----------------------------------------------------------------------------- cancel etc.
def test_cancel_queued_and_running_jobs(tmp_path):
    with client(tmp_path) as c:
        running = c.post("/v1/test-slow", json={"steps": 2000, "dt": 0.01}).json()["id"]
        queued = c.post("/v1/test-slow", json={"steps": 5}).json()["id"]
        wait_state(c, running, ("running",))
        r = c.delete(f"/v1/jobs/{queued}")
        assert r.status_code == 202
        assert wait_state(c, queued)["state"] == "cancelled"
        assert c.delete(f"/v1/jobs/{running}").json()["cancel_requested"] is True
        st = wait_state(c, running, timeout=10)
        assert st["state"] == "cancelled" and st["error"]["type"] == "Cancelled"
        assert c.delete(f"/v1/jobs/{running}").status_code == 409
        assert c.get(f"/v1/jobs/{running}/result").status_code == 409


def test_process_pool_cancel_reaches_the_worker_and_dead_workers_are_replaced(tmp_path):
    ex = LocalProcessExecutor(workers=1, cancel_grace_s=1.0)
    with client(tmp_path, executor=ex) as c:
        slow = c.post("/v1/test-slow", json={"steps": 2000, "dt": 0.01}).json()["id"]
        wait_state(c, slow, ("running",))
        t0 = time.monotonic()
        c.delete(f"/v1/jobs/{slow}")
        assert wait_state(c, slow, timeout=20)["state"] == "cancelled"
        assert time.monotonic() - t0 < 5  # cooperative: at the next progress check
        stubborn = c.post("/v1/test-stubborn", json={"seconds": 60}).json()["id"]
        wait_state(c, stubborn, ("running",))
        c.delete(f"/v1/jobs/{stubborn}")
        assert wait_state(c, stubborn, timeout=30)["state"] == "cancelled"  # worker killed
        crash = c.post("/v1/test-crash", json={}).json()["id"]
        st = wait_state(c, crash, timeout=30)
        assert st["state"] == "failed" and st["error"]["type"] == "WorkerDied"
        ok = c.post("/v1/test-slow", json={"steps": 3, "dt": 0.01}).json()["id"]
        assert wait_state(c, ok, timeout=30)["state"] == "done"  # the pool recovered
        assert c.get(f"/v1/jobs/{ok}/result").json()["result"]["steps"] == 3


def test_resubmission_rules(tmp_path):
    with client(tmp_path) as c:
        done = c.post("/v1/test-slow", json={"steps": 1, "dt": 0}).json()["id"]
        wait_state(c, done)
        assert c.post(f"/v1/jobs/{done}/resubmit").status_code == 409
        failed = c.post("/v1/test-fail", json={}).json()["id"]
        wait_state(c, failed)
        r = c.post(f"/v1/jobs/{failed}/resubmit")
        assert r.status_code == 202 and r.json()["resubmitted_from"] == failed
        again = c.post(f"/v1/jobs/{failed}/resubmit")
        assert again.json()["id"] == r.json()["id"]  # idempotent
        assert c.get(f"/v1/jobs/{failed}").json()["resubmitted_as"] == r.json()["id"]
        assert c.post("/v1/jobs/" + "f" * 32 + "/resubmit").status_code == 404
        assert c.get("/v1/jobs/not-an-id").status_code == 422


def test_job_list_is_paginated_and_filtered(tmp_path):
    with client(tmp_path) as c:
        ids = [c.post("/v1/test-slow", json={"steps": 1, "dt": 0}).json()["id"] for _ in range(5)]
        for i in ids:
            wait_state(c, i)
        fail = c.post("/v1/test-fail", json={}).json()["id"]
        wait_state(c, fail)
        p1 = c.get("/v1/jobs", params={"limit": 2}).json()
        assert p1["total"] == 6 and len(p1["items"]) == 2 and p1["next_offset"] == 2
        allj = c.get("/v1/jobs", params={"limit": 200}).json()
        assert allj["next_offset"] is None and {j["id"] for j in allj["items"]} == {*ids, fail}
        assert [j["id"] for j in c.get("/v1/jobs", params={"state": "failed"}).json()["items"]] == [
            fail
        ]
        assert c.get("/v1/jobs", params={"kind": "sweep"}).json()["total"] == 0
        assert c.get("/v1/jobs", params={"limit": 0}).status_code == 422


def test_busy_when_too_many_jobs_are_pending(tmp_path):
    with client(tmp_path, max_pending_jobs=1) as c:
        first = c.post("/v1/test-slow", json={"steps": 2000, "dt": 0.01})
        second = c.post("/v1/test-slow", json={"steps": 1})
        assert first.status_code == 202 and second.status_code == 503
        assert second.headers["retry-after"]
        c.delete(f"/v1/jobs/{first.json()['id']}")


def test_health(tmp_path):
    with client(tmp_path) as c:
        h = c.get("/healthz").json()
    assert h["status"] == "ok" and h["database"] == "ok" and "sweep" in h["kinds"]


# ----------------------------------------------------------------------------- OpenAPI
def test_openapi_operations_are_named_tagged_and_documented(tmp_path):
    with client(tmp_path) as c:
        spec = c.get("/openapi.json").json()
    ops = [op for path in spec["paths"].values() for op in path.values()]
    op_ids = [op["operationId"] for op in ops]
    assert len(op_ids) == len(set(op_ids))
    assert all(re.fullmatch(r"[a-z]+(_[a-z]+)*", i) for i in op_ids), op_ids
    assert {
        "list_models",
        "create_sweep",
        "create_recommendation",
        "get_job",
        "list_jobs",
        "get_job_result",
        "stream_job_events",
        "cancel_job",
        "resubmit_job",
        "get_health",
    } <= set(op_ids)
    assert all(op.get("tags") for op in ops)
    assert "/" not in spec["paths"]  # GET / is left to the web form
    assert all(p == "/healthz" or p.startswith("/v1/") for p in spec["paths"])
    for path in spec["paths"].values():
        for op in path.values():
            assert "422" not in op["responses"] or op["responses"]["422"]["content"][
                "application/json"
            ]["schema"]["$ref"].endswith("/ValidationErrorResponse")
    sweep = spec["paths"]["/v1/sweeps"]["post"]
    assert sweep["responses"]["200"]["content"]["application/json"]["schema"]["$ref"].endswith(
        "/SweepReport"
    )
    assert "Location" in sweep["responses"]["202"]["headers"]
    assert "at most 32 cases" in sweep["description"]
    # every property of every component says what it is (units/examples in the text)
    for name, comp in spec["components"]["schemas"].items():
        if name.startswith("Fake"):
            continue
        for prop, ps in comp.get("properties", {}).items():
            if "$ref" in ps and not ps.get("description"):  # described by its component
                ps = spec["components"]["schemas"][ps["$ref"].rsplit("/", 1)[1]]
            assert ps.get("description"), f"{name}.{prop} has no description"


def test_every_result_field_describes_itself_once():
    """Each field of each result dataclass carries its description; its unit and example are
    data (x-unit, examples), never repeated in the prose."""
    classes = result_dataclasses(k.result_schema for k in load_kinds())
    assert SweepReport in classes and len(classes) > 30
    for cls in classes:
        for f in dataclasses.fields(cls):
            text = f.metadata.get("description", "")
            assert text, f"{cls.__name__}.{f.name} has no description"
            assert "Unit:" not in text and "Example:" not in text, f"{cls.__name__}.{f.name}"


def test_405_names_every_method_of_the_path(tmp_path):
    with client(tmp_path) as c:
        r = c.put("/v1/jobs/" + "0" * 32)
        assert r.status_code == 405 and r.json()["detail"]
        assert r.headers["allow"] == "DELETE, GET"  # two routes, one path
        assert c.put("/v1/sweeps").headers["allow"] == "POST"
        assert c.post("/healthz").headers["allow"] == "GET"
