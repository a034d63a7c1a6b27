"""Continuation results as plain files (CSV and JSON) and restarts from them.

:func:`write_results` writes, for one stability analysis, ``branches.csv`` (one row per cycle
on a branch) and ``special_points.csv`` (one row per labelled point), and the same rows as
``branches.json`` / ``special_points.json`` with what a restart needs besides (the parameter
set, the speed range, straight running's Hopf points, each branch's state scales and each
special cycle's state). Labels follow MatCont: HB (Hopf point of straight running), LPC (fold of
cycles), PD (period doubling), NS (Neimark–Sacker), BP (branch point), plus TIP for a turning
point of a two-parameter fold curve; each point is also named by its label and its number
among the points of that label, in file order (``LPC1``, ``LPC2``, ``HB1``). Units are in the
column names. :func:`read_point` reads a point back and :func:`restart` continues the cycle
branch through it (from a cycle point by pseudo-arclength continuation, from an HB point by
the branch born there).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .continuation import (
    DEFAULT,
    Branch,
    StabilityReport,
    branch_from_hopf,
    continue_cycles,
)
from .continuation.systems import CycleSystem, FoldSystem
from .continuation.track import fold_newton
from .errors import ParameterError, ShimmyError
from .model import Model
from .orbits import PeriodicOrbit
from .params import ParamSet
from .units import KMH

__all__ = [
    "FILES",
    "LABELS",
    "N_MULTIPLIERS",
    "ExportedPoint",
    "ResultFilesError",
    "branch_rows",
    "folds_kmh",
    "polish_fold",
    "read_point",
    "restart",
    "start_row",
    "writable_directory",
    "write_results",
]

#: The files :func:`write_results` writes.
FILES = ("branches.csv", "branches.json", "special_points.csv", "special_points.json")
#: Point labels (MatCont's, and TIP for fold-curve turning points).
LABELS = ("HB", "LPC", "PD", "NS", "BP", "TIP")
#: Floquet multiplier moduli per row: the largest non-trivial ones, by decreasing modulus.
N_MULTIPLIERS = 3
#: Fold polishing: Newton on the fold system to these tolerances (scaled residual, test
#: function), on a shooting mesh POLISH_MESH times finer than the continuation's. The
#: continuation's folds carry the RK4 error of its mesh, which depends on where the shooting
#: starts on the cycle (a few 1e-6 km/h); on the finer mesh (error 8^4 times smaller) a fold
#: found from two starts is the same to about 1e-8 km/h.
POLISH = DEFAULT.with_(fold_residual_tol=1e-11, fold_test_tol=1e-11, fold_newton_max_iter=20)
POLISH_MESH = 8
#: An LPC restarts from the nearest regular point of its branch whose speed is this fraction
#: of the branch's speed span away from every fold (see :func:`restart`).
FOLD_CLEARANCE = 0.1
#: Version of the files' layout (the JSON's ``format``).
FORMAT = "shimmy-continuation-files/1"


class ResultFilesError(ShimmyError, ValueError):
    """Result files that cannot be read or a label they do not have."""


def _f(x: float | None) -> float | None:
    return float(x) if x is not None and math.isfinite(float(x)) else None


def _moduli(pt) -> list[float | None]:
    m = sorted((float(abs(v)) for v in np.asarray(pt.multipliers).ravel()), reverse=True)
    m = m[:N_MULTIPLIERS]
    return m + [None] * (N_MULTIPLIERS - len(m))


def _wheel_columns(model: Model) -> list[str]:
    return [f"{w}_deg" for w in model.wheels]


def _cycle_row(model: Model, pt) -> dict[str, Any]:
    amp = np.asarray(pt.amplitude, dtype=float)
    row: dict[str, Any] = {
        "speed_kmh": float(pt.speed / KMH),
        "period_s": float(pt.period_s),
    }
    row.update({c: float(np.degrees(amp[i])) for i, c in enumerate(_wheel_columns(model))})
    row["stable"] = bool(pt.stable)
    row.update({f"floquet_{k + 1}_abs": v for k, v in enumerate(_moduli(pt))})
    return row


def branch_rows(model: Model, branches: Sequence[Branch]) -> list[dict[str, Any]]:
    """One row per cycle of every branch: branch, point (0-based along the branch), label
    ("" for a regular point), speed_kmh, period_s, amplitude per wheel (deg, max |θ| over the
    cycle), stable, floquet_1_abs.. (largest non-trivial multiplier moduli); and state, a point
    of the cycle (nx,) in SI (the JSON's only)."""
    rows = []
    for b, br in enumerate(branches):
        for i, pt in enumerate(br.points):
            row = {"branch": b, "point": i, "label": pt.kind, **_cycle_row(model, pt)}
            row["state"] = [float(v) for v in pt.x0]
            rows.append(row)
    return rows


def polish_fold(model: Model, ps: ParamSet, pt, scale: np.ndarray):
    """A fold of cycles (a point with x0, period_s, speed m/s) put on the fold system to the
    :data:`POLISH` tolerances on the finer mesh: (speed m/s, period s, x0), or None when
    Newton fails or moves it by more than 0.01 m/s (it would be another fold)."""
    cyc = CycleSystem(model, ps, np.asarray(scale, dtype=float), pt.period_s)
    cyc.shooting.m *= POLISH_MESH
    z = cyc.z_of(pt.x0, pt.period_s, pt.speed)
    if not cyc.reanchor(z):
        return None
    fs = FoldSystem.at(cyc, z, POLISH)
    if fs is None:
        return None
    fs.reanchor(z)
    z_new, _ = fold_newton(fs, z, POLISH, remesh=False)
    if z_new is None or abs(z_new[cyc.nx + 1] - pt.speed) > 0.01:
        return None
    return float(z_new[cyc.nx + 1]), float(z_new[cyc.nx]), cyc.x0(z_new)


def folds_kmh(model: Model, ps: ParamSet, branch: Branch) -> list[float]:
    """The distinct folds (LPC) of a branch, each polished (:func:`polish_fold`), km/h."""
    out: list[float] = []
    for pt in branch.points:
        if pt.kind != "LPC":
            continue
        got = polish_fold(model, ps, pt, branch.scale)
        v = (got[0] if got else pt.speed) / KMH
        if all(abs(v - u) > 1e-4 for u in out):
            out.append(v)
    return sorted(out)


def _special_rows(
    model: Model, ps: ParamSet, rep: StabilityReport, analysis
) -> list[dict[str, Any]]:
    wheels = _wheel_columns(model)
    empty_cycle = {c: 0.0 for c in wheels}
    rows: list[dict[str, Any]] = []
    for h in analysis.hopf_points:
        rows.append(
            {
                "label": "HB",
                "branch": None,
                "point": None,
                "speed_kmh": float(h.speed_kmh),
                "period_s": 1.0 / h.frequency_hz if h.frequency_hz else None,
                **empty_cycle,
                "stable": None,
                **{f"floquet_{k + 1}_abs": None for k in range(N_MULTIPLIERS)},
                "friction": h.friction,
                "refined": bool(h.converged),
                "message": h.message,
                "first_lyapunov": _f(h.first_lyapunov),
            }
        )
    for b, br in enumerate(rep.branches):
        refined = {getattr(sp, "index", -1): sp for sp in br.special}
        for i, pt in enumerate(br.points):
            if pt.kind not in ("LPC", "PD", "NS", "BP"):
                continue
            sp = refined.get(i)
            row = {"label": pt.kind, "branch": b, "point": i, **_cycle_row(model, pt)}
            row["friction"] = "included"
            row["refined"] = bool(getattr(sp, "refined", True))
            row["message"] = getattr(sp, "message", "") or ""
            row["state"] = [float(v) for v in pt.x0]
            got = polish_fold(model, ps, pt, br.scale) if pt.kind == "LPC" else None
            if got is not None:
                v_cont = row["speed_kmh"]
                row["speed_kmh"], row["period_s"] = got[0] / KMH, got[1]
                row["state"] = [float(v) for v in got[2]]
                row["message"] = (
                    f"polished by Newton on the fold system, {POLISH_MESH}x finer mesh "
                    f"(continued: {v_cont!r} km/h)"
                )
            rows.append(row)
    for fc in analysis.fold_curves:
        for t in fc.special_points:
            rows.append(
                {
                    "label": "TIP",
                    "branch": None,
                    "point": None,
                    "speed_kmh": float(t.speed_kmh),
                    "period_s": float(t.period_s),
                    **empty_cycle,
                    "stable": None,
                    **{f"floquet_{k + 1}_abs": None for k in range(N_MULTIPLIERS)},
                    "friction": "included",
                    "refined": bool(t.refined),
                    "message": t.message,
                    fc.param: float(t.value),
                }
            )
    counts: dict[str, int] = {}
    for r in rows:
        counts[r["label"]] = counts.get(r["label"], 0) + 1
        r["id"] = f"{r['label']}{counts[r['label']]}"
    return rows


def _csv(rows: list[dict[str, Any]], columns: list[str]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, columns, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({c: ("" if r.get(c) is None else r.get(c)) for c in columns})
    return buf.getvalue()


def _columns(rows: list[dict[str, Any]], first: list[str]) -> list[str]:
    cols = list(first)
    for r in rows:
        cols += [k for k in r if k not in cols and k != "state"]
    return cols


def writable_directory(directory: str | os.PathLike) -> Path:
    """``directory`` created if missing; raises :class:`ResultFilesError` when it cannot be
    written to."""
    d = Path(directory)
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ResultFilesError(f"cannot create {d}: {exc.strerror}") from None
    if not os.access(d, os.W_OK):
        raise ResultFilesError(f"cannot write to {d}")
    return d


def write_results(
    directory: str | os.PathLike, model: Model, ps: ParamSet, analysis, rep: StabilityReport
) -> list[Path]:
    """Write :data:`FILES` into ``directory`` (created if missing) for the analysis report
    ``analysis`` (:class:`dynamics.analysis.AnalysisReport`) and the continuation report
    ``rep`` it was made from; returns the paths. Each file is written to a temporary name and
    renamed: a failure leaves no half-written file."""
    d = writable_directory(directory)
    meta = {
        "format": FORMAT,
        "model": model.name,
        "parameters": ps.edge_dict(),
        "mu": [ps.values[k] for k in model.adhesion_params],
        "speed_range_kmh": [rep.v_min / KMH, rep.v_max / KMH],
        "hopf_points": [[v / KMH, om] for v, om in rep.equilibrium.hopf],
        "state_names": list(model.state_names),
    }
    brows = branch_rows(model, rep.branches)
    srows = _special_rows(model, ps, rep, analysis)
    head = ["branch", "point", "label"]
    bcols = _columns(brows, head) if brows else head + ["speed_kmh", "period_s"]
    scols = _columns(srows, ["id", "label", "branch", "point", "speed_kmh"])
    branches_json = {
        **meta,
        "columns": bcols,
        "branches": [
            {
                "branch": b,
                "status": br.status,
                "message": br.message,
                "scale": [float(v) for v in br.scale],
            }
            for b, br in enumerate(rep.branches)
        ],
        "rows": brows,
    }
    special_json = {**meta, "columns": scols, "rows": srows}
    texts = {
        "branches.csv": _csv(brows, bcols),
        "branches.json": json.dumps(branches_json, indent=1) + "\n",
        "special_points.csv": _csv(srows, scols),
        "special_points.json": json.dumps(special_json, indent=1) + "\n",
    }
    written = []
    for name, text in texts.items():
        tmp = d / f".{name}.{os.getpid()}.part"
        try:
            tmp.write_text(text)
            os.replace(tmp, d / name)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        written.append(d / name)
    return written


@dataclass(frozen=True)
class ExportedPoint:
    """A special point read back: its row (the JSON's), the exported parameter set (edge
    names), speed range (km/h), Hopf points of straight running ((km/h, rad/s)) and, for a
    cycle, the state scales of its branch and the rows of that branch."""

    id: str
    row: dict[str, Any]
    model: str
    parameters: dict[str, float]
    speed_range_kmh: tuple[float, float]
    hopf_points: list[tuple[float, float]]
    scale: list[float] | None
    branch_rows: tuple[dict[str, Any], ...] = ()


def _load(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text())
    except OSError as exc:
        raise ResultFilesError(f"cannot read {path}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise ResultFilesError(f"{path} is not JSON: {exc}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ResultFilesError(f"{path} is not a shimmy analyze --export file ({FORMAT})")
    return data


def read_point(directory: str | os.PathLike, label: str) -> ExportedPoint:
    """The special point ``label`` (an id such as ``LPC1``, or a bare label such as ``LPC``
    when the files have exactly one) of the files in ``directory``."""
    d = Path(directory)
    sp = _load(d / "special_points.json")
    rows = sp.get("rows", [])
    hit = [r for r in rows if r.get("id") == label]
    if not hit:
        same = [r for r in rows if r.get("label") == label]
        hit = same if len(same) == 1 else []
        if len(same) > 1:
            ids = ", ".join(r["id"] for r in same)
            raise ResultFilesError(f"{label} is ambiguous in {d}: name one of {ids}")
    if not hit:
        ids = ", ".join(r.get("id", "?") for r in rows) or "none"
        raise ResultFilesError(f"no special point {label} in {d} (points: {ids})")
    row = hit[0]
    scale, on_branch = None, ()
    if row.get("branch") is not None:
        br = _load(d / "branches.json")
        scale = br["branches"][row["branch"]]["scale"]
        on_branch = tuple(r for r in br["rows"] if r["branch"] == row["branch"])
    lo, hi = sp["speed_range_kmh"]
    hopf = [(float(v), float(om)) for v, om in sp.get("hopf_points", [])]
    return ExportedPoint(
        row["id"], row, sp["model"], dict(sp["parameters"]), (lo, hi), hopf, scale, on_branch
    )


def start_row(point: ExportedPoint) -> dict[str, Any]:
    """The row a restart from ``point`` starts from: the point itself, or for an LPC the
    regular point of its branch nearest (in points) to it whose speed is at least
    :data:`FOLD_CLEARANCE` of the branch's speed span away from every fold (the LPC itself when
    there is none)."""
    if point.row["label"] != "LPC":
        return point.row
    rows = [r for r in point.branch_rows if r.get("state")]
    if not rows:
        return point.row
    speeds = [r["speed_kmh"] for r in rows]
    folds = [r["speed_kmh"] for r in rows if r.get("label") == "LPC"]
    gap = FOLD_CLEARANCE * (max(speeds) - min(speeds))
    ok = [
        r for r in rows if not r.get("label") and all(abs(r["speed_kmh"] - f) >= gap for f in folds)
    ]
    i = point.row["point"]
    return min(ok, key=lambda r: abs(r["point"] - i)) if ok else point.row


def restart(model: Model, ps: ParamSet, point: ExportedPoint, **tuning: Any) -> Branch:
    """The cycle branch through an exported point, continued over its speed range: from a
    cycle (PD, NS, BP) by pseudo-arclength continuation from its state; from an LPC from the
    nearest regular point of its branch clear of the folds (:data:`FOLD_CLEARANCE`: a branch
    started on or next to a fold passes its start speed only at the fold, so it could not tell
    that it closed); from an HB point by the
    branch born at that Hopf point (with friction as the point had it). tuning: fields of
    :class:`dynamics.continuation.ContinuationSettings`."""
    if point.model != model.name:
        raise ParameterError("from", f"the files are of model {point.model}, not {model.name}")
    row = point.row
    lo, hi = (v * KMH for v in point.speed_range_kmh)
    hopf = [(v * KMH, om) for v, om in point.hopf_points]
    speed = float(row["speed_kmh"]) * KMH
    if row["label"] == "HB":
        if row.get("friction") == "excluded":
            ps = ps.copy(**{name: 0.0 for name in model.friction_params})
        return branch_from_hopf(model, ps, speed, lo, hi, hopf=hopf, **tuning)
    row = start_row(point)
    speed = float(row["speed_kmh"]) * KMH
    state = row.get("state")
    if not state:
        raise ResultFilesError(
            f"{point.id} carries no cycle state: restart from an HB, LPC, PD, NS or BP point"
        )
    x0 = np.asarray(state, dtype=float)
    if x0.shape != (model.nx,):
        raise ResultFilesError(f"{point.id}: state of {x0.size} values, the model has {model.nx}")
    wheels = [row[c] for c in _wheel_columns(model)]
    orbit = PeriodicOrbit(
        speed=speed,
        period_s=float(row["period_s"]),
        x0=x0,
        amplitude=np.zeros(model.ny),
        half_p2p=np.zeros(model.ny),
        multipliers=np.zeros(model.nx - 1, dtype=complex),
        trivial_multiplier=1.0,
        floquet_max_abs=float(row.get("floquet_1_abs") or 0.0),
        stable=bool(row.get("stable")),
        n_unstable=0,
        converged=True,
        status="converged",
        message=f"restart from {point.id}",
        iterations=0,
    )
    scale = np.asarray(point.scale, dtype=float) if point.scale else None
    ref = math.radians(max(wheels)) if wheels else 0.0
    return continue_cycles(
        model, ps, orbit, lo, hi, scale=scale, hopf=hopf, ref_amplitude=ref, **tuning
    )
