"""Checks of a running container's server for scripts/container-test (standard library only).

Waits for ``/healthz``; then that the server wants an API key (401 with ``WWW-Authenticate``
without one, ``--key`` being a user's key made in the container), a sweep answered directly (200)
and one run as a job (202) with the key, each compared with the same sweep by the host's ``shimmy
sweep --json`` (every field but ``wall_seconds``; numbers within a relative 1e-9); and that the
server process and all its descendants run as the image's uid, not root. Exit status 0 when
every check passes.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

__all__ = ["main", "compare", "group_processes"]

REL_TOL = 1e-9
IGNORED = {"wall_seconds"}
# With SHIMMY_SYNC_LIMITS=sweep=2 (set by scripts/container-test): 2 cases answer directly,
# 4 cases become a job.
DIRECT = {"speeds_kmh": [50.0], "excitations_deg": [2.0, 10.0]}
AS_JOB = {"speeds_kmh": [40.0, 60.0], "excitations_deg": [2.0, 10.0]}


class CheckFailed(Exception):
    """A check of the container's server did not hold."""


def say(msg: str) -> None:
    print(f"container-test: {msg}", file=sys.stderr, flush=True)


#: The API key sent with every request (``--key``).
KEY: list[str] = []


def request(url: str, body: dict | None = None, timeout: float = 120.0) -> tuple[int, dict]:
    """GET (or POST ``body`` as JSON) ``url`` with the key; the status code and the decoded
    JSON answer (with ``_headers``, the response headers by lower-case name, on an HTTP
    error)."""
    data = None if body is None else json.dumps(body).encode()
    headers = {"Content-Type": "application/json"}
    if KEY:
        headers["Authorization"] = f"Bearer {KEY[0]}"
    req = urllib.request.Request(url, data=data, headers=headers)
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            return r.status, json.loads(r.read() or b"null")
    except urllib.error.HTTPError as e:
        headers = {k.lower(): v for k, v in e.headers.items()}
        return e.code, {"error": e.read().decode(errors="replace"), "_headers": headers}


def check_key_required(url: str) -> None:
    """Without the key, a submission answers 401 with a Bearer challenge."""
    key = KEY.pop()
    try:
        status, body = request(f"{url}/v1/sweeps", {"model": "dual_axle_9dof", **DIRECT})
    finally:
        KEY.append(key)
    challenge = body.get("_headers", {}).get("www-authenticate", "")
    if status != 401 or not challenge.startswith("Bearer"):
        raise CheckFailed(f"without a key: status {status}, WWW-Authenticate {challenge!r}")
    say("POST /v1/sweeps without the API key: 401, WWW-Authenticate: Bearer")


def group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def wait_healthy(url: str, pgid: int, timeout: float = 180.0) -> dict:
    """Poll ``url``/healthz until it answers 200; fail early when the server's group is gone."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if not group_alive(pgid):
            raise CheckFailed("the server exited before answering /healthz")
        try:
            status, body = request(f"{url}/healthz", timeout=5)
            if status == 200:
                return body
        except (OSError, ValueError):
            pass
        time.sleep(0.5)
    raise CheckFailed(f"/healthz did not answer 200 within {timeout:.0f} s")


def compare(got: object, want: object, path: str = "") -> float:
    """Largest relative difference of the numbers in ``got`` and ``want``; raises CheckFailed
    where keys, lengths, strings, booleans or null differ, or a number differs by more than
    REL_TOL."""
    if isinstance(want, dict):
        if not isinstance(got, dict) or set(got) - IGNORED != set(want) - IGNORED:
            raise CheckFailed(f"{path or '/'}: keys differ")
        return max(
            (compare(got[k], want[k], f"{path}/{k}") for k in want if k not in IGNORED),
            default=0.0,
        )
    if isinstance(want, list):
        if not isinstance(got, list) or len(got) != len(want):
            raise CheckFailed(f"{path}: lengths differ")
        return max(
            (compare(g, w, f"{path}[{i}]") for i, (g, w) in enumerate(zip(got, want))), default=0.0
        )
    numeric = (int, float)
    if isinstance(want, numeric) and not isinstance(want, bool):
        if not isinstance(got, numeric) or isinstance(got, bool):
            raise CheckFailed(f"{path}: {got!r} is not a number like {want!r}")
        if math.isnan(got) or math.isnan(want):
            raise CheckFailed(f"{path}: NaN")
        rel = abs(got - want) / max(1.0, abs(want))
        if rel > REL_TOL:
            raise CheckFailed(f"{path}: container {got!r}, host {want!r}")
        return rel
    if got != want:
        raise CheckFailed(f"{path}: container {got!r}, host {want!r}")
    return 0.0


def host_sweep(shimmy: str, speeds: list[float], excitations: list[float]) -> dict:
    """The same sweep by the host's CLI (default model and adhesion, like the request)."""
    cmd = [
        shimmy,
        "sweep",
        "--speeds",
        ",".join(f"{v:g}" for v in speeds),
        "--excitations",
        ",".join(f"{v:g}" for v in excitations),
        "--json",
        "--no-progress",
    ]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
    if out.returncode != 0:
        raise CheckFailed(f"host {' '.join(cmd)} failed: {out.stderr[-2000:]}")
    return json.loads(out.stdout)


def check_sweeps(url: str, shimmy: str) -> float:
    """POST /v1/sweeps directly and as a job; the largest relative difference to the host."""
    worst = 0.0
    status, body = request(f"{url}/v1/sweeps", {"model": "dual_axle_9dof", **DIRECT})
    if status != 200:
        raise CheckFailed(f"direct sweep: status {status}: {body}")
    want = host_sweep(shimmy, DIRECT["speeds_kmh"], DIRECT["excitations_deg"])
    worst = max(worst, compare(body, want))
    say(f"POST /v1/sweeps (200, {body['cases']} cases): same as the host's CLI")

    status, body = request(f"{url}/v1/sweeps", {"model": "dual_axle_9dof", **AS_JOB})
    if status != 202:
        raise CheckFailed(f"sweep job: status {status}: {body}")
    job = body["id"]
    deadline = time.monotonic() + 300
    while True:
        status, body = request(f"{url}/v1/jobs/{job}")
        if status != 200:
            raise CheckFailed(f"job {job}: status {status}: {body}")
        if body["state"] not in ("queued", "running"):
            break
        if time.monotonic() > deadline:
            raise CheckFailed(f"job {job} still {body['state']} after 300 s")
        time.sleep(0.3)
    if body["state"] != "done":
        raise CheckFailed(f"job {job} ended {body['state']}: {body}")
    status, body = request(f"{url}/v1/jobs/{job}/result")
    if status != 200:
        raise CheckFailed(f"job {job} result: status {status}: {body}")
    want = host_sweep(shimmy, AS_JOB["speeds_kmh"], AS_JOB["excitations_deg"])
    worst = max(worst, compare(body["result"], want))
    say(f"POST /v1/sweeps (202 job, {body['result']['cases']} cases): same as the host's CLI")
    return worst


def group_processes(pgid: int) -> dict[int, tuple[int, int, list[str]]]:
    """Processes of process group ``pgid``: pid -> (parent pid, real uid, argv)."""
    found = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            status = (d / "status").read_text()
            argv = (d / "cmdline").read_bytes().decode(errors="replace").split("\0")
        except (OSError, IndexError):
            continue
        if int(fields[2]) != pgid:
            continue
        uids = next(line.split()[1:] for line in status.splitlines() if line.startswith("Uid:"))
        if len(set(uids)) != 1:
            raise CheckFailed(f"pid {d.name}: real/effective/saved uids differ: {uids}")
        found[int(d.name)] = (int(fields[1]), int(uids[0]), [a for a in argv if a])
    return found


def check_user(pgid: int, uid: int) -> None:
    """The ``shimmy serve`` process and every process under it run as ``uid``."""
    procs = group_processes(pgid)
    servers = [
        p
        for p, (_, _, argv) in procs.items()
        if argv
        and not Path(argv[0]).name.startswith("buildah")
        and "serve" in argv
        and any(Path(a).name == "shimmy" for a in argv[:2])
    ]
    if len(servers) != 1:
        raise CheckFailed(f"expected one shimmy serve process, found {servers} in {procs}")
    tree, todo = [], list(servers)
    while todo:
        p = todo.pop()
        tree.append(p)
        todo += [c for c, (ppid, _, _) in procs.items() if ppid == p]
    wrong = {p: procs[p][1] for p in tree if procs[p][1] != uid}
    if wrong:
        raise CheckFailed(f"processes not running as uid {uid}: {wrong}")
    say(f"server pid {servers[0]} and its {len(tree) - 1} child processes run as uid {uid}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--url", required=True, help="base URL of the container's server")
    ap.add_argument("--pgid", type=int, required=True, help="process group of `buildah run`")
    ap.add_argument("--uid", type=int, required=True, help="uid the server must run as")
    ap.add_argument("--host-shimmy", required=True, help="the host's shimmy executable")
    ap.add_argument("--key", help="API key of a user (the server requires keys)")
    ap.add_argument("--wait-only", action="store_true", help="only wait for /healthz")
    args = ap.parse_args(argv)
    if args.key:
        KEY.append(args.key)
    try:
        health = wait_healthy(args.url, args.pgid)
        if args.wait_only:
            say(f"GET /healthz: 200 {json.dumps(health)}")
            return 0
        if args.key:
            check_key_required(args.url)
        worst = check_sweeps(args.url, args.host_shimmy)
        say(f"largest relative difference container vs host: {worst:.3g}")
        check_user(args.pgid, args.uid)
    except CheckFailed as e:
        say(f"FAIL: {e}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
