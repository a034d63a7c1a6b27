"""Benchmark: the papers' full sweep with the project's simulator vs a scipy LSODA baseline.

Sweep: 5-100 km/h at 0.5 km/h, excitations 2 and 10 deg, mu = 0.8, default sample truck (382
cases). Baseline: what a user would otherwise write — ``solve_ivp(method="LSODA", rtol=1e-6)``
with the analytic (CasADi) Jacobian, one trajectory at a time — timed on a subset of cases over
exactly the horizon the project's run used for each, then scaled to the same work (simulated
seconds of the whole sweep). Also reports the amplitude error against the baseline.
Last line: JSON with speedup, seconds, baseline_seconds, cases, max_amplitude_error_deg.

Run: ``python bench/sweep.py [--subset 6]``
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time

import numpy as np
from scipy.integrate import solve_ivp

from dynamics import KMH, get_model
from dynamics.sweep import run_sweep


def baseline_case(model, x0, p, t_end, window=3.0, dt=1e-3):
    """LSODA trajectory; amplitude per wheel = max|θ| over the final window on a dt grid."""
    f, jac = model.f, model.jac_x

    def rhs(t, x):
        return np.asarray(f(x, p)).ravel()

    def jacobian(t, x):
        return np.asarray(jac(x, p))

    t_eval = np.arange(round((t_end - window) / dt) + 1, round(t_end / dt) + 1) * dt
    t0 = time.perf_counter()
    sol = solve_ivp(
        rhs, (0.0, t_end), x0, method="LSODA", rtol=1e-6, atol=1e-9, jac=jacobian, t_eval=t_eval
    )
    el = time.perf_counter() - t0
    y = np.array([np.asarray(model.h(sol.y[:, k], p)).ravel() for k in range(sol.y.shape[1])])
    amp = np.degrees(np.max(np.abs(y[:, : len(model.wheels)]), axis=0))
    return el, amp, sol.status


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--subset", type=int, default=6, help="baseline cases (spread over speed)")
    args = ap.parse_args()
    model = get_model("dual_axle_9dof")
    ps = model.param_set()
    speeds = np.round(np.arange(5.0, 100.0 + 1e-9, 0.5), 6)
    excs = (2.0, 10.0)
    run_sweep(model, ps, [65.0], excs, mu=0.8)  # compile + warm-up, not timed
    t0 = time.perf_counter()
    rep = run_sweep(model, ps, speeds, excs, mu=0.8)
    seconds = time.perf_counter() - t0
    pick = np.linspace(0, len(speeds) - 1, args.subset).round().astype(int)
    errs, cost, sim_s = [], 0.0, 0.0
    for i in pick:
        for e, a in enumerate(excs):
            x0 = model.excite(math.radians(a), ps)
            p = model.pvec(model.with_adhesion(ps, 0.8), speeds[i] * KMH)
            t_end = rep.simulated_s[i][e]
            el, amp, status = baseline_case(model, x0, p, t_end)
            cost += el
            sim_s += t_end
            ours = np.array([rep.amplitude_deg[w][i][e] for w in model.wheels], dtype=float)
            errs.append(float(np.max(np.abs(ours - amp))))
            print(
                f"  v={speeds[i]:6.1f} km/h A={a:4.1f} deg T={t_end:5.1f} s "
                f"LSODA {el:6.2f} s  max|dA|={errs[-1]:.2e} deg"
            )
    total_sim = float(np.sum(rep.simulated_s))
    baseline_seconds = cost / sim_s * total_sim
    out = {
        "speedup": baseline_seconds / seconds,
        "seconds": seconds,
        "baseline_seconds": baseline_seconds,
        "baseline_measured_seconds": cost,
        "baseline_cases": int(len(pick) * len(excs)),
        "cases": rep.cases,
        "simulated_seconds": total_sim,
        "max_amplitude_error_deg": max(errs),
        "threads": int(os.environ.get("SHIMMY_THREADS", os.cpu_count() or 1)),
    }
    print(f"sweep: {seconds:.2f} s for {rep.cases} cases; baseline scaled {baseline_seconds:.0f} s")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
