"""Limits of the service, each with its answer (in-process; fake job kinds where the numerics
are not the point):

* request body size: 413 JSON naming the limit (Content-Length and chunked uploads);
* malformed bodies: 400/422, never a 5xx;
* per-request work cap: cases (speeds × excitations, at a fixed horizon) > MAX_CASES -> 422;
* queued jobs per server: 503 + Retry-After beyond max_pending_jobs;
* synchronous requests: 503 + Retry-After when every slot is busy and the line is full; 504
  with the reason past sync_timeout_s (the computation is stopped);
* job time limit: a job past job_timeout_s fails with type JobTimeout (threads and worker
  processes; the pool replaces the killed worker);
* job store errors: 503 with the reason, not a bare 500;
* the limits are published in GET /v1/models.
"""

from __future__ import annotations

import json
import threading
import time

import pytest
import sqlalchemy as sa

from app.service import Settings
from app.service.executors import LocalProcessExecutor, ThreadExecutor
from app.service.kind_registry import KindRegistry
from app.service.settings import ConfigError
from dynamics.sweep import MAX_CASES
from tests.support.jobs import slow_job, stubborn_job
from tests.support.polling import poll, wait_state
from tests.support.service import client, fake_kind, registry

DUAL = "dual_axle_9dof"


def kinds() -> KindRegistry:
    """The sweep and the fake kinds slow and stubborn, as jobs and answered synchronously."""
    return registry(
        fake_kind("slow", slow_job),
        fake_kind("stubborn", stubborn_job),
        fake_kind("slowsync", slow_job, sync=True),
        fake_kind("stubbornsync", stubborn_job, sync=True),
    )


def wait_sync(c, pred, timeout: float = 10.0) -> dict:
    """The synchronous-computation counters of /healthz once they satisfy pred."""
    return poll(
        lambda: c.get("/healthz").json()["sync"],
        pred,
        timeout=timeout,
        interval=0.01,
        what="the sync counters",
    )


SMALL = {"model": DUAL, "speeds_kmh": [40.0], "excitations_deg": [2.0]}


# --------------------------------------------------------------------------- body size
def test_request_bodies_over_the_limit_are_413_json(tmp_path):
    limit = 64 * 1024
    big = json.dumps({**SMALL, "pad": "x" * (limit + 1)}).encode()
    ok = json.dumps({**SMALL, "pad": "x" * (limit - 200)}).encode()
    hdr = {"content-type": "application/json"}

    def chunks():
        for k in range(0, len(big), 8192):
            yield big[k : k + 8192]

    with client(tmp_path, kinds(), max_body_bytes=limit) as c:
        r1 = c.post("/v1/sweeps", content=big, headers=hdr)  # Content-Length says so
        r2 = c.post("/v1/sweeps", content=chunks(), headers=hdr)  # chunked: counted
        r3 = c.post("/v1/sweeps", content=ok, headers=hdr)  # under the limit: validated
        r4 = c.post("/v1/sweeps", json=SMALL)
    for r in (r1, r2):
        assert r.status_code == 413 and r.headers["content-type"] == "application/json"
        assert "exceeds the limit of 64 KiB" in r.json()["detail"]
    assert r3.status_code == 422 and r3.json()["detail"][0]["field"] == "pad"
    assert r4.status_code == 200


@pytest.mark.parametrize(
    "raw",
    [
        b"[" * 100_000 + b"]" * 100_000,  # deep nesting
        b'{"model": "dual_axle_9dof", "speeds_kmh": [' + b"9" * 5000 + b"]}",  # huge integer
        b'{"model": "\xff\xfe"}',  # not UTF-8
        b'{"model":',  # truncated
        b"",
        b"null",
        b"[1, 2]",
        b'"a string"',
        b'{"model": "dual_axle_9dof", "speeds_kmh": {"lo": 0, "hi": 400, "step": 1e-300}}',
        b'{"model": "dual_axle_9dof", "speeds_kmh": [40], "parameters": {"\\u0000": 1}}',
        b'{"model": "dual_axle_9dof", "model": "x", "speeds_kmh": [40]}',
        b'{"model": "dual_axle_9dof", "speeds_kmh": [40], "mu": [[[0.8]]]}',
    ],
)
def test_malformed_bodies_are_4xx_never_5xx(tmp_path, raw):
    with client(tmp_path, kinds()) as c:
        r = c.post("/v1/sweeps", content=raw, headers={"content-type": "application/json"})
        r2 = c.post("/v1/test-slow", content=raw, headers={"content-type": "application/json"})
    for x in (r, r2):
        assert x.status_code in (400, 422), (raw[:60], x.status_code, x.text[:200])
        assert x.headers["content-type"] == "application/json" and x.json()["detail"]


# --------------------------------------------------------------------------- work cap
def test_work_cap_cases_per_request(tmp_path):
    """speeds × excitations <= MAX_CASES (the simulated horizon per case is fixed: 30 s,
    extended to at most 120 s), so work per request <= MAX_CASES × 120 s simulated."""
    n_exc = 32
    n_speeds = MAX_CASES // n_exc + 1
    body = {
        "model": DUAL,
        "excitations_deg": [1.0 + k for k in range(n_exc)],
        "speeds_kmh": {"lo": 0.0, "hi": (n_speeds - 1) * 0.01, "step": 0.01},
    }
    with client(tmp_path, kinds()) as c:
        r = c.post("/v1/sweeps", json=body)
        limits = c.get("/v1/models").json()["limits"]
    assert r.status_code == 422
    d = r.json()["detail"][0]
    assert d["field"] == "speeds_kmh" and f"cap of {MAX_CASES} cases" in d["msg"]
    assert limits["max_cases"] == MAX_CASES


# --------------------------------------------------------------------------- queue cap
def test_queued_jobs_cap_is_503_with_retry_after(tmp_path):
    with client(tmp_path, kinds(), max_pending_jobs=3) as c:
        ids = [
            c.post("/v1/test-slow", json={"steps": 2000, "dt": 0.01}).json()["id"] for _ in range(3)
        ]
        r = c.post("/v1/test-slow", json={"steps": 1})
        r_sweep = c.post("/v1/sweeps", json=SMALL, headers={"Prefer": "respond-async"})
        assert r.status_code == 503 and r_sweep.status_code == 503
        assert int(r.headers["retry-after"]) > 0 and "3 jobs are queued" in r.json()["detail"]
        assert c.post("/v1/sweeps", json=SMALL).status_code == 200  # sync answers still work
        c.delete(f"/v1/jobs/{ids[0]}")
        wait_state(c, ids[0])
        again = c.post("/v1/test-slow", json={"steps": 1})
        assert again.status_code == 202
        for i in [*ids[1:], again.json()["id"]]:
            c.delete(f"/v1/jobs/{i}")


# --------------------------------------------------------------------------- sync bounds
def test_sync_requests_beyond_slots_and_line_are_503_with_retry_after(tmp_path):
    with client(tmp_path, kinds(), sync_slots=1, sync_queue=1, sync_timeout_s=30) as c:
        out: list = []

        def call():
            out.append(c.post("/v1/test-slowsync", json={"steps": 40, "dt": 0.02}))

        threads = [threading.Thread(target=call) for _ in range(2)]
        for t in threads:
            t.start()
        wait_sync(c, lambda s: s["running"] == 1 and s["waiting"] == 1)  # the line is full
        t0 = time.monotonic()
        busy = c.post("/v1/test-slowsync", json={"steps": 1, "dt": 0.0})
        assert time.monotonic() - t0 < 1.0  # refused at once, not queued
        for t in threads:
            t.join(30)
        sync = c.get("/healthz").json()["sync"]
    assert sync == {"slots": 1, "running": 0, "waiting": 0, "rejected": 1, "timed_out": 0}
    assert busy.status_code == 503 and int(busy.headers["retry-after"]) > 0
    assert "respond-async" in busy.json()["detail"]
    assert sorted(r.status_code for r in out) == [200, 200]


def test_sync_requests_past_the_time_limit_are_504_and_stopped(tmp_path):
    with client(tmp_path, kinds(), sync_slots=1, sync_queue=0, sync_timeout_s=0.5) as c:
        t0 = time.monotonic()
        r = c.post("/v1/test-slowsync", json={"steps": 1000, "dt": 0.01})  # 10 s of work
        el = time.monotonic() - t0
        assert r.status_code == 504 and 0.4 < el < 2.0, (r.status_code, el)
        assert "within 0.5 s" in r.json()["detail"] and "respond-async" in r.json()["detail"]
        wait_sync(c, lambda s: s["running"] == 0)  # it stopped at its next check
        assert c.post("/v1/test-slowsync", json={"steps": 2, "dt": 0.01}).status_code == 200
        # one that ignores the stop: the answer is still bounded; its slot stays busy (and
        # counted) until it ends, so further requests are refused rather than piled up
        t0 = time.monotonic()
        r = c.post("/v1/test-stubbornsync", json={"seconds": 2.0})
        assert r.status_code == 504 and time.monotonic() - t0 < 2.0
        assert c.post("/v1/test-slowsync", json={"steps": 1, "dt": 0.0}).status_code == 503
        wait_sync(c, lambda s: s["running"] == 0)
        assert c.post("/v1/test-slowsync", json={"steps": 1, "dt": 0.0}).status_code == 200
        sync = c.get("/healthz").json()["sync"]
        assert sync["timed_out"] == 2 and sync["rejected"] == 1 and sync["running"] == 0


# --------------------------------------------------------------------------- job limit
def test_job_time_limit_in_threads(tmp_path):
    with client(tmp_path, kinds(), executor=ThreadExecutor(job_timeout_s=0.5)) as c:
        t0 = time.monotonic()
        job = c.post("/v1/test-slow", json={"steps": 1000, "dt": 0.01}).json()
        st = wait_state(c, job["id"], timeout=10)
        assert st["state"] == "failed" and st["error"]["type"] == "JobTimeout"
        assert "time limit of 0.5 s" in st["error"]["reason"] and time.monotonic() - t0 < 3
        ok = c.post("/v1/test-slow", json={"steps": 2, "dt": 0.01}).json()
        assert wait_state(c, ok["id"])["state"] == "done"


def test_job_time_limit_kills_a_stuck_worker_process(tmp_path):
    ex = LocalProcessExecutor(workers=1, job_timeout_s=1.0)
    with client(tmp_path, kinds(), executor=ex) as c:
        assert ex.wait_ready()
        pids = ex.worker_pids()
        stuck = c.post("/v1/test-stubborn", json={"seconds": 60}).json()  # ignores cancel
        queued = c.post("/v1/test-slow", json={"steps": 2, "dt": 0.01}).json()
        st = wait_state(c, stuck["id"], timeout=20)
        assert st["state"] == "failed" and st["error"]["type"] == "JobTimeout", st
        assert "time limit of 1 s" in st["error"]["reason"]
        assert wait_state(c, queued["id"], timeout=30)["state"] == "done"  # nothing lost
        assert ex.worker_pids() != pids  # replaced
        assert c.get("/healthz").json()["executor"]["workers"] == 1


# --------------------------------------------------------------------------- store errors
def test_job_store_errors_are_503_with_the_reason(tmp_path, monkeypatch):
    with client(tmp_path, kinds()) as c:
        job = c.post("/v1/test-slow", json={"steps": 1, "dt": 0.0}).json()
        wait_state(c, job["id"])
        store = c.app.state.service.store

        def full(*a, **kw):
            raise sa.exc.OperationalError("INSERT ...", {}, Exception("database or disk is full"))

        monkeypatch.setattr(store, "create", full)
        monkeypatch.setattr(store, "get", full)
        r = c.post("/v1/test-slow", json={"steps": 1})
        r2 = c.get(f"/v1/jobs/{job['id']}")
        monkeypatch.undo()
        assert c.get(f"/v1/jobs/{job['id']}").status_code == 200  # recovers by itself
    for x in (r, r2):
        assert x.status_code == 503 and int(x.headers["retry-after"]) > 0
        assert x.json()["detail"] == "the job store is unavailable: database or disk is full"


# --------------------------------------------------------------------------- published
def test_limits_are_published_and_settings_are_checked(tmp_path):
    with client(
        tmp_path, kinds(), max_pending_jobs=7, sync_timeout_s=12.0, job_timeout_s=99.0
    ) as c:
        lim = c.get("/v1/models").json()["limits"]
        doc = c.get("/openapi.json").json()["paths"]["/v1/sweeps"]["post"]["responses"]
    assert lim["max_pending_jobs"] == 7 and lim["sync_timeout_s"] == 12.0
    assert lim["job_timeout_s"] == 99.0 and lim["max_body_bytes"] == 4 * 1024 * 1024
    assert {"413", "503", "504"} <= set(doc) and "Retry-After" in doc["503"]["headers"]
    env = {
        "SHIMMY_SYNC_TIMEOUT_S": "5",
        "SHIMMY_JOB_TIMEOUT_S": "60",
        "SHIMMY_SYNC_QUEUE": "3",
        "SHIMMY_MAX_BODY_BYTES": "1000",
        "SHIMMY_CASE_MAX_SECONDS": "2.5",
    }
    s = Settings.from_env(env)
    assert (
        s.sync_timeout_s,
        s.job_timeout_s,
        s.sync_queue,
        s.max_body_bytes,
        s.case_max_seconds,
    ) == (5.0, 60.0, 3, 1000, 2.5)
    for bad in (
        {"SHIMMY_WORKERS": "two"},
        {"SHIMMY_SYNC_TIMEOUT_S": "nan"},
        {"SHIMMY_MAX_BODY_BYTES": "-1"},
        {"SHIMMY_SYNC_LIMITS": "sweep"},
    ):
        with pytest.raises(ConfigError, match=next(iter(bad))):
            Settings.from_env(bad)
