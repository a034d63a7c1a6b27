"""AUTO-07p's side of the benchmark against AUTO (``bench/vs_auto.py``): the closed branch at
one mesh, its NTST refinement and the two-parameter fold curve, each run through the driver in
``bench/auto07p.py`` and summarised as a dict (wall and CPU seconds, steps, folds in km/h).
"""

from __future__ import annotations

from pathlib import Path

try:
    from bench import auto07p as auto
except ImportError:  # run as a script: python bench/vs_auto.py
    import auto07p as auto

__all__ = ["auto_branch", "auto_fold_curve", "max_diff", "refine_ntst"]


def _save(run: auto.AutoRun, wd: Path, tag: str) -> None:
    """Keep a run's files as c.TAG, b.TAG, s.TAG, d.TAG (AUTO's names) for --keep."""
    for kind in ("c", "b", "s", "d"):
        (wd / f"{kind}.{tag}").write_text(getattr(run, kind))


def _lp_speeds(run: auto.AutoRun) -> list[float]:
    return sorted(r.values["PAR(1)"] for r in run.labelled("LP"))


def auto_branch(
    exe: Path, wd: Path, nx: int, ntst: int, v0: float, v_lo: float, v_hi: float, threads: int
) -> tuple[auto.AutoRun, dict]:
    """One AUTO branch run at this NTST and its summary (folds km/h, steps, closed)."""
    run = auto.run_auto(exe, wd, auto.branch_constants(nx, ntst, v0, v_lo, v_hi), threads=threads)
    _save(run, wd, f"ntst{ntst}")
    rows = run.rows if run.ok else []
    closed = bool(rows) and rows[-1].type == "UZ" and len(run.labelled("UZ")) == 2
    return run, {
        "ntst": ntst,
        "ok": run.ok and closed,
        "wall_seconds": run.wall_seconds,
        "cpu_seconds": run.cpu_seconds,
        "steps": len(rows),
        "folds_kmh": _lp_speeds(run) if run.ok else [],
        "end": rows[-1].type if rows else "",
        "message": run.message if not run.ok else ("" if closed else "branch did not close"),
    }


def _fold_failed(wall: float, cpu: float, message: str) -> dict:
    ends: dict[str, list[float]] = {"v_min": [], "v_max": []}
    return {
        "ok": False,
        "wall_seconds": wall,
        "cpu_seconds": cpu,
        "steps": 0,
        "ends": ends,
        "start_fold_kmh": None,
        "fold_kmh": None,
        "message": message,
    }


def auto_fold_curve(
    exe: Path,
    wd: Path,
    nx: int,
    ntst: int,
    branch: auto.AutoRun,
    v_fold: float,
    bounds: tuple[float, float, float, float],
    threads: int,
    param: str = "caster",
) -> dict:
    """AUTO's fold-curve continuation from the branch's LP nearest v_fold (km/h): the start of
    the extended system (AUTO's first ISW=2 run), then the curve both ways from it to the
    bounds (v_min, v_max km/h, q_min, q_max deg; q is ``param``, AUTO's PAR(2)). wall_seconds:
    the three processes summed. fold_kmh: the start after Newton on the extended system
    (AUTO's fold on this mesh)."""
    lps = branch.labelled("LP")
    if not lps:
        return _fold_failed(0.0, 0.0, "no LP on AUTO's branch to start from")
    lp = min(lps, key=lambda r: abs(r.values["PAR(1)"] - v_fold))
    c = auto.fold_constants(nx, ntst, lp.label, 0.5, bounds)
    first = auto.run_auto(exe, wd, c, start=branch.s, threads=threads)
    _save(first, wd, "fold_start")
    total, cpu, steps, msgs = first.wall_seconds, first.cpu_seconds, 0, []
    ends: dict[str, list[float]] = {"v_min": [], "v_max": []}
    eps = first.labelled("EP") if first.ok else []
    if not eps:
        return _fold_failed(total, cpu, f"extended start failed: {first.message}")
    start = eps[-1]
    for ds in (0.5, -0.5):
        c = auto.fold_constants(nx, ntst, start.label, ds, bounds)
        run = auto.run_auto(exe, wd, c, start=first.s, threads=threads)
        _save(run, wd, f"fold{'+' if ds > 0 else '-'}")
        total += run.wall_seconds
        cpu += run.cpu_seconds
        rows = run.rows if run.ok else []
        if not rows:
            msgs.append(f"DS={ds:+}: {run.message or 'no output'}")
            continue
        steps += len(rows)
        last = rows[-1]
        v, q = last.values["PAR(1)"], last.values["PAR(2)"]
        for key, b in (("v_min", bounds[0]), ("v_max", bounds[1])):
            if last.type == "UZ" and abs(v - b) < 1e-6:
                ends[key].append(q)
        msgs.append(
            f"DS={ds:+}: ended {last.type or 'regular'} at v = {v:.4f} km/h, "
            f"{param} = {q:.4f} deg after {len(rows)} points"
        )
    ok = len(msgs) == 2 and all("ended UZ" in m for m in msgs)
    return {
        "ok": ok,
        "wall_seconds": total,
        "cpu_seconds": cpu,
        "steps": steps,
        "ends": ends,
        "start_fold_kmh": lp.values["PAR(1)"],
        "fold_kmh": start.values["PAR(1)"],
        "message": "; ".join(msgs),
    }


def max_diff(a: list[float], b: list[float]) -> float | None:
    """Largest |a_i - b_i| of two fold lists (km/h); None when their counts differ or are 0."""
    if len(a) != len(b) or not a:
        return None
    return float(max(abs(x - y) for x, y in zip(a, b)))


def refine_ntst(exe: Path, wd: Path, nx: int, a) -> tuple[dict, list[dict], dict, dict]:
    """AUTO's branch at every NTST of --ntst (``a``: vs_auto's parsed arguments): (runs by
    NTST, table rows, reference row = the last NTST, chosen row = the smallest NTST from which
    every finer mesh agrees with the reference's folds to --tol-kmh)."""
    runs, table = {}, []
    for n in (int(v) for v in a.ntst.split(",")):
        runs[n], row = auto_branch(exe, wd, nx, n, a.start_kmh, a.v_min_kmh, a.v_max_kmh, a.threads)
        table.append(row)
        print(
            f"AUTO NTST {n:4d}: {row['wall_seconds']:7.2f} s (cpu {row['cpu_seconds']:6.2f} s), "
            f"{row['steps']:4d} steps, folds {[round(v, 6) for v in row['folds_kmh']]} km/h "
            f"{row['message']}"
        )
    ref = table[-1]
    for row in table:
        row["max_fold_diff_vs_ref_kmh"] = max_diff(row["folds_kmh"], ref["folds_kmh"])
    chosen = ref
    for row in reversed(table):
        d = row["max_fold_diff_vs_ref_kmh"]
        if not (row["ok"] and d is not None and d <= a.tol_kmh):
            break
        chosen = row
    return runs, table, ref, chosen
