"""Benchmark: map throughput (cases/s) on 1 and 2 local workers and a 2-worker Dask LocalCluster,
plus the Dask scheduler overhead per chunk. Last line: JSON.

Run: ``python bench/scale.py``
"""

from __future__ import annotations

import json
import os
import time

import numpy as np

from dynamics import get_model
from dynamics.maps import MapAxis, run_map
from dynamics.runners import Chunk, DaskRunner, ProcessPoolRunner, run_chunk


def _noop(chunk: Chunk) -> int:
    return chunk.start


def main() -> None:
    model = get_model("dual_axle_9dof")
    ps = model.param_set()
    x = MapAxis("caster_deg", list(np.linspace(0.5, 4.0, 8)))
    y = MapAxis("mu", [0.4, 0.5, 0.6, 0.7, 0.8])
    args = dict(speeds_kmh=[65.0], excitations_deg=(2.0, 10.0), chunk_cases=8)
    out: dict[str, float] = {}
    ref = None
    for workers in (1, 2):
        ex = ProcessPoolRunner(workers)
        warm = Chunk(model.name, np.zeros((1, model.nx)), model.pvec(ps, 10.0)[None], {})
        ex.map(run_chunk, [warm] * workers)  # start workers and load the kernel, untimed
        t0 = time.perf_counter()
        rep = run_map(model, ps, x, y, runner=ex, **args)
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
        ex = DaskRunner(client=client)
        run_map(model, ps, x, MapAxis("mu", [0.8]), runner=ex, **args)  # warm-up: load kernel
        t0 = time.perf_counter()
        rep = run_map(model, ps, x, y, runner=ex, **args)
        el = time.perf_counter() - t0
        out["dask_2_cases_per_s"] = rep.cases / el
        out["dask_equals_local"] = bool(np.array_equal(rep.max_amplitude_deg, ref))
        print(f"dask LocalCluster, 2 workers: {rep.cases} cases in {el:.2f} s")
        n = 200
        items = [
            Chunk(model.name, np.zeros((0, model.nx)), np.zeros((0, model.np_full)), {}, k)
            for k in range(n)
        ]
        t0 = time.perf_counter()
        ex.map(_noop, items)
        out["dask_overhead_ms_per_chunk"] = 1e3 * (time.perf_counter() - t0) / n
    out["cases"] = rep.cases
    out["scaling_2_vs_1_local"] = out["local_2_cases_per_s"] / out["local_1_cases_per_s"]
    print(json.dumps(out))


if __name__ == "__main__":
    main()
