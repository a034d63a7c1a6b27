"""Load test of the HTTP service on loopback: N concurrent clients for D seconds against a real
``shimmy serve`` that this script starts (127.0.0.1, a free port, a temporary data directory)
and stops at the end. Last line: JSON.

Each client loops (closed loop, no think time) over a seeded mix of

* ``sync``   small synchronous sweeps (1–2 speeds × 1 excitation, random caster and μ): 200,
* ``submit`` job submissions (4–8 cases, ``Prefer: respond-async``): 202 + Location; at most
  ``--jobs-per-client`` of its jobs are unfinished at once,
* ``poll``   status polls of its unfinished jobs (``GET /v1/jobs/{id}``; a done job's result is
  fetched and checked, its event stream replayed once),
* ``read``   ``GET /v1/models``, ``GET /v1/jobs?limit=20``, ``GET /healthz``.

Any other status, a transport error or an invalid body is an error (goal: 0). After the
duration the clients stop, every unfinished job is waited for (``--drain`` s at most), then
every submitted job is checked once more: a job the server does not know, or one that ended
without a result for a reason other than a numerical failure, is *lost* (goal: 0).

Authentication is on by default (``--no-auth``: the single-user mode): each client is a user of
its own (role engineer, its own API key, sent as ``Authorization: Bearer``; the server's default
rate and job limits apply), so it sees only its own jobs; the drain checks every job with an
admin's key. The summary prints the sync sweep p50/p95 beside :data:`PREVIOUS`, the figures
measured before authentication existed.

Bounded: every client stops at the deadline, every request has a 60 s timeout, the drain has
its own limit; the server is stopped (SIGINT, then SIGKILL) in all cases.

Run: ``python bench/load.py`` (60 s, 20 clients); ``python bench/load.py --duration 10
--clients 5`` (the test in tests/system/test_load.py).
"""

from __future__ import annotations

import argparse
import json
import os
import random
import statistics
import sys
import tempfile
import threading
import time
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import httpx

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from app.service.store import TERMINAL_STATES  # noqa: E402
from tests.support.server import LiveServer  # noqa: E402

MODELS = ("dual_axle_9dof", "whole_vehicle_7dof")
NUMERICAL_FAILURE_TYPES = {"ShimmyError", "ParameterError", "ConvergenceError", "CompileError"}
MIX = (("sync", 0.40), ("submit", 0.15), ("poll", 0.30), ("read", 0.15))
#: The default run (20 clients, 60 s, 1 worker) before authentication existed.
PREVIOUS = {"sync_p50_ms": 934, "sync_p95_ms": 1148, "requests": 3500, "jobs": "171/171"}


def make_users(data_dir: Path, clients: int) -> tuple[list[str], str]:
    """Users ``load-0``.. (engineers) and ``load-admin`` in the job store of ``data_dir``,
    made before the server starts: (the clients' keys, the admin's key)."""
    from app.service.preflight import check_store
    from app.service.settings import Settings
    from app.service.store import JobStore
    from app.service.users import Users

    settings = Settings(data_dir=data_dir)
    store = JobStore(settings.effective_database_url)
    try:
        check_store(settings, store)
        users = Users(store.engine)
        keys = [users.add(f"load-{i}") for i in range(clients)]
        return keys, users.add("load-admin", "admin")
    finally:
        store.dispose()


@dataclass
class Stats:
    """Shared by the clients (guarded by ``lock``)."""

    lock: threading.Lock = field(default_factory=threading.Lock)
    latency: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))
    requests: Counter = field(default_factory=Counter)
    errors: Counter = field(default_factory=Counter)
    error_samples: list[str] = field(default_factory=list)
    throttled: Counter = field(default_factory=Counter)
    submitted: list[str] = field(default_factory=list)
    completed: set[str] = field(default_factory=set)

    def record(self, op: str, seconds: float) -> None:
        with self.lock:
            self.latency[op].append(seconds)
            self.requests[op] += 1

    def error(self, op: str, what: str) -> None:
        with self.lock:
            self.errors[op] += 1
            if len(self.error_samples) < 20:
                self.error_samples.append(f"{op}: {what}"[:300])


def _sweep_body(rng: random.Random, n_speeds: int, n_exc: int) -> dict:
    lo = rng.uniform(10.0, 90.0)
    speeds = [round(lo + 5.0 * k, 3) for k in range(n_speeds)]
    excs = [round(rng.uniform(1.0, 10.0), 3) for _ in range(n_exc)]
    return {
        "model": rng.choice(MODELS),
        "speeds_kmh": speeds,
        "excitations_deg": excs,
        "parameters": {"caster_deg": round(rng.uniform(1.0, 4.0), 3)},
        "mu": round(rng.uniform(0.3, 1.0), 3),
    }


def _headers(key: str | None) -> dict[str, str]:
    return {"Authorization": f"Bearer {key}"} if key else {}


class Client(threading.Thread):
    def __init__(
        self,
        idx: int,
        url: str,
        deadline: float,
        stats: Stats,
        seed: int,
        jobs_per_client: int,
        key: str | None = None,
    ) -> None:
        super().__init__(name=f"load-client-{idx}", daemon=True)
        self.key = key
        self.rng = random.Random(seed * 1000 + idx)
        self.url, self.deadline, self.stats = url, deadline, stats
        self.jobs_per_client = jobs_per_client
        self.open_jobs: list[str] = []

    def timed(self, op: str, c: httpx.Client, method: str, path: str, **kw) -> httpx.Response:
        """One request, timed; a 429 with Retry-After is honoured like a well-behaved client does
        (counted as throttled, not as an error) and the request is sent again once."""
        t0 = time.perf_counter()
        r = c.request(method, path, **kw)
        self.stats.record(op, time.perf_counter() - t0)
        if r.status_code == 429 and r.headers.get("retry-after", "").isdigit():
            with self.stats.lock:
                self.stats.throttled[op] += 1
            wait = min(float(r.headers["retry-after"]), max(0.0, self.deadline - time.monotonic()))
            time.sleep(wait)
            t0 = time.perf_counter()
            r = c.request(method, path, **kw)
            self.stats.record(op, time.perf_counter() - t0)
        return r

    def pick(self) -> str:
        x, acc = self.rng.random(), 0.0
        for op, w in MIX:
            acc += w
            if x < acc:
                return op
        return MIX[-1][0]

    def step(self, c: httpx.Client, op: str) -> None:
        if op == "submit" and len(self.open_jobs) >= self.jobs_per_client:
            op = "poll"
        if op == "poll" and not self.open_jobs:
            op = "read"
        if op == "sync":
            body = _sweep_body(self.rng, self.rng.choice((1, 2)), 1)
            r = self.timed("sync", c, "POST", "/v1/sweeps", json=body)
            if r.status_code != 200:
                return self.stats.error(op, f"{r.status_code} {r.text[:200]}")
            rep = r.json()
            if rep.get("cases") != len(body["speeds_kmh"]) or "NaN" in r.text:
                return self.stats.error(op, f"bad report: {r.text[:200]}")
        elif op == "submit":
            body = _sweep_body(self.rng, self.rng.choice((4, 6, 8)), 1)
            r = self.timed(
                "submit", c, "POST", "/v1/sweeps", json=body, headers={"Prefer": "respond-async"}
            )
            if r.status_code != 202 or not r.headers.get("location", "").startswith("/v1/jobs/"):
                return self.stats.error(op, f"{r.status_code} {r.text[:200]}")
            job_id = r.json()["id"]
            self.open_jobs.append(job_id)
            with self.stats.lock:
                self.stats.submitted.append(job_id)
        elif op == "poll":
            job_id = self.rng.choice(self.open_jobs)
            r = self.timed("poll", c, "GET", f"/v1/jobs/{job_id}")
            if r.status_code != 200:
                return self.stats.error(op, f"{r.status_code} {r.text[:200]}")
            st = r.json()
            if st["state"] not in TERMINAL_STATES:
                return
            self.open_jobs.remove(job_id)
            if st["state"] != "done":
                return self.stats.error(op, f"job {job_id} {st['state']}: {st['error']}")
            res = self.timed("result", c, "GET", f"/v1/jobs/{job_id}/result")
            if res.status_code != 200 or res.json()["result"]["cases"] < 4:
                return self.stats.error("result", f"{res.status_code} {res.text[:200]}")
            t0 = time.perf_counter()
            with c.stream("GET", f"/v1/jobs/{job_id}/events") as s:
                lines = [x for x in s.iter_lines() if x.startswith("data: ")]
            self.stats.record("events", time.perf_counter() - t0)
            if s.status_code != 200 or not lines or '"state":"done"' not in lines[-1]:
                return self.stats.error("events", f"{s.status_code} {lines[-1:]}")
            with self.stats.lock:
                self.stats.completed.add(job_id)
        else:
            path = self.rng.choice(("/v1/models", "/v1/jobs?limit=20", "/healthz"))
            r = self.timed("read", c, "GET", path)
            if r.status_code != 200:
                return self.stats.error(op, f"{path}: {r.status_code} {r.text[:200]}")

    def run(self) -> None:
        with httpx.Client(base_url=self.url, timeout=60.0, headers=_headers(self.key)) as c:
            while time.monotonic() < self.deadline:
                op = self.pick()
                try:
                    self.step(c, op)
                except (httpx.HTTPError, ValueError, KeyError) as exc:
                    self.stats.error(op, f"{type(exc).__name__}: {exc}")
                    time.sleep(0.05)


def _pct(xs: list[float], q: float) -> float | None:
    if not xs:
        return None
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q * (len(xs) - 1))))]


def _drain(url: str, stats: Stats, drain_s: float, key: str | None = None) -> dict:
    """Wait for every submitted job to finish; then classify each (lost, failed, ...); ``key``:
    an admin's (every user's jobs)."""
    deadline = time.monotonic() + drain_s
    states: dict[str, dict] = {}
    with httpx.Client(base_url=url, timeout=60.0, headers=_headers(key)) as c:
        pending = list(stats.submitted)
        while pending and time.monotonic() < deadline:
            nxt = []
            for job_id in pending:
                r = c.get(f"/v1/jobs/{job_id}")
                if r.status_code == 200 and r.json()["state"] not in TERMINAL_STATES:
                    nxt.append(job_id)
            pending = nxt
            if pending:
                time.sleep(0.2)
        lost, failed, unfinished, done = [], [], [], 0
        for job_id in stats.submitted:
            r = c.get(f"/v1/jobs/{job_id}")
            if r.status_code == 404:
                lost.append(job_id)
                continue
            st = r.json()
            states[job_id] = st
            if st["state"] not in TERMINAL_STATES:
                unfinished.append(job_id)
            elif st["state"] == "done":
                res = c.get(f"/v1/jobs/{job_id}/result")
                if res.status_code == 200 and res.json()["result"]["cases"] >= 4:
                    done += 1
                else:
                    lost.append(job_id)
            elif (st.get("error") or {}).get("type") in NUMERICAL_FAILURE_TYPES:
                failed.append(job_id)
            else:  # interrupted, cancelled, worker died, store error: the work was lost
                lost.append(job_id)
        total = c.get("/v1/jobs", params={"limit": 1}).json()["total"]
    return {
        "jobs_completed": done,
        "jobs_failed_numerically": len(failed),
        "jobs_lost": len(lost),
        "jobs_unfinished": len(unfinished),
        "jobs_on_server": total,
        "lost_ids": lost[:10],
    }


def run_load(
    duration: float = 60.0,
    clients: int = 20,
    workers: int = 1,
    seed: int = 0,
    drain: float = 120.0,
    jobs_per_client: int = 2,
    env: dict[str, str] | None = None,
    auth: bool = True,
) -> dict:
    """Start a server, run the load, stop the server; the summary dict. auth: every client a
    user with its own API key (else the single-user mode, no keys)."""
    stats = Stats()
    with tempfile.TemporaryDirectory(prefix="shimmy-load-") as tmp:
        # the load measures the server, not the per-key quota (tests/service/test_edge.py does):
        # a quota above what the clients can send, unless the caller sets one
        srv_env = {
            "SHIMMY_WORKERS": str(workers),
            "SHIMMY_THREADS": "1",
            "SHIMMY_RATE_LIMIT_PER_MIN": "100000",
            "SHIMMY_RATE_LIMIT_BURST": "10000",
            **(env or {}),
        }
        srv = LiveServer(Path(tmp) / "data", env=srv_env)
        keys, admin = make_users(srv.data_dir, clients) if auth else ([None] * clients, None)
        srv.start()
        try:
            with httpx.Client(base_url=srv.url, timeout=60.0, headers=_headers(admin)) as c:
                # warm-up: kernels compiled
                for m in MODELS:
                    warm = {"model": m, "speeds_kmh": [40.0], "excitations_deg": [2.0]}
                    c.post("/v1/sweeps", json=warm).raise_for_status()
            t0 = time.monotonic()
            deadline = t0 + duration
            threads = [
                Client(i, srv.url, deadline, stats, seed, jobs_per_client, keys[i])
                for i in range(clients)
            ]
            for t in threads:
                t.start()
            for t in threads:
                t.join(duration + 120.0)
            elapsed = time.monotonic() - t0
            hung = sum(t.is_alive() for t in threads)
            jobs = _drain(srv.url, stats, drain, admin)
            health = httpx.get(srv.url + "/healthz", timeout=10).json()
        finally:
            srv.stop()
            log = srv.log()
    lat = {
        op: {
            "n": len(xs),
            "p50_ms": 1e3 * _pct(xs, 0.5),
            "p95_ms": 1e3 * _pct(xs, 0.95),
            "max_ms": 1e3 * max(xs),
        }
        for op, xs in sorted(stats.latency.items())
    }
    n_req = sum(stats.requests.values())
    errors = sum(stats.errors.values()) + hung
    sync = stats.latency.get("sync", [])
    return {
        "duration_s": round(elapsed, 2),
        "auth": auth,
        "clients": clients,
        "workers": workers,
        "seed": seed,
        "requests": n_req,
        "requests_per_s": round(n_req / elapsed, 1),
        "errors": errors,
        "errors_by_op": dict(stats.errors),
        "throttled_by_op": dict(stats.throttled),
        "hung_clients": hung,
        "sync_p50_ms": round(1e3 * _pct(sync, 0.5), 1) if sync else None,
        "sync_p95_ms": round(1e3 * _pct(sync, 0.95), 1) if sync else None,
        "sync_mean_ms": round(1e3 * statistics.fmean(sync), 1) if sync else None,
        "latency": {
            op: {k: round(v, 1) if isinstance(v, float) else v for k, v in d.items()}
            for op, d in lat.items()
        },
        "jobs_submitted": len(stats.submitted),
        **jobs,
        "server_healthy_after": health.get("status") == "ok",
        "error_samples": stats.error_samples,
        "server_log_tail": log[-600:] if errors else "",
    }


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=60.0, help="seconds of load (default 60)")
    ap.add_argument("--clients", type=int, default=20, help="concurrent clients (default 20)")
    ap.add_argument("--workers", type=int, default=1, help="server job workers (default 1)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the request mix (default 0)")
    ap.add_argument(
        "--drain",
        type=float,
        default=120.0,
        help="seconds to wait for open jobs afterwards (default 120)",
    )
    ap.add_argument(
        "--no-auth",
        action="store_true",
        help="single-user mode: no users, no keys (default: a user and key per client)",
    )
    ap.add_argument(
        "--jobs-per-client",
        type=int,
        default=2,
        help="unfinished jobs a client may have at once (default 2)",
    )
    args = ap.parse_args(argv)
    if not (0 < args.duration <= 3600 and 0 < args.clients <= 200):
        ap.error("duration must be in (0, 3600] s and clients in 1..200")
    os.environ.setdefault("SHIMMY_THREADS", "1")
    out = run_load(
        args.duration,
        args.clients,
        args.workers,
        args.seed,
        args.drain,
        args.jobs_per_client,
        auth=not args.no_auth,
    )
    print(
        f"load: {out['clients']} clients for {out['duration_s']} s: {out['requests']} "
        f"requests ({out['requests_per_s']}/s), {out['errors']} errors; sync sweep p50 "
        f"{out['sync_p50_ms']} ms, p95 {out['sync_p95_ms']} ms; jobs submitted "
        f"{out['jobs_submitted']}, completed {out['jobs_completed']}, lost {out['jobs_lost']}, "
        f"unfinished {out['jobs_unfinished']}; authentication {'on' if out['auth'] else 'off'}"
    )
    prev = PREVIOUS
    print(
        f"  previous (before authentication, 20 clients, 60 s): sync sweep p50 "
        f"{prev['sync_p50_ms']} ms, p95 {prev['sync_p95_ms']} ms, {prev['requests']} requests, "
        f"jobs {prev['jobs']}"
    )
    for op, d in out["latency"].items():
        print(
            f"  {op:<7} n={d['n']:<6} p50 {d['p50_ms']:8.1f} ms  p95 {d['p95_ms']:8.1f} ms  "
            f"max {d['max_ms']:8.1f} ms"
        )
    for e in out["error_samples"]:
        print("  error:", e)
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
