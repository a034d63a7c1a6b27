"""Benchmark: map throughput (cases/s) on 1 and 2 local workers, a 2-worker Dask LocalCluster, and
a multi-host Dask cluster in network namespaces (scheduler + two nodes on a private bridge, see
tests/support/netns.py) with 1, 2 and 4 workers across the two nodes; plus the Dask overhead per
chunk on loopback and over the namespace network. Every cluster's map is compared bit for bit
with the local pool's.

Cost growth: the same map with 1x, 4x and 16x the cases (8, 32 and 128 caster values) on the
2-worker local pool, and the projection of a 100 x 100 x 2 map (20 000 cases, one speed) on a
64-core Dask cluster from the model T = N c / P + (N / k) o + t_start, with c the measured cost
of one case on one core (core-seconds), o the measured Dask overhead per chunk (namespace
network if measured, else loopback), k the cases per chunk and t_start the measured cold start
of a worker (kernel load). Last line: JSON.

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


def growth(model, ps) -> dict:
    """Seconds of the map with 1x, 4x and 16x the cases on the 2-worker local pool."""
    ex = ProcessPoolRunner(2)
    warm = Chunk(model.name, np.zeros((1, model.nx)), model.pvec(ps, 10.0)[None], {})
    ex.map(run_chunk, [warm] * 2)
    out: dict = {}
    base = None
    for f in (1, 4, 16):
        xs = MapAxis("caster_deg", list(np.linspace(0.5, 4.0, 8 * f)))
        t0 = time.perf_counter()
        rep = run_map(model, ps, xs, Y, runner=ex, **ARGS)
        el = time.perf_counter() - t0
        base = base or el
        out[f"growth_{f}x_cases"] = rep.cases
        out[f"growth_{f}x_seconds"] = el
        out[f"growth_{f}x_cost_ratio"] = el / base
        print(f"growth {f:2d}x: {rep.cases} cases in {el:.2f} s ({el / base:.2f}x the 1x time)")
    ex.close()
    return out


def projection(out: dict, cores: int = 64, n_cases: int = 100 * 100 * 2) -> dict:
    """Projected wall time of an n_cases map on a cores-core Dask cluster (README's model):
    chunks of k = max(8, n / (4 P)) cases run in ceil(C / P) waves of k t + o, plus start-up s;
    t = measured core-seconds per case (16x growth run), o = measured overhead per chunk
    (namespace network if measured, else loopback), s = measured kernel load."""
    t = 2.0 * out["growth_16x_seconds"] / out["growth_16x_cases"]
    o = out.get("netns_4_overhead_ms_per_chunk", out["dask_overhead_ms_per_chunk"]) / 1e3
    s = out["kernel_load_seconds"]
    k = max(8, -(-n_cases // (4 * cores)))
    chunks = -(-n_cases // k)
    waves = -(-chunks // cores)
    wall = waves * (k * t + o) + s
    return {
        "projection_cases": n_cases,
        "projection_cores": cores,
        "projection_core_seconds_per_case": t,
        "projection_overhead_s_per_chunk": o,
        "projection_start_seconds": s,
        "projection_chunk_cases": k,
        "projection_chunks": chunks,
        "projection_waves": waves,
        "projection_seconds": wall,
        "projection_cases_per_s": n_cases / wall,
        "projection_model": "T = ceil(C/P) * (k t + o) + s, k = max(8, n/(4P)), C = n/k",
    }


def main() -> None:
    model = get_model(MODEL)
    ps = model.param_set()
    out: dict = {"load_average": [round(v, 2) for v in os.getloadavg()]}
    t0 = time.perf_counter()
    _load_kernel(MODEL)
    out["kernel_load_seconds"] = time.perf_counter() - t0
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
    out.update(growth(model, ps))
    out.update(projection(out))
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
