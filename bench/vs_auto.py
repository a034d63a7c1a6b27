"""Benchmark: shimmy against AUTO-07p on the same problem, in one run.

Problem: the closed branch (isola) of limit cycles of the dual-axle model at μ = 0.8 over
5-100 km/h, stable and unstable cycles through both folds, and one two-parameter fold curve in
(speed, caster) over 5-100 km/h. Both codes start from the same periodic orbit (found by
shimmy's ``find_orbit`` at --start-kmh; AUTO reads it as a ``dat`` file).

AUTO side (``bench/auto_runs.py`` over the driver ``bench/auto07p.py``): installed from
Debian when missing, the equation file generated from the model's CasADi definition (FUNC and
the analytic DFDU/DFDP in AUTO's units: PAR(1) = speed km/h, PAR(2) = caster deg), NCOL 4,
OMP_NUM_THREADS=--threads, each run timed as a process. NTST is refined through --ntst; the
reference is the last (finest) mesh, the chosen NTST the smallest from which every finer mesh
has its folds within --tol-kmh of the reference.
The fold curve is AUTO's LP continuation (ISW=2) from the fold, both ways, at the chosen NTST
(three processes: AUTO's start of the extended system, then one run per direction).

shimmy side: ``continue_cycles`` from the same orbit (the branch alone), ``run_analysis`` (the
full stability report, what ``shimmy analyze`` does) and ``continue_fold`` in (speed, caster)
from the upper fold; each timed as ``wall_seconds`` of the work in this process (after the
warm-up by ``find_orbit`` that loads the compiled kernels) and as a fresh process (interpreter
start, imports and kernel loading included; the report as the ``shimmy analyze`` CLI).
SHIMMY_THREADS defaults to --threads for those processes.

Speed-ups are AUTO's process wall time divided by shimmy's work wall time (> 1: shimmy is
faster); the ratios against shimmy's processes and of CPU seconds (user + system, all threads;
less sensitive to a loaded machine) are in the JSON too. The AUTO build (gcc + gfortran link) is
timed apart and in no ratio. Last line: JSON.

Run: ``python bench/vs_auto.py [--mu 0.8] [--start-kmh 40] [--ntst 10,20,30,50,80,200]``
"""

from __future__ import annotations

import argparse
import json
import math
import os
import pickle
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from dynamics import get_model
from dynamics.analysis import run_analysis
from dynamics.continuation import continue_cycles, continue_fold
from dynamics.orbits import find_orbit
from dynamics.units import DEG, KMH

try:
    from bench import auto07p as auto
    from bench.auto_runs import auto_branch, auto_fold_curve, max_diff, refine_ntst
except ImportError:  # run as a script: python bench/vs_auto.py
    import auto07p as auto
    from auto_runs import auto_branch, auto_fold_curve, max_diff, refine_ntst

__all__ = [
    "main",
    "shimmy_branch",
    "shimmy_fold",
    "shimmy_report",
    "shimmy_task",
]

MODEL = "dual_axle_9dof"
FOLD_PARAM = "caster"


# --------------------------------------------------------------------------- shimmy side
def _setup(mu: float):
    model = get_model(MODEL)
    return model, model.with_adhesion(model.param_set(), mu)


def _timed(fn, *args, **kw):
    """(fn(*args, **kw), wall seconds, CPU seconds of this process and its threads)."""
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn(*args, **kw)
    return out, time.perf_counter() - t0, time.process_time() - c0


def shimmy_branch(model, ps, orbit, v_lo: float, v_hi: float):
    """continue_cycles from the orbit over v_lo..v_hi km/h: (Branch, summary with
    wall_seconds and cpu_seconds of the continuation)."""
    br, wall, cpu = _timed(continue_cycles, model, ps, orbit, v_lo * KMH, v_hi * KMH)
    return br, {
        "wall_seconds": wall,
        "cpu_seconds": cpu,
        "status": str(br.status),
        "closed": bool(br.closed),
        "points": len(br.points),
        "folds_kmh": sorted(s.speed_kmh for s in br.folds),
        "message": br.message,
    }


def shimmy_fold(model, ps, fold, scale, v_lo: float, v_hi: float) -> dict:
    """continue_fold in (speed, caster) from one fold (SpecialPoint) over v_lo..v_hi km/h."""
    fc, wall, cpu = _timed(
        continue_fold, model, ps, fold, FOLD_PARAM, v_lo * KMH, v_hi * KMH, scale=scale
    )
    return {
        "wall_seconds": wall,
        "cpu_seconds": cpu,
        "status": str(fc.status),
        "points": int(fc.speed.size),
        "start_fold_kmh": fold.speed_kmh,
        "ends": _curve_ends(fc.speed_kmh, fc.value / DEG, v_lo, v_hi),
        "message": fc.message,
    }


def shimmy_report(model, ps, mu: float, v_lo: float, v_hi: float) -> dict:
    """run_analysis (the full stability report) over v_lo..v_hi km/h in 1 km/h steps."""
    speeds = np.arange(v_lo, v_hi + 1e-9, 1.0)
    rep, wall, cpu = _timed(run_analysis, model, ps, speeds, mu=mu)
    return {"wall_seconds": wall, "cpu_seconds": cpu, "folds_kmh": rep.folds_kmh}


def shimmy_task(task: str, start: Path, v_lo: float, v_hi: float, model, ps) -> dict:
    """Child-process entry: "branch" from the pickled start orbit, or "fold" from the pickled
    (fold, scale) that the parent's branch found."""
    with open(start, "rb") as fh:
        obj = pickle.load(fh)
    if task == "branch":
        return shimmy_branch(model, ps, obj, v_lo, v_hi)[1]
    return shimmy_fold(model, ps, *obj, v_lo, v_hi)


def _curve_ends(v_kmh, q_deg, v_lo: float, v_hi: float) -> dict[str, list[float]]:
    """Parameter values (deg) where a fold curve meets the speed bounds, by bound."""
    ends: dict[str, list[float]] = {"v_min": [], "v_max": []}
    for v, q in zip(np.asarray(v_kmh, float), np.asarray(q_deg, float)):
        for key, b in (("v_min", v_lo), ("v_max", v_hi)):
            if abs(v - b) < 1e-6:
                ends[key].append(float(q))
    return ends


def _process(cmd: list[str], threads: int) -> tuple[auto.ProcessTiming, dict]:
    """Run cmd with SHIMMY_THREADS=threads (unless set): its timing and the JSON object of its
    last stdout line (or a status/message of the failure)."""
    env = dict(os.environ, MPLBACKEND="Agg")
    env.setdefault("SHIMMY_THREADS", str(threads))
    pt = auto.timed_process(cmd, env=env)
    lines = pt.output.strip().splitlines()
    try:
        return pt, json.loads(lines[-1])
    except (IndexError, json.JSONDecodeError):
        return pt, {"status": 2, "message": f"exit {pt.returncode}: {pt.output.strip()[-400:]}"}


def _end_diff(a: dict, b: dict) -> float | None:
    d = [abs(x - y) for k in ("v_min", "v_max") for x, y in zip(sorted(a[k]), sorted(b[k]))]
    n = sum(len(a[k]) for k in a)
    return float(max(d)) if d and len(d) == n == sum(len(b[k]) for k in b) else None


def _ratio(num: float | None, den: float | None) -> float | None:
    return float(num / den) if num and den else None


# --------------------------------------------------------------------------- main
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mu", type=float, default=0.8)
    ap.add_argument("--start-kmh", type=float, default=40.0, help="speed of the start orbit")
    ap.add_argument("--v-min-kmh", type=float, default=5.0)
    ap.add_argument("--v-max-kmh", type=float, default=100.0)
    ap.add_argument("--ntst", default="10,20,30,50,80,200", help="AUTO meshes; last = ref")
    ap.add_argument("--tol-kmh", type=float, default=1e-3, help="fold accuracy to reach")
    ap.add_argument("--threads", type=int, default=2, help="OMP_NUM_THREADS of AUTO")
    ap.add_argument("--repeat", type=int, default=1, help="timed runs: the best of N")
    ap.add_argument("--keep", metavar="DIR", help="keep AUTO's files in DIR")
    ap.add_argument("--no-install", action="store_true", help="do not apt-get AUTO-07p")
    ap.add_argument("--shimmy-task", choices=("branch", "fold"), help=argparse.SUPPRESS)
    ap.add_argument("--start", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    model, ps = _setup(a.mu)
    v_lo, v_hi = a.v_min_kmh, a.v_max_kmh

    if a.shimmy_task:  # child process: one piece of shimmy work, JSON on stdout
        print(json.dumps(shimmy_task(a.shimmy_task, Path(a.start), v_lo, v_hi, model, ps)))
        return 0

    try:
        inst = auto.ensure_auto(install=not a.no_install)
    except auto.AutoUnavailable as e:
        print(f"AUTO-07p unavailable: {e.reason}")
        print(json.dumps({"status": "auto_unavailable", "message": e.reason}))
        return 1
    wd = Path(a.keep) if a.keep else Path(tempfile.mkdtemp(prefix="shimmy-vs-auto-"))
    wd.mkdir(parents=True, exist_ok=True)
    try:
        return _benchmark(a, inst, wd, model, ps)
    except auto.AutoUnavailable as e:  # the equation file did not compile or link
        print(json.dumps({"status": "auto_build_failed", "message": e.reason}))
        return 1
    finally:
        if not a.keep:
            shutil.rmtree(wd, ignore_errors=True)


def _shimmy_processes(a, wd: Path) -> dict[str, auto.ProcessTiming]:
    """The shimmy work as fresh processes: the branch and the fold curve from the pickled
    starts, and the full report as ``shimmy analyze`` (the CLI)."""
    me = [sys.executable, str(Path(__file__).resolve()), "--mu", str(a.mu)]
    me += ["--v-min-kmh", str(a.v_min_kmh), "--v-max-kmh", str(a.v_max_kmh)]
    cli = shutil.which("shimmy") or str(Path(sys.executable).parent / "shimmy")
    speeds = f"{a.v_min_kmh:g}:{a.v_max_kmh:g}:1"
    cmds = {
        "branch": [*me, "--shimmy-task", "branch", "--start", str(wd / "orbit.pkl")],
        "fold": [*me, "--shimmy-task", "fold", "--start", str(wd / "fold.pkl")],
        "report": [cli, "analyze", "--mu", str(a.mu), "--speeds", speeds, "--json"],
    }
    out = {}
    for k, cmd in cmds.items():
        runs = [_process(cmd, a.threads)[0] for _ in range(max(1, a.repeat))]
        out[k] = min(runs, key=lambda r: r.wall_seconds)
    return out


def _benchmark(a, inst, wd: Path, model, ps) -> int:
    load0 = os.getloadavg()
    v_lo, v_hi = a.v_min_kmh, a.v_max_kmh
    orbit = find_orbit(model, ps, a.start_kmh * KMH)  # also the warm-up of the kernels
    if not orbit.converged:
        print(json.dumps({"status": "no_start_orbit", "message": orbit.message}))
        return 1
    with open(wd / "orbit.pkl", "wb") as fh:
        pickle.dump(orbit, fh)
    print(
        f"start orbit at {a.start_kmh:g} km/h: period {orbit.period_s:.6f} s, "
        f"max|theta3| {math.degrees(orbit.amplitude[2]):.3f} deg, stable {orbit.stable}"
    )

    # AUTO: equation file, build, start data, NTST refinement of the closed branch
    t0 = time.perf_counter()
    exe = auto.build_equations(
        inst, wd, "shimmy", auto.equation_source(model, ps, a.start_kmh, FOLD_PARAM)
    )
    build_s = time.perf_counter() - t0
    auto.write_dat(wd / "start.dat", *auto.orbit_samples(model, ps, *_orbit_args(orbit)))
    runs, table, ref, chosen = refine_ntst(exe, wd, model.nx, a)
    n_ch = chosen["ntst"]
    au_branch = _best(
        a.repeat,
        chosen,
        lambda: auto_branch(exe, wd, model.nx, n_ch, a.start_kmh, v_lo, v_hi, a.threads)[1],
    )

    # shimmy in this process (kernels loaded by find_orbit above)
    br, sh_branch = shimmy_branch(model, ps, orbit, v_lo, v_hi)
    if not br.folds:
        print(json.dumps({"status": "no_fold", "message": br.message}))
        return 1
    fold = max(br.folds, key=lambda s: s.speed)  # the upper fold; its curve passes both
    with open(wd / "fold.pkl", "wb") as fh:
        pickle.dump((fold, br.scale), fh)
    sh_branch = _best(a.repeat, sh_branch, lambda: shimmy_branch(model, ps, orbit, v_lo, v_hi)[1])
    sh_fold = _best(a.repeat, None, lambda: shimmy_fold(model, ps, fold, br.scale, v_lo, v_hi))
    sh_report = _best(a.repeat, None, lambda: shimmy_report(model, ps, a.mu, v_lo, v_hi))

    # AUTO fold curve at the chosen mesh, from the same fold as shimmy's
    spec = model.params[model.index(FOLD_PARAM)]
    bounds = (v_lo, v_hi, spec.to_edge(spec.lo), spec.to_edge(spec.hi))
    au_fold = _best(
        a.repeat,
        None,
        lambda: auto_fold_curve(
            exe,
            wd,
            model.nx,
            n_ch,
            runs[n_ch],
            sh_fold["start_fold_kmh"],
            bounds,
            a.threads,
            FOLD_PARAM,
        ),
    )
    print(f"AUTO fold curve (NTST {n_ch}): {au_fold['wall_seconds']:.2f} s; {au_fold['message']}")
    proc = _shimmy_processes(a, wd)

    folds_sh = sh_branch["folds_kmh"]
    out = {
        "model": MODEL,
        "mu": a.mu,
        "start_kmh": a.start_kmh,
        "threads": a.threads,
        "auto_package": f"{auto.AUTO_PACKAGE} ({inst.auto_dir})",
        "auto_build_seconds": build_s,
        "auto_ntst_table": table,
        "auto_ntst_chosen": n_ch,
        "auto_ntst_reference": ref["ntst"],
        "tol_kmh": a.tol_kmh,
        "folds_auto_kmh": chosen["folds_kmh"],
        "folds_auto_reference_kmh": ref["folds_kmh"],
        "folds_shimmy_kmh": folds_sh,
        "fold_diff_shimmy_vs_auto_reference_kmh": _diffs(folds_sh, ref["folds_kmh"]),
        "fold_diff_shimmy_vs_auto_chosen_kmh": _diffs(folds_sh, chosen["folds_kmh"]),
        "folds_agree_to_tol": _agree(folds_sh, ref["folds_kmh"], a.tol_kmh),
        "auto_fold_extended_kmh": au_fold["fold_kmh"],
        "repeat": a.repeat,
        "auto_branch_seconds": au_branch["wall_seconds"],
        "auto_branch_cpu_seconds": au_branch["cpu_seconds"],
        "auto_branch_seconds_all": au_branch["wall_seconds_all"],
        "auto_branch_steps": chosen["steps"],
        "shimmy_branch_seconds": sh_branch["wall_seconds"],
        "shimmy_branch_cpu_seconds": sh_branch["cpu_seconds"],
        "shimmy_branch_seconds_all": sh_branch["wall_seconds_all"],
        "shimmy_branch_points": sh_branch["points"],
        "shimmy_branch_process_seconds": proc["branch"].wall_seconds,
        "shimmy_report_seconds": sh_report["wall_seconds"],
        "shimmy_report_process_seconds": proc["report"].wall_seconds,
        "auto_fold_curve_seconds": au_fold["wall_seconds"],
        "auto_fold_curve_cpu_seconds": au_fold["cpu_seconds"],
        "auto_fold_curve_seconds_all": au_fold["wall_seconds_all"],
        "auto_fold_curve_steps": au_fold["steps"],
        "auto_fold_curve_ends_deg": au_fold["ends"],
        "shimmy_fold_curve_seconds": sh_fold["wall_seconds"],
        "shimmy_fold_curve_cpu_seconds": sh_fold["cpu_seconds"],
        "shimmy_fold_curve_seconds_all": sh_fold["wall_seconds_all"],
        "shimmy_fold_curve_points": sh_fold["points"],
        "shimmy_fold_curve_process_seconds": proc["fold"].wall_seconds,
        "shimmy_fold_curve_ends_deg": sh_fold["ends"],
        "fold_curve_end_diff_deg": _end_diff(sh_fold["ends"], au_fold["ends"]),
        "speedup_vs_auto_branch": _ratio(au_branch["wall_seconds"], sh_branch["wall_seconds"]),
        "speedup_vs_auto_branch_report": _ratio(
            au_branch["wall_seconds"], sh_report["wall_seconds"]
        ),
        "speedup_vs_auto_branch_process": _ratio(
            au_branch["wall_seconds"], proc["branch"].wall_seconds
        ),
        "speedup_vs_auto_branch_cpu": _ratio(au_branch["cpu_seconds"], sh_branch["cpu_seconds"]),
        "speedup_vs_auto_fold_curve": _ratio(au_fold["wall_seconds"], sh_fold["wall_seconds"]),
        "speedup_vs_auto_fold_curve_process": _ratio(
            au_fold["wall_seconds"], proc["fold"].wall_seconds
        ),
        "speedup_vs_auto_fold_curve_cpu": _ratio(au_fold["cpu_seconds"], sh_fold["cpu_seconds"]),
        "load_average_start": [round(v, 2) for v in load0],
        "load_average_end": [round(v, 2) for v in os.getloadavg()],
        "status": "ok" if ref["ok"] and au_fold["ok"] and br.closed else "partial",
    }
    _print_summary(out)
    print(json.dumps(out))
    return 0


def _best(n: int, first: dict | None, run) -> dict:
    """The best of n timings: ``first`` (an already timed result, or None) and further calls of
    run() up to n in all; the result of the first with the smallest wall and CPU seconds and
    the list of all wall times."""
    outs = [first] if first is not None else []
    outs += [run() for _ in range(max(1, n) - len(outs))]
    best = dict(outs[0])
    best["wall_seconds"] = min(o["wall_seconds"] for o in outs)
    best["cpu_seconds"] = min(o["cpu_seconds"] for o in outs)
    best["wall_seconds_all"] = [o["wall_seconds"] for o in outs]
    return best


def _orbit_args(orbit) -> tuple[float, np.ndarray, float]:
    return orbit.speed, orbit.x0, orbit.period_s


def _agree(a: list[float], b: list[float], tol: float) -> bool:
    d = max_diff(a, b)
    return d is not None and d <= tol


def _diffs(a: list[float], b: list[float]) -> list[float]:
    """a - b elementwise (km/h), empty when the fold counts differ."""
    return [float(x - y) for x, y in zip(a, b)] if len(a) == len(b) else []


def _r6(xs: list[float]) -> list[float]:
    return [round(v, 6) for v in xs]


def _print_summary(o: dict) -> None:
    r6 = _r6
    print(
        f"folds: shimmy {r6(o['folds_shimmy_kmh'])} km/h; AUTO NTST {o['auto_ntst_reference']} "
        f"{r6(o['folds_auto_reference_kmh'])}; AUTO NTST {o['auto_ntst_chosen']} (chosen) "
        f"{r6(o['folds_auto_kmh'])}"
    )
    print(
        f"branch: AUTO {o['auto_branch_seconds']:.2f} s vs shimmy {o['shimmy_branch_seconds']:.2f}"
        f" s (process {o['shimmy_branch_process_seconds']:.2f} s; full report "
        f"{o['shimmy_report_seconds']:.2f} s, process {o['shimmy_report_process_seconds']:.2f} s)"
    )
    print(
        f"fold curve: AUTO {o['auto_fold_curve_seconds']:.2f} s vs shimmy "
        f"{o['shimmy_fold_curve_seconds']:.2f} s (process "
        f"{o['shimmy_fold_curve_process_seconds']:.2f} s); ends AUTO "
        f"{o['auto_fold_curve_ends_deg']} shimmy {o['shimmy_fold_curve_ends_deg']} deg"
    )


if __name__ == "__main__":
    raise SystemExit(main())
