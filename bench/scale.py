"""Benchmark: map throughput (cases/s) on 1 and 2 local workers, a 2-worker Dask LocalCluster, and
a multi-host Dask cluster in network namespaces (scheduler + two nodes on a private bridge, see
tests/support/netns.py) with 1, 2 and 4 workers across the two nodes; plus the Dask overhead per
chunk on loopback and over the namespace network. Every cluster's map is compared bit for bit
with the local pool's. Last line: JSON.

Run: ``python bench/scale.py`` (the namespace cluster needs root and iproute2; without them its
figures are left out and ``netns_skipped`` says why).
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from dynamics import get_model  # noqa: E402
from dynamics.maps import MapAxis, run_map  # noqa: E402
from dynamics.runners import Chunk, DaskRunner, ProcessPoolRunner, run_chunk  # noqa: E402

MODEL = "dual_axle_9dof"
X = MapAxis("caster_deg", list(np.linspace(0.5, 4.0, 8)))
Y = MapAxis("mu", [0.4, 0.5, 0.6, 0.7, 0.8])
ARGS = dict(speeds_kmh=[65.0], excitations_deg=(2.0, 10.0), chunk_cases=8)
NOOP_CHUNKS = 200
#: (workers on node 1, workers on node 2) per cluster size
LAYOUT = {1: (1, 0), 2: (1, 1), 4: (2, 2)}


def _noop(chunk: Chunk) -> int:
    return chunk.start


def _load_kernel(name: str) -> str:
    from dynamics.csim import load_library

    return str(load_library(get_model(name)).path)


def _dask_figures(runner: DaskRunner) -> tuple[np.ndarray, float, float]:
    """(max amplitudes, cases/s, overhead ms per chunk) of the map on a warm Dask cluster."""
    model = get_model(MODEL)
    runner.client.run(_load_kernel, MODEL)  # compile (cold node) and load, untimed
    t0 = time.perf_counter()
    rep = run_map(model, model.param_set(), X, Y, runner=runner, **ARGS)
    rate = rep.cases / (time.perf_counter() - t0)
    empty = (np.zeros((0, model.nx)), np.zeros((0, model.np_full)))
    items = [Chunk(MODEL, *empty, {}, k) for k in range(NOOP_CHUNKS)]
    t0 = time.perf_counter()
    runner.map(_noop, items)
    overhead = 1e3 * (time.perf_counter() - t0) / NOOP_CHUNKS
    return rep.max_amplitude_deg, rate, overhead


def inner(address: str, out: str) -> None:
    """Client side on the scheduler host of the namespace cluster (run by :func:`netns`)."""
    runner = DaskRunner(address)
    try:
        amp, rate, overhead = _dask_figures(runner)
    finally:
        runner.close()
    np.save(out, amp)
    print(json.dumps({"cases_per_s": rate, "overhead_ms_per_chunk": overhead}))


def netns(ref: np.ndarray) -> dict:
    """Figures of the namespace cluster for 1, 2 and 4 workers (see module doc)."""
    from tests.support.netns import NetnsCluster, netns_unavailable

    reason = netns_unavailable()
    if reason:
        return {"netns_skipped": reason}
    out: dict = {}
    equal = True
    with tempfile.TemporaryDirectory() as tmp, NetnsCluster(Path(tmp)) as nc:
        nc.start_scheduler()
        for n, per_node in LAYOUT.items():
            for node, k in zip(("node1", "node2"), per_node):
                if k:
                    nc.start_workers(node, str(k))
            nc.wait_workers(n)
            amp = Path(tmp) / f"amp{n}.npy"
            argv = [sys.executable, str(Path(__file__).resolve()), "--inner"]
            argv += [nc.scheduler_address, str(amp)]
            res = nc.run("sched", argv, timeout=600)
            if res.returncode != 0:
                raise RuntimeError(res.stderr[-3000:])
            fig = json.loads(res.stdout.strip().splitlines()[-1])
            out[f"netns_{n}_cases_per_s"] = fig["cases_per_s"]
            out[f"netns_{n}_overhead_ms_per_chunk"] = fig["overhead_ms_per_chunk"]
            equal &= bool(np.array_equal(np.load(amp), ref))
            print(f"namespace cluster, {n} worker(s) on {per_node}: {fig}")
            for node in ("node1", "node2"):
                nc.stop_workers(node)
            nc.wait_workers(0)
        left = nc.close()
    out["netns_equals_local"] = equal
    out["netns_left_behind"] = left
    return out


def main() -> None:
    model = get_model(MODEL)
    ps = model.param_set()
    out: dict = {}
    ref = None
    for workers in (1, 2):
        ex = ProcessPoolRunner(workers)
        warm = Chunk(model.name, np.zeros((1, model.nx)), model.pvec(ps, 10.0)[None], {})
        ex.map(run_chunk, [warm] * workers)  # start workers and load the kernel, untimed
        t0 = time.perf_counter()
        rep = run_map(model, ps, X, Y, runner=ex, **ARGS)
        el = time.perf_counter() - t0
        ex.close()
        out[f"local_{workers}_cases_per_s"] = rep.cases / el
        ref = ref if ref is not None else rep.max_amplitude_deg
        print(f"local pool, {workers} worker(s): {rep.cases} cases in {el:.2f} s")
    from distributed import Client, LocalCluster

    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as lc,
        Client(lc) as client,
    ):
        client.run(os.environ.__setitem__, "SHIMMY_THREADS", "1")
        amp, rate, overhead = _dask_figures(DaskRunner(client=client))
        out["dask_2_cases_per_s"] = rate
        out["dask_equals_local"] = bool(np.array_equal(amp, ref))
        out["dask_overhead_ms_per_chunk"] = overhead
        print(f"dask LocalCluster, 2 workers: {rate:.1f} cases/s")
    out.update(netns(ref))
    out["cases"] = rep.cases
    out["chunk_cases"] = ARGS["chunk_cases"]
    out["cores"] = os.cpu_count()
    out["scaling_2_vs_1_local"] = out["local_2_cases_per_s"] / out["local_1_cases_per_s"]
    print(json.dumps(out))


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "--inner":
        inner(sys.argv[2], sys.argv[3])
    else:
        main()
