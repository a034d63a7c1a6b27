"""Crash safety: kill -9 the server during a job; after a restart the job is `interrupted`,
finished results are intact, queued jobs run, and one call resubmits the interrupted job."""

from __future__ import annotations

import os
import uuid

import httpx

from tests.support.polling import poll, started, wait_state
from tests.support.server import LiveServer, processes_with

BIG = {
    "model": "dual_axle_9dof",
    "speeds_kmh": {"lo": 5.0, "hi": 100.0, "step": 1.0},
    "excitations_deg": [2.0, 10.0],
}  # 96 speeds x 2 = 192 cases (a few seconds)
SMALL = {"model": "dual_axle_9dof", "speeds_kmh": [40.0, 60.0], "excitations_deg": [2.0]}


def test_kill_9_during_a_job_then_restart_and_resubmit(tmp_path):
    marker = f"SHIMMY_TEST_MARKER={uuid.uuid4().hex}"
    env = {"SHIMMY_SYNC_LIMITS": "sweep=0", marker.split("=")[0]: marker.split("=")[1]}
    srv = LiveServer(tmp_path / "data", env=env).start()
    try:
        with httpx.Client(base_url=srv.url, timeout=30) as c:
            done_id = c.post("/v1/sweeps", json=SMALL).json()["id"]
            assert wait_state(c, done_id)["state"] == "done"
            done_result = c.get(f"/v1/jobs/{done_id}/result").json()
            big_id = c.post("/v1/sweeps", json=BIG).json()["id"]
            queued_id = c.post("/v1/sweeps", json=SMALL).json()["id"]
            st = wait_state(c, big_id, started)
            assert st["progress"] < 1.0
        srv.kill()  # SIGKILL: no shutdown hook runs
        poll(
            lambda: processes_with(marker),
            lambda ps: not ps,
            timeout=15,
            interval=0.1,
            what="the worker processes to end with the server",
        )

        srv.start()
        with httpx.Client(base_url=srv.url, timeout=30) as c:
            big = c.get(f"/v1/jobs/{big_id}").json()
            assert big["state"] == "interrupted"
            assert big["error"]["type"] == "Interrupted" and "resubmit" in big["error"]["reason"]
            assert 0 < big["progress"] < 1
            assert c.get(f"/v1/jobs/{big_id}/result").status_code == 409
            # finished results are intact, byte for byte
            assert c.get(f"/v1/jobs/{done_id}/result").json() == done_result
            assert c.get(f"/v1/jobs/{done_id}").json()["state"] == "done"
            # the job that was queued behind it runs after the restart
            assert wait_state(c, queued_id)["state"] == "done"
            # the event history survived and ends with the interruption
            with c.stream("GET", f"/v1/jobs/{big_id}/events") as s:
                lines = [x for x in s.iter_lines() if x.startswith("data: ")]
            assert '"state":"interrupted"' in lines[-1]
            r = c.post(f"/v1/jobs/{big_id}/resubmit")
            assert r.status_code == 202
            new_id = r.json()["id"]
            assert r.headers["location"] == f"/v1/jobs/{new_id}" and new_id != big_id
            assert r.json()["resubmitted_from"] == big_id
            assert wait_state(c, new_id)["state"] == "done"
            res = c.get(f"/v1/jobs/{new_id}/result").json()
            assert (
                res["result"]["cases"] == 192 and res["request"]["speeds_kmh"] == BIG["speeds_kmh"]
            )
            assert c.get(f"/v1/jobs/{big_id}").json()["resubmitted_as"] == new_id
    finally:
        srv.stop()
    poll(
        lambda: [p for p in processes_with(marker) if p != os.getpid()],
        lambda ps: not ps,
        timeout=15,
        interval=0.1,
        what="the server's processes to end",
    )
