"""Benchmark of the calibration: recovery, coverage, multistart, speed.

1. **One-parameter fit** (the shipped example: M = 60 N·m, six speeds × two wheels, 1 % noise):
   ``calibrate(fit=["M"])`` with the defaults (20 Sobol starts, profiles), wall time (goal ≤ 30 s).
2. **Coverage**: ``--replicates`` (50) noisy replicates of the same design (new noise each); per
   replicate the profile 95 % interval covers the truth or not (goal share ≥ 0.90), and the
   multistart "found the best optimum" when its χ² is within 1e-3·max(1, χ²) of a least-squares
   run started at the truth (goal share ≥ 0.95). The replicates share the warm-start store
   (solutions of the model at earlier θ, which do not depend on the data).
3. **Two-parameter fit** (M and c_l2, six speeds × two wheels): recovery, and the wall time
   of its profiles (goal ≤ 180 s).

Last line: JSON with every figure. Run: ``python bench/calibrate.py [--replicates 50]``.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from dynamics import KMH, get_model
from dynamics.orbits import find_orbit
from optimizer.calibration import CalibrationSettings, calibrate, parse_csv, parse_rows, prepare
from optimizer.calibration.residuals import Problem
from optimizer.calibration.solver import least_squares_run

ROOT = Path(__file__).resolve().parents[1]
SPEEDS = (25, 30, 35, 40, 45, 50)
WHEELS = ("theta1", "theta3")


def truth_values(model, truth: dict) -> list[tuple[float, str, float]]:
    ps = model.param_set(truth)
    out = []
    for v in SPEEDS:
        orb = find_orbit(model, ps, v * KMH, excitation_rad=math.radians(10.0), t_settle=60.0)
        for w in WHEELS:
            out.append((v, w, math.degrees(orb.amplitude_of(w))))
    return out


def rows_of(values, rng, rel=0.01):
    return [
        dict(
            quantity="amplitude_deg",
            speed_kmh=v,
            excitation_deg=10.0,
            wheel=w,
            value=a + rel * a * rng.standard_normal(),
            sigma=rel * a,
        )
        for v, w, a in values
    ]


def from_truth(model, ps, data, fit, truth, settings, store) -> float:
    """χ² of a least-squares run started at the truth (the reference optimum)."""
    ps2, space = prepare(model, ps, fit)
    prob = Problem(model, ps2, data, space, settings, warm_store=store)
    th0 = space.to_scaled(np.array([truth[n] for n in space.names]))
    res = least_squares_run(
        prob.residuals, prob.jacobian, th0, space.scaled_lo, space.scaled_hi, settings
    )
    return prob.evaluate(res.x).chi2


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--replicates", type=int, default=50)
    ap.add_argument("--seed", type=int, default=100)
    args = ap.parse_args()
    model = get_model("dual_axle_9dof")
    ps = model.param_set()
    out: dict = {}

    # 1. one-parameter fit, defaults
    data = parse_csv((ROOT / "examples/calibration/synthetic_M.csv").read_text(), model)
    t0, c0 = time.perf_counter(), time.process_time()
    res = calibrate(model, ps, data, ["M"]).to_dict()
    m = res["parameters"]["M"]
    out["one_parameter"] = {
        "wall_seconds": round(time.perf_counter() - t0, 2),
        "cpu_seconds": round(time.process_time() - c0, 2),
        "goal_seconds": 30.0,
        "M": m["value"],
        "M_error_pct": round(100 * abs(m["value"] - 60.0) / 60.0, 3),
        "ci95": m["ci95"],
        "ci95_profile": m["ci95_profile"],
        "starts": res["multistart"]["starts"],
        "best_share": res["multistart"]["best_share"],
        "evaluations": res["evaluations"],
    }
    print("one-parameter fit:", json.dumps(out["one_parameter"]), flush=True)

    # 2. coverage and multistart over replicates
    values = truth_values(model, {"M": 60.0})
    rng = np.random.default_rng(args.seed)
    store: dict = {}
    s = CalibrationSettings()
    covered, found, errors, times, shares = [], [], [], [], []
    for i in range(args.replicates):
        d = parse_rows(rows_of(values, rng), model)
        t0 = time.perf_counter()
        r = calibrate(model, ps, d, ["M"], settings=s, warm_store=store).to_dict()
        times.append(time.perf_counter() - t0)
        p = r["parameters"]["M"]
        ci = p["ci95_profile"] or [None, None]
        covered.append(ci[0] is not None and ci[1] is not None and ci[0] <= 60.0 <= ci[1])
        ref = from_truth(model, ps, d, ["M"], {"M": 60.0}, s, store)
        found.append(r["chi2"] <= ref + s.best_share_rtol * max(1.0, ref))
        errors.append(abs(p["value"] - 60.0) / 60.0)
        shares.append(r["multistart"]["best_share"])
        print(
            f"replicate {i + 1}: M {p['value']:.3f}, profile {ci}, covered {covered[-1]}, "
            f"best found {found[-1]}, share {shares[-1]:.2f}, {times[-1]:.1f} s",
            flush=True,
        )
    out["coverage"] = {
        "replicates": args.replicates,
        "profile_coverage_share": float(np.mean(covered)),
        "goal_coverage": 0.90,
        "multistart_found_best_share": float(np.mean(found)),
        "goal_found_best": 0.95,
        "mean_best_share": float(np.mean(shares)),
        "within_2pct_share": float(np.mean(np.array(errors) < 0.02)),
        "median_error_pct": float(100 * np.median(errors)),
        "mean_wall_seconds": float(np.mean(times)),
    }
    print("coverage:", json.dumps(out["coverage"]), flush=True)

    # 3. two-parameter fit and the time of its profiles
    truth2 = {"M": 60.0, "c_l2": 120.0}
    d2 = parse_rows(rows_of(truth_values(model, truth2), np.random.default_rng(7)), model)
    t0 = time.perf_counter()
    fit_only = calibrate(model, ps, d2, ["M", "c_l2"], settings=s.with_(profiles=False))
    t_fit = time.perf_counter() - t0
    t0 = time.perf_counter()
    both = calibrate(model, ps, d2, ["M", "c_l2"], settings=s).to_dict()
    t_all = time.perf_counter() - t0
    out["two_parameter"] = {
        "fit_wall_seconds": round(t_fit, 2),
        "fit_and_profiles_wall_seconds": round(t_all, 2),
        "profiles_wall_seconds": round(t_all - t_fit, 2),
        "goal_profiles_seconds": 180.0,
        "values": {k: p["value"] for k, p in both["parameters"].items()},
        "errors_pct": {
            k: round(100 * abs(p["value"] - truth2[k]) / truth2[k], 3)
            for k, p in both["parameters"].items()
        },
        "ci95_profile": {k: p["ci95_profile"] for k, p in both["parameters"].items()},
        "covered": {
            k: bool(p["ci95_profile"] and p["ci95_profile"][0] <= truth2[k] <= p["ci95_profile"][1])
            for k, p in both["parameters"].items()
        },
        "correlation": both["correlation"]["matrix"][0][1],
        "best_share": both["multistart"]["best_share"],
        "fit_only_chi2": fit_only.chi2,
    }
    print("two-parameter:", json.dumps(out["two_parameter"]), flush=True)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
