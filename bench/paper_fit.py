"""The paper fit (issue 18): calibrate the dual-axle model to the paper's published tables.

Data: ``examples/calibration/paper_tables.csv`` (the project's copy, source in its header).
Fit: M (N·m) by the derivative-free path (protocol rows are piecewise constant), protocol grids
of ``--speed-step`` km/h and ``--caster-step`` deg during the fit; then the side-by-side table on
the paper's own grid (0.5 km/h, 0.02°): each row's paper value, the spec-default model and the
fitted model, and whether the fitted model is within the paper's resolution. Bounds of M: 30 to
100 N·m (the spec's hand calibration 52.5 lies inside; below 30 the friction no longer overdamps
the linearisation at low speed, above 100 shimmy vanishes at μ = 0.8).

Last line: JSON. Run: ``python bench/paper_fit.py [--starts 6] [--speed-step 2]``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from dynamics import get_model
from optimizer.calibration import CalibrationSettings, calibrate, parse_csv
from optimizer.calibration.residuals import Problem
from optimizer.calibration.space import build_fit_space

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "examples/calibration/paper_tables.csv"


def side_by_side(model, data, values: dict[str, dict[str, float]], settings) -> list[dict]:
    """Every row evaluated at each named parameter set on the paper's grid."""
    table = [r.to_dict() | {"paper": r.value} for r in data.rows]
    for label, overrides in values.items():
        ps = model.param_set(overrides)
        space = build_fit_space(model, ps, ["M"])
        prob = Problem(model, ps, data, space, settings)
        ev = prob.evaluate(space.theta_start)
        for row, v, t in zip(data.rows, ev.values, table):
            t[label] = v.model
            res = 0.02 if row.quantity == "caster_edge_deg" else 0.5
            if row.quantity in ("protocol_edge_kmh", "caster_edge_deg", "no_coexistence"):
                t[f"{label}_within_resolution"] = (
                    v.model is not None and abs(v.model - row.value) <= res + 1e-9
                )
            t[f"{label}_reason"] = v.reason
    return table


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--starts", type=int, default=6)
    ap.add_argument("--speed-step", type=float, default=2.0)
    ap.add_argument("--caster-step", type=float, default=0.1)
    args = ap.parse_args()
    model = get_model("dual_axle_9dof")
    data = parse_csv(DATA.read_text(), model, source=str(DATA.relative_to(ROOT)))
    t0 = time.perf_counter()
    s = CalibrationSettings(
        n_starts=args.starts,
        protocol_speed_step_kmh=args.speed_step,
        protocol_caster_step_deg=args.caster_step,
    )
    res = calibrate(model, model.param_set(), data, ["M"], {"M": (30.0, 100.0)}, settings=s)
    t_fit = time.perf_counter() - t0
    d = res.to_dict()
    m = d["parameters"]["M"]
    print(
        f"fit: M = {m['value']:.3f} N·m, profile {m['ci95_profile']}, chi2 {d['chi2']:.1f}, "
        f"{t_fit:.0f} s",
        flush=True,
    )
    fine = s.with_(protocol_speed_step_kmh=0.5, protocol_caster_step_deg=0.02)
    table = side_by_side(model, data, {"default": {}, "fitted": {"M": m["value"]}}, fine)
    for t in table:
        print(
            f"{t['row']:>3} {t['quantity']:<18} mu {'/'.join(f'{x:g}' for x in t['mu'])} "
            f"{t['axle'] or '':<6} {t['edge'] or '':<3} paper {t['paper']:<7g} "
            f"default {t['default']!s:<8} fitted {t['fitted']!s:<8} "
            f"{'ok' if t.get('fitted_within_resolution') else ''}",
            flush=True,
        )
    out = {
        "M": m,
        "chi2": d["chi2"],
        "dof": d["dof"],
        "p_value": d["p_value"],
        "fit_wall_seconds": round(t_fit, 1),
        "total_wall_seconds": round(time.perf_counter() - t0, 1),
        "goal_seconds": 1800,
        "rows_within_resolution_fitted": sum(
            bool(t.get("fitted_within_resolution")) for t in table
        ),
        "rows_within_resolution_default": sum(
            bool(t.get("default_within_resolution")) for t in table
        ),
        "table": table,
    }
    print(json.dumps(out, default=str))


if __name__ == "__main__":
    main()
