"""Multi-host Dask on one machine: a scheduler and two worker nodes in network namespaces of their
own on a private bridge (tests/support/netns.py), each node with its own cold kernel cache.

The scheduler and workers start with the README's commands; ``shimmy map`` runs on the scheduler
host against ``tcp://10.231.0.1:8786``. Checked: the map equals the local process pool's bit for
bit, and so does the robust design's audit; each cold node compiles the kernel once although two workers start on it; a node that
disappears mid-map (link down, processes killed) and a scheduler restarted mid-map cost time, not
numbers; nothing the test made (namespace or process) outlives it. Skips, saying why, where namespaces cannot be created.
"""

from __future__ import annotations

import io
import json
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from tests.support.netns import REPO, NetnsCluster, netns_unavailable

SHIMMY = str(Path(sys.executable).parent / "shimmy")
MAP = ["map", "--x", "caster_deg=0.5:4:0.5", "--y", "mu=0.4:0.8:0.1", "--speed", "65", "--json"]


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    reason = netns_unavailable()
    if reason:
        pytest.skip(f"no network namespaces here: {reason}")
    nc = NetnsCluster(tmp_path_factory.mktemp("netns"))
    try:
        nc.up()
        nc.start_scheduler()
        for node in ("node1", "node2"):
            nc.start_workers(node)
        nc.workers = nc.wait_workers(4)
        yield nc
    finally:
        left = nc.close()
    assert left == [], f"left behind: {left}"


@pytest.fixture(scope="module")
def local_map(tmp_path_factory):
    """The same map on the local process pool (host network, no cluster)."""
    out = tmp_path_factory.mktemp("local") / "local.npz"
    res = subprocess.run(
        [SHIMMY, *MAP, "--executor", "local", "--out", str(out)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    return out


def _arrays(path: Path) -> dict:
    with np.load(io.BytesIO(path.read_bytes())) as z:
        arrays = {k: z[k] for k in z.files if k != "summary"}
        summary = json.loads(z["summary"].tobytes())
    summary.pop("wall_seconds")
    return arrays | {"summary": summary}


def _same_bits(a: Path, b: Path) -> None:
    x, y = _arrays(a), _arrays(b)
    assert x["summary"] == y["summary"]
    assert x.keys() == y.keys()
    for k in x:
        if k != "summary":
            assert x[k].dtype == y[k].dtype and x[k].tobytes() == y[k].tobytes(), k


def _cluster_map(nc: NetnsCluster, out: Path, on_progress=None) -> tuple[int, str]:
    """``shimmy map --scheduler ...`` on the scheduler host; on_progress(percent) per update of
    its progress bar. Returns (exit code, output)."""
    argv = [SHIMMY, *MAP, "--progress", "--scheduler", nc.scheduler_address, "--out", str(out)]
    proc = subprocess.Popen(
        nc.argv("sched", argv),
        cwd=REPO,
        env=nc.env("sched"),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    watchdog = threading.Timer(300, proc.kill)
    watchdog.start()
    err, tail = [], ""
    try:
        while chunk := proc.stderr.read(64):
            err.append(chunk)
            tail += chunk
            for pct in re.findall(r"(\d+)%\|", tail):
                if on_progress is not None:
                    on_progress(int(pct))
            tail = tail[-16:]
        proc.wait(timeout=30)
    finally:
        watchdog.cancel()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, "".join(err)


def test_workers_on_two_hosts_not_loopback(cluster):
    hosts = sorted(a.split("//")[1].split(":")[0] for a in cluster.workers)
    assert hosts == [cluster.addr["node1"]] * 2 + [cluster.addr["node2"]] * 2


def test_map_equals_local_pool_and_cold_nodes_compile_once(cluster, local_map, tmp_path):
    rc, log = _cluster_map(cluster, tmp_path / "net.npz")
    assert rc == 0, log[-3000:]
    _same_bits(tmp_path / "net.npz", local_map)
    for node in ("node1", "node2"):  # two cold workers per node, one compilation per node
        builds = (cluster.cache_dir(node) / "build.log").read_text().splitlines()
        assert len([b for b in builds if "dual_axle_9dof" in b]) == 1, builds


AUDIT = """
import json, sys
from dynamics import get_model
from dynamics.runners import get_runner
from optimizer import build_box
from optimizer.audit import run_audit
m = get_model("dual_axle_9dof")
ps = m.param_set()
box = build_box(m, ps, mu_range=(0.4, 0.8), uncertain={"M": (40.0, 65.0)})
arg = sys.argv[1]
runner = get_runner(scheduler=arg) if arg.startswith("tcp://") else get_runner(arg)
res = run_audit(m, ps, box, (5.0, 100.0), {}, n_samples=64, runner=runner)
out = {k: v for k, v in res.to_dict().items() if k not in ("wall_seconds", "runner")}
print(json.dumps({"runner": res.runner, "audit": out}))
"""


def _audit(argv: list[str], env=None) -> dict:
    res = subprocess.run(argv, cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout.splitlines()[-1])


def test_robust_audit_on_the_cluster_equals_the_inline_audit(cluster):
    # the robust design's audit (Sobol samples over the (mu, M) box x speed, and its corners)
    # sends its chunks to the namespace cluster; the counts and flagged points are the inline ones
    py = [sys.executable, "-c", AUDIT]
    net = _audit(cluster.argv("sched", [*py, cluster.scheduler_address]), cluster.env("sched"))
    here = _audit([*py, "inline"])
    assert net["runner"] == "DaskRunner" and here["runner"] == "InlineRunner"
    assert net["audit"] == here["audit"]
    assert net["audit"]["cases"] == 2 * (64 + 4 * 20)  # 2 excitations, 4 corners x 20 speeds
    assert net["audit"]["shimmy"] > 0  # the default design shimmies inside this box


def test_scheduler_restart_mid_map_same_numbers(cluster, local_map, tmp_path):
    # the test plays the hosts' supervisor (systemd, Kubernetes): a new scheduler at the same
    # address, and the workers (which stop when their scheduler goes) started again
    state: dict = {}

    def on_progress(pct: int) -> None:
        if "killed_at" not in state and 0 < pct < 100:
            state["killed_at"] = pct
            cluster.scheduler.kill()
            cluster.scheduler.wait()
            cluster.start_scheduler("scheduler-2")
            for node in ("node1", "node2"):
                cluster.wait_gone(node)
                cluster.start_workers(node)

    rc, log = _cluster_map(cluster, tmp_path / "net.npz", on_progress)
    assert rc == 0, log[-3000:]
    assert 0 < state["killed_at"] < 100
    assert "lost the Dask scheduler mid-map" in log
    _same_bits(tmp_path / "net.npz", local_map)
    cluster.workers = cluster.wait_workers(4)
    for node in ("node1", "node2"):  # restarted workers found the node's kernel: no recompile
        builds = (cluster.cache_dir(node) / "build.log").read_text().splitlines()
        assert len(builds) == 1, builds


def test_node_lost_mid_map_same_numbers(cluster, local_map, tmp_path):
    state: dict = {}

    def on_progress(pct: int) -> None:
        if "removed_at" not in state and 0 < pct < 100:
            state["removed_at"] = pct
            state["t"] = time.monotonic()
            cluster.remove_node("node2")

    rc, log = _cluster_map(cluster, tmp_path / "net.npz", on_progress)
    assert rc == 0, log[-3000:]
    assert 0 < state["removed_at"] < 100
    assert cluster.pids("node2") == []
    sched_log = (cluster.logs / "scheduler-2.log").read_text()
    assert f"Remove worker addr: tcp://{cluster.addr['node2']}" in sched_log
    _same_bits(tmp_path / "net.npz", local_map)


def test_leftover_check_sees_a_stray_process(cluster):
    # the teardown check is not vacuous: a process carrying the cluster's tag is reported
    stray = subprocess.Popen(["sleep", "30"], env=cluster.env("sched"))
    try:
        assert f"process {stray.pid}" in cluster.leftovers()
    finally:
        stray.kill()
        stray.wait()
    assert f"process {stray.pid}" not in cluster.leftovers()
