"""A finished job's stored result as plain files (CSV with the unit in every column name that
has one, and JSON): what ``GET /v1/jobs/{id}/export.zip`` zips.

* analysis: ``branches.csv`` (one row per cycle of every branch run: branch, run, point,
  stable, speed_kmh, period_s, ``<wheel>_deg``, floquet_1_abs, the other outputs' amplitudes)
  and ``special_points.csv`` (HB, LPC, PD, NS and TIP points with MatCont's labels, numbered
  per label in file order: HB1, LPC1, ...), the same rows as JSON. The stored report keeps the
  largest Floquet multiplier modulus only and no cycle states, so these files have one
  multiplier column and cannot restart a continuation: ``shimmy analyze --export`` writes the
  full files (:mod:`dynamics.result_files`) with the states and three multipliers;
* sweep: ``amplitudes.csv`` (one row per speed and excitation) and ``coexistence.csv``;
* map: ``map.csv`` (one row per axle and grid point: x, y, max_amplitude_deg,
  amplitude_difference_deg, coexistence);
* recommendation: ``recommendations.csv`` (one row per adhesion case: status, distance,
  before/after metrics and nominal / recommended / change of every design variable);

and for every kind ``result.json``: the request and the stored result (a map's without its
.npz archive, which ``map.csv`` holds).
"""

from __future__ import annotations

import base64
import csv
import io
import json
import zipfile
from collections.abc import Iterable
from typing import Any

import numpy as np

from dynamics import get_model, list_models

__all__ = ["EXPORT_KINDS", "FORMAT", "export_files", "export_zip"]

#: The kinds with result files.
EXPORT_KINDS = ("analysis", "sweep", "map", "recommendation")
#: Version of the files' layout (the JSON files' ``format``).
FORMAT = "shimmy-job-files/1"
_SUFFIXES = {"deg": "_deg", "km/h": "_kmh", "s": "_s", "Hz": "_hz", "1/s": "_per_s"}


def _with_unit(name: str, unit: str | None) -> str:
    """``name`` with its unit: unchanged when the name's suffix says it (caster_deg), else
    ``name [unit]`` (k_t1 [N/m]); dimensionless names unchanged."""
    if not unit or unit in ("-", "1"):
        return name
    suffix = _SUFFIXES.get(unit)
    if suffix and name.endswith(suffix):
        return name
    return f"{name} [{unit}]"


def _edge_units(model_name: str | None) -> dict[str, str]:
    """Edge name -> edge unit of the model's parameters (empty for an unknown model)."""
    if model_name not in list_models():
        return {}
    return {s.edge_name: (s.edge_unit or s.unit or "") for s in get_model(model_name).params}


def _csv(rows: list[dict[str, Any]], columns: Iterable[str] | None = None) -> str:
    cols: list[str] = list(columns or [])
    for r in rows:
        cols += [k for k in r if k not in cols]
    buf = io.StringIO()
    w = csv.DictWriter(buf, cols, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({c: "" if r.get(c) is None else r[c] for c in cols})
    return buf.getvalue()


def _json(obj: Any) -> str:
    return json.dumps(obj, indent=1, allow_nan=False) + "\n"


# --------------------------------------------------------------------------- analysis
def _analysis(result: dict) -> dict[str, str]:
    units = result.get("output_units") or {}
    brows = []
    for run, b in enumerate(result.get("cycle_branches") or []):
        for i, p in enumerate(b.get("points") or []):
            row = {
                "branch": b.get("branch", 0),
                "run": run,
                "point": i,
                "stable": bool(b.get("stable")),
                "speed_kmh": p["speed_kmh"],
                "period_s": p["period_s"],
            }
            row.update({f"{w}_deg": v for w, v in (p.get("amplitude_deg") or {}).items()})
            row["floquet_1_abs"] = p.get("floquet_max_abs")
            for name, v in (p.get("output_amplitude") or {}).items():
                row[_with_unit(f"{name}_amplitude", units.get(name))] = v
            brows.append(row)
    srows: list[dict[str, Any]] = []
    for h in result.get("hopf_points") or []:
        srows.append(
            {
                "label": "HB",
                "speed_kmh": h["speed_kmh"],
                "period_s": 1.0 / h["frequency_hz"] if h.get("frequency_hz") else None,
                "frequency_hz": h.get("frequency_hz"),
                "friction": h.get("friction"),
                "direction": h.get("direction"),
                "first_lyapunov": h.get("first_lyapunov"),
                "refined": h.get("converged"),
                "message": h.get("message"),
            }
        )
    for s in result.get("special_points") or []:
        srows.append(
            {
                "label": s["kind"],
                "speed_kmh": s["speed_kmh"],
                "period_s": s["period_s"],
                "floquet_1_abs": s.get("floquet_max_abs"),
                "refined": s.get("refined"),
                "message": s.get("message"),
            }
        )
    for fc in result.get("fold_curves") or []:
        col = _with_unit(fc["param"], fc.get("unit"))
        for t in fc.get("special_points") or []:
            srows.append(
                {
                    "label": "TIP",
                    "speed_kmh": t["speed_kmh"],
                    "period_s": t["period_s"],
                    "refined": t.get("refined"),
                    "message": t.get("message"),
                    col: t["value"],
                }
            )
    counts: dict[str, int] = {}
    for r in srows:
        counts[r["label"]] = counts.get(r["label"], 0) + 1
        r["id"] = f"{r['label']}{counts[r['label']]}"
    meta = {
        "format": FORMAT,
        "model": result.get("model"),
        "mu": result.get("mu"),
        "parameters": result.get("parameters"),
        "speed_range_kmh": result.get("speed_range_kmh"),
    }
    bcols = ["branch", "run", "point", "stable", "speed_kmh", "period_s"]
    scols = ["id", "label", "speed_kmh", "period_s"]
    return {
        "branches.csv": _csv(brows, bcols),
        "special_points.csv": _csv(srows, scols),
        "branches.json": _json({**meta, "rows": brows}),
        "special_points.json": _json({**meta, "rows": srows}),
    }


# --------------------------------------------------------------------------- sweep
def _sweep(result: dict) -> dict[str, str]:
    amp = result.get("amplitude_deg") or {}
    outputs = result.get("output_amplitudes") or {}
    rows = []
    for i, v in enumerate(result.get("speeds_kmh") or []):
        for j, e in enumerate(result.get("excitations_deg") or []):
            row: dict[str, Any] = {"speed_kmh": v, "excitation_deg": e}
            row.update({f"{w}_deg": a[i][j] for w, a in amp.items()})
            for name, o in outputs.items():
                row[_with_unit(f"{name}_amplitude", o.get("unit"))] = o["values"][i][j]
            row["converged"] = result["converged"][i][j]
            row["status"] = result["status"][i][j]
            rows.append(row)
    co = [
        {"axle": axle, "lo_kmh": lo, "hi_kmh": hi}
        for axle, spans in (result.get("protocol_coexistence_kmh") or {}).items()
        for lo, hi in spans
    ]
    return {
        "amplitudes.csv": _csv(rows, ["speed_kmh", "excitation_deg"]),
        "coexistence.csv": _csv(co, ["axle", "lo_kmh", "hi_kmh"]),
    }


# --------------------------------------------------------------------------- map
def _map(result: dict, units: dict[str, str]) -> dict[str, str]:
    summary = result["summary"]
    with np.load(io.BytesIO(base64.b64decode(result["npz_base64"])), allow_pickle=False) as z:
        arrays = {k: z[k] for k in ("max_amplitude_deg", "amplitude_difference_deg", "coexistence")}
    xn, yn = summary["x"]["name"], summary["y"]["name"]
    xc, yc = _with_unit(xn, units.get(xn)), _with_unit(yn, units.get(yn))
    rows = []
    for a, axle in enumerate(summary["axles"]):
        for iy, y in enumerate(summary["y"]["values"]):
            for ix, x in enumerate(summary["x"]["values"]):
                rows.append(
                    {
                        "axle": axle,
                        xc: x,
                        yc: y,
                        "max_amplitude_deg": float(arrays["max_amplitude_deg"][a, iy, ix]),
                        "amplitude_difference_deg": float(
                            arrays["amplitude_difference_deg"][a, iy, ix]
                        ),
                        "coexistence": bool(arrays["coexistence"][a, iy, ix]),
                    }
                )
    return {"map.csv": _csv(rows)}


# --------------------------------------------------------------------------- recommendation
def _recommendation(result: dict, units: dict[str, str]) -> dict[str, str]:
    rows = []
    for k, r in enumerate(result.get("recommendations") or []):
        row: dict[str, Any] = {
            "case": k,
            "mu": " ".join(f"{m:g}" for m in r.get("mu") or []),
            "status": r.get("status"),
            "distance": r.get("distance"),
        }
        for when in ("before", "after"):
            rep = r.get(when) or {}
            for key in ("max_amplitude_deg", "coexistence_length_kmh", "over_limit_length_kmh"):
                if key in rep:
                    row[f"{when}_{key}"] = rep[key]
        for what in ("nominal", "recommended", "change"):
            for name, v in (r.get(what) or {}).items():
                row[_with_unit(f"{what}_{name}", units.get(name))] = v
        rows.append(row)
    return {"recommendations.csv": _csv(rows, ["case", "mu", "status", "distance"])}


def export_files(kind: str, job_id: str, request: dict, result: dict) -> dict[str, str]:
    """File name -> text of a finished job's result files (module docstring); ValueError for a
    kind without them."""
    units = _edge_units(request.get("model"))
    if kind == "analysis":
        files = _analysis(result)
    elif kind == "sweep":
        files = _sweep(result)
    elif kind == "map":
        files = _map(result, units)
    elif kind == "recommendation":
        files = _recommendation(result, units)
    else:
        raise ValueError(f"{kind} jobs have no result files ({', '.join(EXPORT_KINDS)})")
    stored = {k: v for k, v in result.items() if k != "npz_base64"}
    files["result.json"] = _json(
        {"format": FORMAT, "kind": kind, "job_id": job_id, "request": request, "result": stored}
    )
    return files


def export_zip(kind: str, job_id: str, request: dict, result: dict) -> bytes:
    """The zip archive of :func:`export_files` (deflated, in memory)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, text in export_files(kind, job_id, request, result).items():
            zf.writestr(name, text)
    return buf.getvalue()
