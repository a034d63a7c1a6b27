"""Benchmark: the full stability report for one μ vs the brute-force protocol sweep.

Report: Hopf points (both friction treatments), cycle branches by continuation, folds,
coexistence and trigger threshold over 1-120 km/h at μ = 0.8. Sweep: the protocol at 0.5 km/h
over the same range with 2° and 10° excitations (what one would otherwise run to find the
intervals). Both timed in this run after one untimed warm-up (compilation is cached on disk),
each the best of --repeat interleaved runs (the machine is shared). One more, untimed run of
the report measures where its time goes (``report_breakdown``: compiled sensitivity flows,
value flows, orbit records, ensemble simulations of the probes, and the rest). Last line: JSON
with seconds, sweep_seconds, ratio, the breakdown and the load average.

Run: ``python bench/continuation.py [--repeat 3]``
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import time

import numpy as np

from dynamics import get_model
from dynamics.analysis import run_analysis
from dynamics.csim import CLibrary
from dynamics.orbits.cflow import CompiledFlow
from dynamics.sweep import run_sweep


def _best(fn, repeat: int):
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


@contextlib.contextmanager
def _timed_calls(spent: dict[str, float]):
    """Add the wall time of the compiled calls to spent[kind] while the block runs."""
    targets = {
        "sensitivity_flows_s": (CompiledFlow, "flow_sens"),
        "value_flows_s": (CompiledFlow, "flow"),
        "orbit_records_s": (CompiledFlow, "trajectory"),
        "probe_simulations_s": (CLibrary, "run"),
    }
    saved = {}
    for kind, (cls, name) in targets.items():
        orig = getattr(cls, name)
        saved[(cls, name)] = orig
        spent.setdefault(kind, 0.0)

        def wrapped(*args, _orig=orig, _kind=kind, **kw):
            t0 = time.perf_counter()
            try:
                return _orig(*args, **kw)
            finally:
                spent[_kind] += time.perf_counter() - t0

        setattr(cls, name, wrapped)
    try:
        yield spent
    finally:
        for (cls, name), orig in saved.items():
            setattr(cls, name, orig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="timed runs of each: the best of N")
    args = ap.parse_args()
    model = get_model("dual_axle_9dof")
    ps = model.param_set()
    speeds = np.arange(1.0, 120.0 + 1e-9, 1.0)
    load = os.getloadavg()
    run_analysis(model, ps, speeds, mu=0.8)  # warm-up: compile / load kernels
    sweep_speeds = np.arange(1.0, 120.0 + 1e-9, 0.5)
    seconds = sweep_seconds = float("inf")
    for _ in range(args.repeat):  # interleaved, so both see the same load
        s, rep = _best(lambda: run_analysis(model, ps, speeds, mu=0.8), 1)
        w, sw = _best(lambda: run_sweep(model, ps, sweep_speeds, (2.0, 10.0), mu=0.8), 1)
        seconds, sweep_seconds = min(seconds, s), min(sweep_seconds, w)
    spent: dict[str, float] = {}
    with _timed_calls(spent):
        t0 = time.perf_counter()
        run_analysis(model, ps, speeds, mu=0.8)
        total = time.perf_counter() - t0
    breakdown = {k: round(v, 4) for k, v in spent.items()}
    breakdown["rest_s"] = round(total - sum(spent.values()), 4)
    breakdown["total_s"] = round(total, 4)
    print(
        f"report: {seconds:.2f} s; folds {[round(v, 2) for v in rep.folds_kmh]} km/h, "
        f"coexistence {rep.coexistence_kmh}"
    )
    print(
        f"sweep:  {sweep_seconds:.2f} s ({sw.cases} cases); protocol coexistence "
        f"{sw.protocol_coexistence_kmh}"
    )
    print(f"report breakdown (one more run): {breakdown}")
    print(
        json.dumps(
            {
                "seconds": seconds,
                "sweep_seconds": sweep_seconds,
                "ratio": sweep_seconds / seconds,
                "folds_kmh": rep.folds_kmh,
                "coexistence_kmh": rep.coexistence_kmh,
                "protocol_coexistence_kmh": sw.protocol_coexistence_kmh,
                "sweep_cases": sw.cases,
                "report_breakdown": breakdown,
                "load_average": [round(v, 2) for v in load],
            }
        )
    )


if __name__ == "__main__":
    main()
