"""Fault injection against a real ``shimmy serve`` (127.0.0.1, free port, temp data dir).

* a worker process killed (SIGKILL) during a job: the job fails with type WorkerDied and the
  reason, the server stays up, the pool is refilled, the job queued behind it runs, and a
  resubmission of the failed job completes;
* the server killed (SIGKILL) while jobs are running, queued and being submitted: after a
  restart every job that was answered 202 is there (none lost), none is left "running", the
  running one is interrupted and resubmits to done, the queued ones run;
* the disk fills up while serving: submissions answer 503 with the reason (no 500), the
  server stays up and works again once space is freed (root only: a tiny tmpfs);
* start-up with a read-only data directory, a full disk, a data "directory" that is a file, a
  damaged or foreign SQLite file, a bad setting: ``shimmy: error: <reason>``, exit code 2, no
  traceback; the damaged file is left byte for byte as it was (no -wal/-shm created beside it).

Read-only and disk-full use mounts when running as root (CI runs as root, where chmod does not
stop writes): a tmpfs remounted read-only, a 64 KiB / filled tmpfs; they are skipped when mount
is not permitted. As non-root the read-only case uses chmod 0555 instead.
"""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import httpx
import pytest

from app.service.store import JobStore
from tests.support.polling import started, wait_state
from tests.support.server import LiveServer, worker_pids

DUAL = "dual_axle_9dof"
SMALL = {"model": DUAL, "speeds_kmh": [40.0, 60.0], "excitations_deg": [2.0]}
MEDIUM = {
    "model": DUAL,
    "speeds_kmh": {"lo": 10.0, "hi": 100.0, "step": 2.0},
    "excitations_deg": [2.0, 10.0],
}  # 46 × 2 = 92 cases, a couple of seconds
JOBS = {"SHIMMY_SYNC_LIMITS": "sweep=0"}  # every sweep is a job here


# --------------------------------------------------------------------------- worker crash
def test_worker_killed_during_a_job_fails_it_with_a_reason_and_the_server_stays_up(tmp_path):
    srv = LiveServer(tmp_path / "data", env=JOBS).start()
    try:
        with httpx.Client(base_url=srv.url, timeout=30) as c:
            victim = c.post("/v1/sweeps", json=MEDIUM).json()["id"]
            behind = c.post("/v1/sweeps", json=SMALL).json()["id"]
            wait_state(c, victim, started)
            pids = worker_pids(srv.proc.pid)
            assert len(pids) == 1, pids
            os.kill(pids[0], signal.SIGKILL)  # the fault
            st = wait_state(c, victim, timeout=30)
            assert st["state"] == "failed" and st["error"]["type"] == "WorkerDied", st
            assert "exit code -9" in st["error"]["reason"]
            assert c.get("/healthz").json()["status"] == "ok"
            assert wait_state(c, behind)["state"] == "done"  # the pool was refilled
            new_pids = worker_pids(srv.proc.pid)
            assert len(new_pids) == 1 and new_pids != pids
            again = c.post(f"/v1/jobs/{victim}/resubmit")
            assert again.status_code == 202
            assert wait_state(c, again.json()["id"])["state"] == "done"
            assert c.get(f"/v1/jobs/{again.json()['id']}/result").json()["result"]["cases"] == 92
    finally:
        srv.stop()


# --------------------------------------------------------------------------- server kill -9
def test_kill_9_with_jobs_running_queued_and_in_flight_loses_no_job(tmp_path):
    srv = LiveServer(tmp_path / "data", env=JOBS).start()
    accepted: list[str] = []
    stop = threading.Event()

    def submitter() -> None:  # keeps submitting until the server dies
        with httpx.Client(base_url=srv.url, timeout=5) as c:
            for k in range(200):
                if stop.is_set():
                    return
                body = {**SMALL, "parameters": {"caster_deg": 1.0 + k / 100}}
                try:
                    r = c.post("/v1/sweeps", json=body)
                except httpx.HTTPError:
                    return  # server gone: that request may or may not have been stored
                if r.status_code == 202:
                    accepted.append(r.json()["id"])
                time.sleep(0.05)

    try:
        with httpx.Client(base_url=srv.url, timeout=30) as c:
            first = c.post("/v1/sweeps", json=SMALL).json()["id"]
            assert wait_state(c, first)["state"] == "done"
            result = c.get(f"/v1/jobs/{first}/result").json()
            running = c.post("/v1/sweeps", json=MEDIUM).json()["id"]
            t = threading.Thread(target=submitter)
            t.start()
            wait_state(c, running, started)
            time.sleep(0.3)
        srv.kill()  # SIGKILL: no shutdown hook runs
        stop.set()
        t.join(10)
        assert len(accepted) >= 3, accepted

        srv.start()
        with httpx.Client(base_url=srv.url, timeout=30) as c:
            assert c.get(f"/v1/jobs/{first}/result").json() == result
            st = c.get(f"/v1/jobs/{running}").json()
            assert st["state"] == "interrupted" and "resubmit" in st["error"]["reason"]
            states = {}
            for job_id in accepted:
                r = c.get(f"/v1/jobs/{job_id}")
                assert r.status_code == 200, f"job {job_id} was answered 202 and is lost"
                states[job_id] = wait_state(c, job_id, timeout=120)["state"]
            lost = [j for j, s in states.items() if s not in ("done", "interrupted")]
            assert lost == [], states
            # a submission in flight at the kill may have been stored without its 202 reaching
            # the client: it runs now too; let every stored job finish before counting
            page = c.get("/v1/jobs", params={"limit": 200}).json()["items"]
            for st in page:
                wait_state(c, st["id"], timeout=120)
            assert c.get("/v1/jobs", params={"state": "running"}).json()["total"] == 0
            assert c.get("/v1/jobs", params={"state": "queued"}).json()["total"] == 0
            again = c.post(f"/v1/jobs/{running}/resubmit").json()["id"]
            assert wait_state(c, again)["state"] == "done"
            total = c.get("/v1/jobs", params={"limit": 1}).json()["total"]
            assert total >= len(accepted) + 3  # first, running, its resubmission, accepted
    finally:
        stop.set()
        srv.stop()


# --------------------------------------------------------------------------- mounts
def _can_mount() -> bool:
    return hasattr(os, "geteuid") and os.geteuid() == 0 and sys.platform.startswith("linux")


@contextmanager
def tmpfs(size: str):
    """A fresh tmpfs of ``size`` (root only; skips when mount is not permitted)."""
    if not _can_mount():
        pytest.skip("needs root to mount a tmpfs")
    d = Path(tempfile.mkdtemp(prefix="shimmy-mnt-"))
    r = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size},mode=0755", "tmpfs", str(d)],
        capture_output=True,
        text=True,
    )
    if r.returncode != 0:
        d.rmdir()
        pytest.skip(f"mount not permitted here: {r.stderr.strip()}")
    try:
        yield d
    finally:
        if subprocess.run(["umount", str(d)], capture_output=True).returncode != 0:
            subprocess.run(["umount", "-l", str(d)], capture_output=True)
        d.rmdir()


def fill(path: Path) -> None:
    """Write zeros to ``path`` until the file system is full (bounded: 64 MiB)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    try:
        for _ in range(16384):
            os.write(fd, b"\0" * 4096)
    except OSError:
        pass
    finally:
        os.close(fd)


def serve_fails(data_dir: Path, env: dict | None = None) -> str:
    """Run ``shimmy serve`` expecting a clean start-up failure; its stderr."""
    exe = Path(sys.executable).with_name("shimmy")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "app.cli"]
    full = {**os.environ, "SHIMMY_DATA_DIR": str(data_dir), "SHIMMY_THREADS": "1", **(env or {})}
    r = subprocess.run(
        [*cmd, "serve", "--host", "127.0.0.1", "--port", "0"],
        env=full,
        capture_output=True,
        text=True,
        timeout=120,
    )
    err = r.stdout + r.stderr
    assert r.returncode == 2, (r.returncode, err[-2000:])
    assert "Traceback" not in err, err[-3000:]
    assert err.strip().startswith("shimmy: error: "), err
    assert len(err.strip().splitlines()) == 1, err
    return err.strip()


def test_runtime_disk_full_answers_503_and_recovers(tmp_path):
    with tmpfs("6m") as mnt:
        srv = LiveServer(mnt / "data", env=JOBS).start()
        try:
            with httpx.Client(base_url=srv.url, timeout=30) as c:
                ok = c.post("/v1/sweeps", json=SMALL).json()["id"]
                assert wait_state(c, ok)["state"] == "done"
                fill(mnt / "fill")  # the fault: fill the disk
                codes = [c.post("/v1/sweeps", json=SMALL) for _ in range(5)]
                assert {r.status_code for r in codes} == {503}, [r.text for r in codes]
                assert "disk is full" in codes[0].json()["detail"]
                assert int(codes[0].headers["retry-after"]) > 0
                assert c.get(f"/v1/jobs/{ok}/result").status_code == 200  # reads still work
                (mnt / "fill").unlink()
                again = c.post("/v1/sweeps", json=SMALL)
                assert again.status_code == 202
                assert wait_state(c, again.json()["id"])["state"] == "done"
        finally:
            srv.stop()


# --------------------------------------------------------------------------- start-up
def test_startup_read_only_data_dir_is_a_clear_error(tmp_path):
    if _can_mount():
        with tmpfs("1m") as mnt:
            (mnt / "data").mkdir()
            r = subprocess.run(["mount", "-o", "remount,ro", str(mnt)], capture_output=True)
            if r.returncode != 0:
                pytest.skip("remount read-only not permitted")
            err = serve_fails(mnt / "data")
            assert "read-only file system" in err
            err = serve_fails(mnt / "data" / "sub")  # cannot even create it
            assert "cannot create the data directory" in err and "read-only" in err
    else:
        d = tmp_path / "ro"
        d.mkdir()
        d.chmod(0o555)
        try:
            err = serve_fails(d)
            assert "not writable" in err and "permission denied" in err
        finally:
            d.chmod(0o755)


def test_startup_disk_full_is_a_clear_error(tmp_path):
    with tmpfs("64k") as mnt:  # below the free space the job store needs at start-up
        err = serve_fails(mnt / "data")
        assert "KiB free" in err and "disk full" in err
    with tmpfs("2m") as mnt:  # enough on paper, filled to the last block
        (mnt / "data").mkdir()
        fill(mnt / "fill")
        err = serve_fails(mnt / "data", {"SHIMMY_MIN_FREE_BYTES": "0"})
        assert "no space left on the device (disk full)" in err


def _snapshot(d: Path) -> dict[str, tuple[str, int]]:
    return {
        p.name: (hashlib.sha256(p.read_bytes()).hexdigest(), p.stat().st_mtime_ns)
        for p in sorted(d.iterdir())
    }


def test_startup_with_a_corrupted_sqlite_file_is_a_clear_error_and_the_file_is_untouched(
    tmp_path,
):
    data = tmp_path / "data"
    data.mkdir()
    db = data / "shimmy.db"
    db.write_bytes(os.urandom(3 * 4096))  # not a database at all
    before = _snapshot(data)
    err = serve_fails(data)
    assert "is not a SQLite database" in err and "left untouched" in err
    assert _snapshot(data) == before

    # a real job store with damaged pages in the middle
    store = JobStore(f"sqlite:///{db.with_name('real.db')}")
    store.create_schema()
    for i in range(40):
        store.create("sweep", {"pad": "x" * 3000, "i": i})
    store.dispose()
    raw = bytearray(db.with_name("real.db").read_bytes())
    raw[4 * 4096 : 6 * 4096] = b"\xa5" * (2 * 4096)
    db.write_bytes(bytes(raw))
    db.with_name("real.db").unlink()
    before = _snapshot(data)
    err = serve_fails(data)
    assert "is damaged" in err and "left untouched" in err
    assert "quick_check" in err or "malformed" in err
    assert _snapshot(data) == before  # not reset, not repaired, no -wal/-shm beside it


def test_startup_other_configuration_errors_are_clear(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    assert "cannot create the data directory" in serve_fails(f)
    assert "SHIMMY_WORKERS must be an integer" in serve_fails(
        tmp_path / "d", {"SHIMMY_WORKERS": "many"}
    )
