"""Workers that run other code are refused; cluster health and the fallback policy.

Rogue workers are real Dask worker processes on loopback that import another shimmy tree
(``PYTHONPATH``, with ``python -S`` so that this checkout's editable install is not seen):
another project version (its own dist-info), other model equations (a copied ``dynamics`` with
one coefficient changed), or a shimmy too old to report its identity (a copy without
``dynamics/identity.py``).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

import numpy as np
import pytest

from dynamics import get_model
from dynamics.csim import source_hash
from dynamics.errors import ClusterError, VersionMismatchError
from dynamics.identity import identity, project_version
from dynamics.runners import (
    Chunk,
    DaskRunner,
    ProcessPoolRunner,
    _guarded,
    cluster_status,
    get_runner,
    run_chunk,
)
from tests.support.polling import poll
from tests.support.server import free_port

REPO = Path(__file__).resolve().parents[2]
KPHI = 'Kphi = 0.5 * p["k_c"] * B**2'


def _fake_tree(root: Path, kind: str) -> Path:
    """A directory that, first on PYTHONPATH, makes a worker run another shimmy."""
    d = root / kind
    shutil.copytree(REPO / "dynamics", d / "dynamics", ignore=shutil.ignore_patterns("__pycache__"))
    if kind == "version":
        info = d / "shimmy-0.0.9.dist-info"
        info.mkdir()
        (info / "METADATA").write_text("Metadata-Version: 2.1\nName: shimmy\nVersion: 0.0.9\n")
    elif kind == "equations":
        model = d / "dynamics" / "models" / "dual_axle_9dof.py"
        text = model.read_text()
        assert KPHI in text
        model.write_text(text.replace(KPHI, KPHI.replace("0.5", "0.55")))
    elif kind == "old":
        (d / "dynamics" / "identity.py").unlink()
    return d


def _chunk(dual) -> Chunk:
    ps = dual.param_set()
    x0 = dual.excite(np.radians(2.0), ps)[None]
    return Chunk(dual.name, x0, dual.pvec(ps, 60 / 3.6)[None], dict(t_min=3.0, t_max=3.0), 0)


@pytest.fixture(scope="module")
def lc():
    from distributed import Client, LocalCluster

    with (
        LocalCluster(
            n_workers=0, processes=True, host="127.0.0.1", dashboard_address=None
        ) as cluster,
        Client(cluster, set_as_default=False) as client,
    ):
        yield cluster, client


@pytest.fixture(scope="module")
def rogues(lc, tmp_path_factory):
    """Three rogue workers joined to the (otherwise empty) cluster: {kind: address}."""
    cluster, client = lc
    root = tmp_path_factory.mktemp("rogue")
    procs, names = {}, {}
    try:
        for kind in ("version", "equations", "old"):
            # -S: no .pth files, so nothing falls through to this checkout's editable install
            argv = [sys.executable, "-S", "-m", "distributed.cli.dask_worker"]
            argv += [cluster.scheduler_address, "--nthreads", "1", "--name", f"rogue-{kind}"]
            path = f"{_fake_tree(root, kind)}{os.pathsep}{sysconfig.get_paths()['purelib']}"
            env = dict(os.environ, PYTHONPATH=path, SHIMMY_THREADS="1")
            procs[kind] = subprocess.Popen(argv, cwd=root, env=env, stderr=subprocess.DEVNULL)
        client.wait_for_workers(3, timeout=90)
        names = {w["name"]: a for a, w in client.scheduler_info()["workers"].items()}
        yield {kind: names[f"rogue-{kind}"] for kind in procs}
    finally:
        for p in procs.values():
            p.terminate()
        for p in procs.values():
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        poll(
            lambda: set(client.nthreads()) & set(names.values()),
            lambda left: not left,
            timeout=30,
            interval=0.1,
            what="the rogue workers to leave",
        )


def test_map_refused_naming_each_rogue_and_both_versions(dual, lc, rogues):
    _, client = lc
    with pytest.raises(VersionMismatchError) as err:
        DaskRunner(client=client).map(run_chunk, [_chunk(dual)])
    msg = str(err.value)
    mine = project_version()
    assert f"worker {rogues['version']} runs shimmy 0.0.9, this client shimmy {mine}" in msg
    theirs = source_hash(get_model(dual.name))
    assert f"worker {rogues['equations']} runs shimmy {mine}" in msg
    eq = msg.split(f"worker {rogues['equations']}")[1].split("; worker")[0]
    assert "dual_axle_9dof equations " in eq and f" vs {theirs}" in eq
    assert eq.split("equations ")[1].split(" vs")[0] != theirs
    assert f"worker {rogues['old']} cannot report its shimmy version" in msg


def test_each_task_checks_its_worker(dual, lc, rogues):
    # a worker that joins after the map's start check is caught by the task itself
    _, client = lc
    expect = identity([dual.name])
    for kind in ("version", "equations"):
        fut = client.submit(
            _guarded, _chunk(dual), fn=run_chunk, expect=expect, workers=[rogues[kind]], pure=False
        )
        with pytest.raises(VersionMismatchError, match=f"worker {rogues[kind]} runs shimmy"):
            fut.result(timeout=60)


def test_guard_passes_matching_code_and_refuses_other(dual):
    item = _chunk(dual)
    direct = run_chunk(item)
    guarded = _guarded(item, run_chunk, identity([dual.name]))
    assert np.array_equal(guarded.amplitude, direct.amplitude)
    other = {"version": "9.9.9", "models": {dual.name: "0" * 16}}
    with pytest.raises(VersionMismatchError, match=r"runs shimmy .* this client shimmy 9\.9\.9"):
        _guarded(item, run_chunk, other)


def test_cluster_status_states(lc, rogues):
    cluster, _ = lc
    st = cluster_status(cluster.scheduler_address)
    assert st.state == "mismatch" and st.workers == 3
    assert rogues["version"] in st.message
    runner = get_runner(scheduler=cluster.scheduler_address, fallback=True)
    try:  # the service's policy: never compute on a mismatched cluster
        assert isinstance(runner, ProcessPoolRunner) and runner.fallback.state == "mismatch"
    finally:
        runner.close()


def test_cluster_status_ok_and_no_workers(dual, lc, rogues):
    # runs after the rogues' tests: they are retired first
    cluster, client = lc
    for addr in rogues.values():
        client.retire_workers([addr], close_workers=True)
    poll(client.nthreads, lambda w: not w, timeout=30, interval=0.1, what="no workers")
    assert cluster_status(cluster.scheduler_address).state == "no-workers"
    cluster.scale(1)
    client.wait_for_workers(1, timeout=60)
    st = cluster_status(cluster.scheduler_address)
    assert (st.state, st.workers) == ("ok", 1), st.message
    runner = get_runner(scheduler=cluster.scheduler_address, fallback=True)
    try:
        assert isinstance(runner, DaskRunner)
        res = runner.map(run_chunk, [_chunk(dual)])[0]
        assert np.array_equal(res.amplitude, run_chunk(_chunk(dual)).amplitude)
    finally:
        runner.close()


def test_unreachable_scheduler(monkeypatch):
    import dask

    address = f"tcp://127.0.0.1:{free_port()}"  # nothing listens there
    t0 = time.monotonic()
    st = cluster_status(address, timeout=2)
    assert st.state == "unreachable" and st.workers == 0 and address in st.message
    assert time.monotonic() - t0 < 15
    assert st.as_dict()["state"] == "unreachable"
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", address)
    with dask.config.set({"distributed.comm.timeouts.connect": "2s"}):
        with pytest.raises(ClusterError, match="cannot reach the Dask scheduler"):
            get_runner("local")  # CLI policy: the named cluster or an error
        runner = get_runner("inline", fallback=True)
    assert runner.fallback is not None and runner.fallback.state == "unreachable"
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS")
    assert get_runner("local").fallback is None
