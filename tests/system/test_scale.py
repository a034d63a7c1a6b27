"""Scale-out: the same map on the in-process runner, the local pool and a Dask LocalCluster."""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest

from dynamics.errors import Cancelled
from dynamics.maps import MapAxis, run_map
from dynamics.runners import DaskRunner, InlineRunner, ProcessPoolRunner

OPTS = dict(t_min=9.0, t_max=30.0, t_extend=6.0)


def _map(dual, runner, **kw):
    ps = dual.param_set()
    x = MapAxis("caster_deg", [1.5, 2.5, 3.5])
    y = MapAxis("mu", [0.6, 0.8])
    return run_map(dual, ps, x, y, [60.0, 65.0], runner=runner, chunk_cases=2, **OPTS, **kw)


@pytest.fixture(scope="module")
def reference(dual):
    return _map(dual, InlineRunner())


def _same(a, b):
    assert np.array_equal(a.max_amplitude_deg, b.max_amplitude_deg)
    assert np.array_equal(a.amplitude_difference_deg, b.amplitude_difference_deg)
    assert np.array_equal(a.coexistence, b.coexistence)


def test_map_has_structure(reference):
    # the map is not trivially zero: shimmy at high caster and adhesion, none at low
    amp = reference.max_amplitude_deg[1]
    assert amp[1, 2] > 1.0 and amp[0, 0] < 0.05


def test_local_pool_equals_inline(dual, reference):
    ex = ProcessPoolRunner(2)
    try:
        _same(_map(dual, ex), reference)
    finally:
        ex.close()


@pytest.fixture(scope="module")
def cluster():
    from distributed import Client, LocalCluster

    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as lc,
        Client(lc) as client,
    ):
        client.run(os.environ.__setitem__, "SHIMMY_THREADS", "1")
        yield client


def test_dask_cluster_equals_local(dual, reference, cluster):
    _same(_map(dual, DaskRunner(client=cluster)), reference)


def test_worker_killed_mid_map_same_result(dual, reference, cluster):
    pids = cluster.run(os.getpid)
    victim = sorted(pids.values())[0]
    state = {"killed": False}

    def progress(frac):
        if not state["killed"] and frac > 0.1:
            os.kill(victim, signal.SIGKILL)
            state["killed"] = True

    rep = _map(dual, DaskRunner(client=cluster), progress=progress)
    assert state["killed"]
    _same(rep, reference)


def test_cancel_stops_the_map(dual, cluster):
    calls = {"n": 0}

    def cancel():
        calls["n"] += 1
        return True

    with pytest.raises(Cancelled):
        _map(dual, DaskRunner(client=cluster), cancel=cancel)
    with pytest.raises(Cancelled):
        _map(dual, InlineRunner(), cancel=cancel)
