"""Benchmark: the full stability report for one μ vs the brute-force protocol sweep.

Report: Hopf points (both friction treatments), cycle branches by continuation, folds,
coexistence and trigger threshold over 1-120 km/h at μ = 0.8. Sweep: the protocol at 0.5 km/h
over the same range with 2° and 10° excitations (what one would otherwise run to find the
intervals). Both timed in this run after one untimed warm-up (compilation is cached on disk).
Last line: JSON with seconds, sweep_seconds, ratio.

Run: ``python bench/continuation.py``
"""

from __future__ import annotations

import json
import time

import numpy as np

from dynamics import get_model
from dynamics.analysis import run_analysis
from dynamics.sweep import run_sweep


def main() -> None:
    model = get_model("dual_axle_9dof")
    ps = model.param_set()
    speeds = np.arange(1.0, 120.0 + 1e-9, 1.0)
    run_analysis(model, ps, speeds, mu=0.8)  # warm-up: compile / load kernels
    t0 = time.perf_counter()
    rep = run_analysis(model, ps, speeds, mu=0.8)
    seconds = time.perf_counter() - t0
    sweep_speeds = np.arange(1.0, 120.0 + 1e-9, 0.5)
    t0 = time.perf_counter()
    sw = run_sweep(model, ps, sweep_speeds, (2.0, 10.0), mu=0.8)
    sweep_seconds = time.perf_counter() - t0
    print(
        f"report: {seconds:.2f} s; folds {[round(v, 2) for v in rep.folds_kmh]} km/h, "
        f"coexistence {rep.coexistence_kmh}"
    )
    print(
        f"sweep:  {sweep_seconds:.2f} s ({sw.cases} cases); protocol coexistence "
        f"{sw.protocol_coexistence_kmh}"
    )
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
            }
        )
    )


if __name__ == "__main__":
    main()
