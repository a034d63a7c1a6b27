"""Benchmark: the robust recommendation on the dual-axle model, its audits, and the
brute-force check of its distance.

1. ``recommend_robust`` over μ ∈ [0.4, 0.8] (every wheel) × M ∈ [40, 65] N·m, speeds 5-100 km/h,
   default options and 2,048 Sobol audit samples per design (plus the box corners every
   5 km/h): wall time of the recommendation (search, manifold trace, the per-μ design at
   μ = 0.8, before/after reports) and of the two audits, and the share of each stage.
2. Brute force, independent of the tip system and the NLP: for M on a grid, a stability report
   at μ = MU_PROBES (the first with folds) finds the folds of the robust design, their fold
   curve in (v, μ) is continued and its lowest point taken as μ*(M) (the curve's own
   resolution); the distance
   of s = 0 to the polyline (μ*(M), M) in scaled coordinates is compared with the certified
   distance (goal: within 5 %).

Last line: JSON. Run: ``python bench/robust.py`` (about 10-15 minutes on 2 cores), or
``python bench/robust.py --from-json FILE`` for the brute-force check of a stored result of
``shimmy recommend --mu-range 0.4:0.8 --uncertain M=40:65 --json`` (its own timings).
"""

from __future__ import annotations

import json
import math
import sys
import time

import numpy as np

from dynamics import KMH, get_model
from dynamics.continuation import fold_curves, stability_report
from optimizer.robust_recommend import recommend_robust
from optimizer.uncertainty import build_box

MU_RANGE = (0.4, 0.8)
M_RANGE = (40.0, 65.0)
SPEEDS = (5.0, 100.0)
#: Adhesions of the brute-force stability reports, tried in turn until one shows folds.
MU_PROBES = (0.95, 1.05, 0.9, 1.15)
#: Audit fields in the last line.
AUDIT_KEYS = ("samples", "corner_points", "cases", "shimmy", "coexistence", "worst_amplitude_deg")
#: M grid of the brute-force scan (N·m).
M_GRID = np.arange(30.0, 55.0 + 1e-9, 2.5)


def _polyline_distance(P: np.ndarray) -> tuple[float, np.ndarray]:
    """Distance of the origin to a polyline P (k, 2) and the closest point."""
    best, where = math.inf, P[0]
    for a, b in zip(P[:-1], P[1:]):
        d = b - a
        f = float(np.clip(-(a @ d) / max(d @ d, 1e-300), 0.0, 1.0))
        q = a + f * d
        if np.linalg.norm(q) < best:
            best, where = float(np.linalg.norm(q)), q
    return best, where


def brute_force(model, ps_design, box) -> dict:
    """μ*(M) on M_GRID from continued fold curves (lowest point of each curve)."""
    t0 = time.perf_counter()
    rows = []
    for M in M_GRID:
        for mu in MU_PROBES:
            ps_m = model.with_adhesion(ps_design.copy(M=float(M)), mu)
            rep = stability_report(model, ps_m, SPEEDS[0] * KMH, SPEEDS[1] * KMH)
            if rep.folds_kmh:
                break
        if not rep.folds_kmh:
            rows.append({"M": float(M), "mu_star": None, "note": "no folds at the probe"})
            continue
        curves = fold_curves(
            model, ps_m, "mu", SPEEDS[0] * KMH, SPEEDS[1] * KMH, report=rep, q_min=0.1, q_max=1.2
        )
        best = None
        for c in curves:
            inside = (c.speed >= SPEEDS[0] * KMH) & (c.speed <= SPEEDS[1] * KMH)
            if inside.any():
                i = int(np.argmin(np.where(inside, c.value, np.inf)))
                if best is None or c.value[i] < best[0]:
                    best = (float(c.value[i]), float(c.speed_kmh[i]))
        rows.append({"M": float(M), "mu_star": best and best[0], "speed_kmh": best and best[1]})
        print(f"  brute force: M = {M:5.1f} N·m -> mu* = {best}", file=sys.stderr, flush=True)
    pts = np.array([[r["mu_star"], r["M"]] for r in rows if r["mu_star"] is not None])
    s = box.to_scaled(pts) if len(pts) else np.zeros((0, 2))
    dist, where = _polyline_distance(s) if len(s) > 1 else (math.nan, np.zeros(2))
    return {
        "rows": rows,
        "distance": dist,
        "closest_scaled": where.tolist(),
        "closest": box.from_scaled(where).tolist(),
        "seconds": time.perf_counter() - t0,
    }


def main() -> None:
    model = get_model("dual_axle_9dof")
    ps = model.param_set()
    box = build_box(model, ps, MU_RANGE, {"M": M_RANGE})
    t0 = time.perf_counter()
    if len(sys.argv) > 2 and sys.argv[1] == "--from-json":  # brute force of a stored result
        d = json.loads(open(sys.argv[2]).read())
        d = d["recommendations"] if isinstance(d, dict) and "recommendations" in d else d
        d = d[0] if isinstance(d, list) else d
    else:
        d = recommend_robust(model, ps, box, speeds_kmh=SPEEDS).to_dict()
    total = time.perf_counter() - t0 if len(sys.argv) < 3 else d["wall_seconds"]
    rb = d["robust"]
    stages = d["evaluation_counts"]["stage_seconds"]
    audits = stages.get("audit", 0.0) + stages.get("nominal_audit", 0.0)
    print(json.dumps({k: d[k] for k in ("status", "recommended", "message")}, indent=1))
    ps_d = ps.copy(**{k: v for k, v in d["recommended"].items()})
    bf = brute_force(model, ps_d, box)
    l_cert = rb["distance"]
    rel = abs(bf["distance"] - l_cert) / l_cert if l_cert else math.nan
    out = {
        "status": d["status"],
        "recommended": d["recommended"],
        "distance": l_cert,
        "required_distance": rb["required_distance"],
        "closest_critical": rb["closest_critical"],
        "normal": rb["normal"],
        "audit": {k: rb["audit"][k] for k in AUDIT_KEYS},
        "nominal_audit": {k: rb["nominal_audit"][k] for k in ("design", *AUDIT_KEYS)},
        "wall_seconds": total,
        "recommendation_seconds": total - audits,
        "audit_seconds": audits,
        "stage_seconds": stages,
        "stage_share": {k: v / total for k, v in stages.items()},
        "brute_force": bf,
        "brute_force_relative_difference": rel,
        "within_5_percent": bool(rel <= 0.05),
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
