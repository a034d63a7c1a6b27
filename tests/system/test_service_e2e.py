"""End to end: `shimmy serve` as a subprocess on a loopback port, a sweep large enough to be a
job, progress over server-sent events (httpx streaming, resumed with Last-Event-ID), the result,
and the same sweep through the CLI (`shimmy sweep ... --json`)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import httpx
import pytest

from tests.support.server import LiveServer

SPEEDS = {"lo": 30.0, "hi": 70.0, "step": 2.0}  # 21 speeds x 2 excitations = 42 cases
EXCITATIONS = [2.0, 10.0]


def read_sse(client: httpx.Client, url: str, last_event_id: int | None = None) -> list[dict]:
    headers = {"Accept": "text/event-stream"}
    if last_event_id is not None:
        headers["Last-Event-ID"] = str(last_event_id)
    events, cur = [], {}
    with client.stream("GET", url, headers=headers, timeout=120) as r:
        assert r.status_code == 200
        assert r.headers["content-type"].startswith("text/event-stream")
        for line in r.iter_lines():
            if not line:
                if "data" in cur:
                    events.append(cur)
                cur = {}
            elif line.startswith(":"):
                continue
            else:
                key, _, value = line.partition(": ")
                cur[key] = value
    for e in events:
        e["data"] = json.loads(e["data"])
        assert int(e["id"]) == e["data"]["seq"] and e["event"] == e["data"]["type"]
    return [e["data"] for e in events]


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    srv = LiveServer(tmp_path_factory.mktemp("e2e"), env={"SHIMMY_SYNC_LIMITS": "sweep=4"})
    with srv:
        yield srv


def test_sweep_job_over_http_matches_the_cli(server, tmp_path):
    with httpx.Client(base_url=server.url, timeout=30) as c:
        assert c.get("/healthz").json()["status"] == "ok"
        r = c.post(
            "/v1/sweeps",
            json={"model": "dual_axle_9dof", "speeds_kmh": SPEEDS, "excitations_deg": EXCITATIONS},
        )
        assert r.status_code == 202, r.text
        job_id = r.json()["id"]
        assert r.headers["location"] == f"/v1/jobs/{job_id}"
        events = read_sse(c, f"/v1/jobs/{job_id}/events")
        states = [e["state"] for e in events if e["type"] == "state"]
        assert states == ["queued", "running", "done"]
        progress = [e["progress"] for e in events if e["type"] == "progress"]
        assert len(progress) >= 3 and progress == sorted(progress) and progress[-1] == 1.0
        assert progress[0] < 1.0 and any(0.0 < p < 1.0 for p in progress)  # not only 0 and 1
        # resume after the second event: exactly the rest, in order
        assert read_sse(c, f"/v1/jobs/{job_id}/events", last_event_id=2) == events[2:]
        status = c.get(f"/v1/jobs/{job_id}").json()
        assert status["state"] == "done" and status["progress"] == 1.0
        result = c.get(f"/v1/jobs/{job_id}/result").json()
    assert result["kind"] == "sweep" and result["job_id"] == job_id
    served = result["result"]
    assert served["cases"] == 42

    exe = Path(sys.executable).with_name("shimmy")
    out = subprocess.run(
        [
            str(exe),
            "sweep",
            "--speeds",
            "30:70:2",
            "--excitations",
            "2,10",
            "--json",
            "--no-progress",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "SHIMMY_THREADS": "1"},
    )
    assert out.returncode == 0, out.stderr
    cli = json.loads(out.stdout)
    served.pop("wall_seconds")
    cli.pop("wall_seconds")
    assert served == cli


def test_small_sweep_answers_synchronously(server):
    with httpx.Client(base_url=server.url, timeout=60) as c:
        r = c.post(
            "/v1/sweeps",
            json={
                "model": "dual_axle_9dof",
                "speeds_kmh": [40.0, 60.0],
                "excitations_deg": [2.0, 10.0],
            },
        )
        bad = c.post(
            "/v1/sweeps",
            json={"model": "dual_axle_9dof", "speeds_kmh": [40.0], "parameters": {"I1": -1.0}},
        )
    assert r.status_code == 200 and r.json()["cases"] == 4
    assert bad.status_code == 422 and bad.json()["detail"][0]["field"] == "parameters.I1"
