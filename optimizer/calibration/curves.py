"""Model curves at the fitted parameters for the plots: amplitude (and period) across speed.

Per condition and excitation of the data's amplitude / period / frequency rows: the sweep
protocol on ``curve_points`` speeds spanning the rows' speeds (± 10 %), one compiled ensemble
per condition; periods by shooting from the settled runs. Fold rows add the model's fold speeds
per condition. Edge units (km/h, deg, s).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from dynamics.orbits import seed_from_simulation, shoot
from dynamics.simulate import steady_state
from dynamics.units import KMH

from .residuals import Evaluation, Problem
from .result import ModelCurve
from .rows import OrbitRows

__all__ = ["model_curves"]


def _grid(speeds: list[float], n: int) -> np.ndarray:
    lo, hi = min(speeds), max(speeds)
    pad = 0.1 * max(hi - lo, 0.2 * hi)
    return np.linspace(max(0.5, lo - pad), hi + pad, n)


def model_curves(problem: Problem, theta: np.ndarray, ev: Evaluation) -> list[ModelCurve]:
    """Curves (list of plain dicts, module docstring) at θ; ``ev`` is the evaluation at θ."""
    model, s = problem.model, problem.settings
    ctx = problem.context(theta)
    groups: dict[tuple, dict[str, Any]] = {}
    for row in problem.data.rows:
        if row.quantity not in OrbitRows.QUANTITIES:
            continue
        cond = problem.condition(row)
        g = groups.setdefault(
            (cond.key, row.excitation_deg),
            {"cond": cond, "exc": row.excitation_deg, "speeds": [], "wheels": set(), "T": False},
        )
        g["speeds"].append(row.speed_kmh)
        if row.quantity == "amplitude_deg":
            g["wheels"].add(row.wheel)
        else:
            g["T"] = True
    out: list[dict[str, Any]] = []
    for g in groups.values():
        ps = ctx.ps_of(g["cond"])
        v = _grid(g["speeds"], s.curve_points)
        x0 = np.repeat(model.excite(math.radians(g["exc"]), ps)[None, :], len(v), axis=0)
        P = np.array([model.pvec(ps, vv * KMH) for vv in v])
        ss = steady_state(model, x0, P, t_min=s.settle_min_s, t_max=s.settle_max_s)
        label = g["cond"].label(model)
        for w in sorted(g["wheels"]):
            j = model.wheels.index(w)
            amp = np.where(ss.failed, np.nan, np.degrees(ss.amplitude[:, j]))
            out.append(
                ModelCurve(
                    kind="amplitude_deg",
                    condition=label,
                    excitation_deg=g["exc"],
                    wheel=w,
                    speeds_kmh=v,
                    values=amp,
                    unit="deg",
                )
            )
        if g["T"]:
            per = []
            for i, vv in enumerate(v):
                T = math.nan
                if not ss.failed[i] and ss.amplitude[i].max() > math.radians(s.decayed_deg):
                    seed = seed_from_simulation(
                        model, ps, vv * KMH, t_settle=0.0, t_record=s.record_s, x_start=ss.xf[i]
                    )
                    if seed.ok:
                        orb = shoot(model, ps, vv * KMH, seed.x0, seed.period_s, tol=s.shoot_tol)
                        T = orb.period_s if orb.converged and orb.stable else math.nan
                per.append(T)
            out.append(
                ModelCurve(
                    kind="period_s",
                    condition=label,
                    excitation_deg=g["exc"],
                    wheel=None,
                    speeds_kmh=v,
                    values=np.array(per),
                    unit="s",
                )
            )
    folds: dict[str, list[float]] = {}
    for row, val in zip(problem.data.rows, ev.values):
        if row.quantity == "fold_kmh" and val.model is not None:
            folds.setdefault(problem.condition(row).label(model), []).append(val.model)
    for label, speeds in folds.items():
        out.append(
            ModelCurve(
                kind="fold_kmh",
                condition=label,
                excitation_deg=None,
                wheel=None,
                speeds_kmh=sorted(set(speeds)),
                values=[],
                unit="km/h",
            )
        )
    return out
