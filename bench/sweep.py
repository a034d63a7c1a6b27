"""Benchmark: the papers' full sweep with the project's simulator vs a scipy LSODA baseline.

Sweep: 5-100 km/h at 0.5 km/h, excitations 2 and 10 deg, mu = 0.8, default sample truck (382
cases). Baseline: what a user would otherwise write — ``solve_ivp(method="LSODA", rtol=1e-6)``
with the analytic (CasADi) Jacobian, one trajectory at a time — timed on a subset of cases over
exactly the horizon the project's run used for each, then scaled to the same work (simulated
seconds of the whole sweep). Also reports the amplitude error against the baseline.

Options measured in the same run (each against the default): cases in SIMD lanes (the ensemble
kernel built with 1, 4 and 8 lanes, one 30 s stage of all 382 cases), early stop of decayed
cases (the sweep without it; its simulated seconds also give ``speedup_full_protocol``, the
LSODA cost of the full protocol horizon over our time), a larger fixed step (2 ms: amplitude
error against 1 ms, the bound an adaptive step would have to respect), and 1 vs 2 threads.

Flop rate: arithmetic operations of the generated kernels (CasADi SX instructions after
hoisting the parameter-only part, each libm call counted as one operation — a lower bound)
times RK4 steps taken, over the sweep's wall time; peak = cores × clock × SIMD doubles × 2
(FMA) × 2 FMA units per core (clock from /proc/cpuinfo, SIMD width from the CPU flags).
Last line: JSON with speedup, seconds, baseline_seconds, cases, max_amplitude_error_deg, the
options and the flop rate.

Run: ``python bench/sweep.py [--subset 6] [--repeat 3]``
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from dynamics import KMH, get_model
from dynamics.cemit import emit_lane_kernel
from dynamics.csim import CLibrary, compile_source, generate_source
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


def _amp(rep, model) -> np.ndarray:
    return np.array([rep.amplitude_deg[w] for w in model.wheels], dtype=float)


def _best(fn, repeat: int):
    """(best wall time, result of the last call)."""
    best, out = math.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def peak_flops(cores: int) -> tuple[float, str]:
    """Peak double-precision flop/s of this machine and how it was estimated."""
    info = open("/proc/cpuinfo").read()
    mhz = [float(ln.split(":")[1]) for ln in info.splitlines() if ln.startswith("cpu MHz")]
    ghz = (max(mhz) if mhz else 2.0e3) / 1e3
    flags = next((ln for ln in info.splitlines() if ln.startswith("flags")), "")
    width = 8 if " avx512f" in flags else 4 if " avx2" in flags else 2
    peak = cores * ghz * 1e9 * width * 2 * 2
    how = f"{cores} cores x {ghz:.2f} GHz x {width} doubles x 2 (FMA) x 2 FMA units"
    return peak, how


def kernel_flops(model) -> dict:
    """Operations per RK4 step of the ensemble kernel (4 right-hand sides, 1 output, update)."""
    x, pf, xdot, y = model.symbols
    kf = emit_lane_kernel(ca.Function("f", [x, pf], [ca.densify(xdot)]), "f", 8)
    kh = emit_lane_kernel(ca.Function("h", [x, pf], [ca.densify(y)]), "h", 8)
    rk4 = 13 * model.nx  # three stage points (2 each) and the update (7) per state
    return {
        "rhs_ops": kf.flops,
        "rhs_libm_calls": kf.calls,
        "output_ops": kh.flops,
        "ops_per_step": 4 * kf.flops + kh.flops + rk4,
    }


def lane_options(model, ps, speeds, excs, repeat: int) -> dict:
    """Seconds of one 30 s stage of all cases with the kernel built for 1, 4 and 8 lanes."""
    from dynamics.simulate import case_grid

    grid = case_grid(
        model, [model.with_adhesion(ps, 0.8)], speeds * KMH, [math.radians(a) for a in excs]
    )
    bounds = np.asarray(model.state_bounds or [1e3] * model.nx, dtype=float)
    out = {}
    for lanes in (1, 4, 8):
        src = generate_source(model, f"{model.name}_bench{lanes}", lanes=lanes)
        path = compile_source(src, f"{model.name}_bench{lanes}")
        lib = CLibrary(path, model.nx, model.np_full, model.ny)
        t, _ = _best(lambda lib=lib: lib.run(grid.x0, grid.p, 1e-3, 30000, 3000, bounds), repeat)
        out[f"lanes_{lanes}_seconds"] = t
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--subset", type=int, default=6, help="baseline cases (spread over speed)")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs of ours: the best of N")
    args = ap.parse_args()
    model = get_model("dual_axle_9dof")
    ps = model.param_set()
    speeds = np.round(np.arange(5.0, 100.0 + 1e-9, 0.5), 6)
    excs = (2.0, 10.0)
    load = os.getloadavg()
    run_sweep(model, ps, [65.0], excs, mu=0.8)  # compile + warm-up, not timed
    seconds, rep = _best(lambda: run_sweep(model, ps, speeds, excs, mu=0.8), args.repeat)
    t_nostop, rep_full = _best(
        lambda: run_sweep(model, ps, speeds, excs, mu=0.8, early_stop=False), args.repeat
    )
    t_1thr, _ = _best(lambda: run_sweep(model, ps, speeds, excs, mu=0.8, nthreads=1), 1)
    t_2ms, rep_2ms = _best(lambda: run_sweep(model, ps, speeds, excs, mu=0.8, dt=2e-3), 1)
    lanes = lane_options(model, ps, speeds, excs, args.repeat)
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
    full_sim = float(np.sum(rep_full.simulated_s))
    baseline_seconds = cost / sim_s * total_sim
    threads = int(os.environ.get("SHIMMY_THREADS", os.cpu_count() or 1))
    fl = kernel_flops(model)
    ops = fl["ops_per_step"] * total_sim / 1e-3
    peak, how = peak_flops(threads)
    same_flags = rep.converged == rep_full.converged and rep.status == rep_full.status
    out = {
        "speedup": baseline_seconds / seconds,
        "speedup_full_protocol": cost / sim_s * full_sim / seconds,
        "seconds": seconds,
        "baseline_seconds": baseline_seconds,
        "baseline_measured_seconds": cost,
        "baseline_cases": int(len(pick) * len(excs)),
        "cases": rep.cases,
        "simulated_seconds": total_sim,
        "max_amplitude_error_deg": max(errs),
        "threads": threads,
        "load_average": [round(v, 2) for v in load],
        "options": {
            **lanes,
            "early_stop_seconds": seconds,
            "no_early_stop_seconds": t_nostop,
            "no_early_stop_simulated_seconds": full_sim,
            "early_stop_max_amplitude_change_deg": float(
                np.nanmax(np.abs(_amp(rep, model) - _amp(rep_full, model)))
            ),
            "early_stop_same_flags_and_statuses": bool(same_flags),
            "one_thread_seconds": t_1thr,
            "dt_2ms_seconds": t_2ms,
            "dt_2ms_max_amplitude_error_deg": float(
                np.nanmax(np.abs(_amp(rep_2ms, model) - _amp(rep_full, model)))
            ),
        },
        "flops": {
            **fl,
            "flop_rate": ops / seconds,
            "peak_flop_rate": peak,
            "fraction_of_peak": ops / seconds / peak,
            "peak_estimate": how,
            "ops_counting": "SX instructions after hoisting; a libm call counts as one",
        },
    }
    print(
        f"sweep: {seconds:.2f} s for {rep.cases} cases ({t_nostop:.2f} s without early stop); "
        f"baseline scaled {baseline_seconds:.0f} s; {ops / seconds / 1e9:.1f} Gop/s of "
        f"{peak / 1e9:.0f} Gflop/s peak"
    )
    print(json.dumps(out))


if __name__ == "__main__":
    main()
