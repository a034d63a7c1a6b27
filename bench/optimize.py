"""Benchmark: time per adhesion case of ``optimizer.recommend`` on the default truck.

Runs the full recommendation (linear stage, sampling, refinement, certification, before/after
sweeps, margin-first design, stability reports) for each μ with the default options and reports
wall time and the number of simulated full-model cases per μ. Set SHIMMY_THREADS=2 for the
reference configuration (2 cores). Last line: JSON with seconds_per_mu (mean), the per-μ times,
model_evaluations per μ, the stage seconds and simulated seconds per μ, the load average and
the goal (10 s per μ).

Run: ``python bench/optimize.py [--mu 0.4,0.5,0.6,0.7,0.8] [--seed 0]``
"""

from __future__ import annotations

import argparse
import json
import os
import time

from dynamics import get_model
from dynamics.sweep import run_sweep
from optimizer import recommend

GOAL_SECONDS_PER_MU = 10.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mu", default="0.4,0.5,0.6,0.7,0.8", help="adhesion cases")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    mus = [float(v) for v in args.mu.split(",")]
    model = get_model("dual_axle_9dof")
    ps = model.param_set()
    run_sweep(model, ps, [65.0], (2.0, 10.0), mu=0.8)  # compile + warm-up, not timed
    load = os.getloadavg()
    per_mu, evals, status, stages_all, sim_s, recs = [], [], [], [], [], []
    for mu in mus:
        t0 = time.perf_counter()
        (rec,) = recommend(model, ps, [mu], seed=args.seed)
        dt = time.perf_counter() - t0
        per_mu.append(dt)
        evals.append(rec.model_evaluations)
        status.append(rec.status)
        stages = {k: round(v, 1) for k, v in rec.evaluation_counts["stage_seconds"].items()}
        stages_all.append(stages)
        sim_s.append(rec.evaluation_counts["simulated_seconds"])
        recs.append(rec.recommended)
        print(
            f"mu={mu:.2f}: {dt:6.1f} s, {rec.model_evaluations} cases, {rec.status}, "
            f"recommended {rec.recommended}, stages {stages}"
        )
    out = {
        "seconds_per_mu": sum(per_mu) / len(per_mu),
        "max_seconds_per_mu": max(per_mu),
        "goal_seconds_per_mu": GOAL_SECONDS_PER_MU,
        "per_mu": {f"{m:g}": round(t, 2) for m, t in zip(mus, per_mu)},
        "model_evaluations_per_mu": {f"{m:g}": e for m, e in zip(mus, evals)},
        "model_evaluations": sum(evals),
        "status": {f"{m:g}": s for m, s in zip(mus, status)},
        "recommended": {f"{m:g}": r for m, r in zip(mus, recs)},
        "stage_seconds": {f"{m:g}": st for m, st in zip(mus, stages_all)},
        "simulated_seconds": {f"{m:g}": v for m, v in zip(mus, sim_s)},
        "load_average": [round(v, 2) for v in load],
        "threads": int(os.environ.get("SHIMMY_THREADS", os.cpu_count() or 1)),
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
