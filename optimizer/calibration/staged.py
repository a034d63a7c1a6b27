"""The two-stage fit of protocol-level data: smooth equivalents first, protocol after.

Protocol rows are piecewise constant in the parameters (edges move by grid steps), so a
derivative-free search over them costs a full protocol run (a sweep per condition, a caster scan
per caster condition) per evaluation. Two kinds of protocol row have a smooth equivalent that
the model's own machinery gives with exact derivatives:

* the **outer edges** of a condition's speed intervals with multiple limit cycles (the first
  interval's lower edge, the last interval's upper edge) are the folds of cycles of the large
  isola: they become ``fold_kmh`` rows with ``edge`` lo / hi (the lowest / highest fold,
  :mod:`.rows.fold`; dv/dp by the IFT on the fold system);
* a **max swing** of a condition with such intervals is the peak of the axle's amplitude along
  the stable branch (:mod:`.rows.swing`; dA/dp by the envelope theorem at the peak).

Stage 1 fits those rows by the Levenberg–Marquardt multistart of :mod:`.solver`; its Jacobian
gives the Wald intervals and profiles of the fit. Stage 2 evaluates **every** row (the outer
edges and max swings again, as the protocol sees them, and the rows without a smooth
equivalent: inner edges, caster edges, no-coexistence) by the protocol at the stage-1 point.
With ``polish_evaluations`` > 0 the **polish** minimises the full χ² along the stage-1 profile
of one parameter (``polish_parameter``, default the first fitted, M): that parameter fixed on
points, the others re-fitted to the stage-1 rows, every row evaluated by the protocol there
(:func:`polish_along_profile`). The inner edges (where the 2° excitation starts to reach the
large cycle) are a basin question that the friction amplitude governs most, and the smooth rows
pin the rest given it; a search in all parameters on the piecewise-constant full χ² would cost
a protocol run per evaluation for a hundred evaluations and more. An edge at the end of its
row's speed range (an interval cut by the range) and the max swings of a condition that also
has a ``no_coexistence`` row (no large isola expected) stay protocol-only.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import minimize_scalar

from .data import CalibrationData, Row
from .residuals import Problem
from .settings import CalibrationSettings
from .solver import Multistart, StartRun, fit_multistart, refit_fixed

__all__ = [
    "PROTOCOL_METHODS",
    "StagePlan",
    "TwoStage",
    "plan_stages",
    "fit_two_stage",
    "polish_along_profile",
]

#: Solvers of data with protocol rows (``CalibrationSettings.protocol_method``).
PROTOCOL_METHODS = ("derivative_free", "two_stage")


@dataclass(frozen=True)
class StagePlan:
    """The stage-1 rows (their ``row`` is the data row they stand for), the position in the
    full data of each, and the positions of the rows only the protocol evaluates."""

    data: CalibrationData
    source: tuple[int, ...]
    protocol_only: tuple[int, ...]


def _cond(r: Row) -> tuple:
    return (r.mu, r.caster_deg)


def plan_stages(data: CalibrationData) -> StagePlan:
    """Split the rows into stage-1 smooth rows and protocol-only rows (module docstring)."""
    rows = list(data.rows)
    no_coex = {_cond(r) for r in rows if r.quantity == "no_coexistence"}
    outer: dict[tuple, dict[str, int]] = {}
    for i, r in enumerate(rows):
        if r.quantity != "protocol_edge_kmh":
            continue
        at_end = r.value <= r.speed_lo_kmh + 1e-9 or r.value >= r.speed_hi_kmh - 1e-9
        if at_end:
            continue
        best = outer.setdefault(_cond(r) + (r.speed_lo_kmh, r.speed_hi_kmh), {})
        j = best.get(r.edge)
        if j is None or (r.value < rows[j].value if r.edge == "lo" else r.value > rows[j].value):
            best[r.edge] = i
    chosen = {i for d in outer.values() for i in d.values()}
    stage, source, rest = [], [], []
    for i, r in enumerate(rows):
        if i in chosen:
            stage.append(
                Row(
                    row=r.row,
                    quantity="fold_kmh",
                    value=r.value,
                    sigma=r.sigma,
                    mu=r.mu,
                    caster_deg=r.caster_deg,
                    edge=r.edge,
                )
            )
            source.append(i)
        elif r.quantity == "max_swing_deg" and _cond(r) not in no_coex:
            stage.append(r)
            source.append(i)
        else:
            rest.append(i)
    note = "stage 1 of the two-stage fit: outer edges as folds, max swings as branch peaks"
    return StagePlan(
        CalibrationData(tuple(stage), data.source, (*data.notes, note)),
        tuple(source),
        tuple(rest),
    )


@dataclass
class TwoStage:
    """Result of :func:`fit_two_stage`: the multistart of stage 1 (its last run replaced by
    the polish when that lowered the full χ²), the stage-1 problem (for the uncertainty), the
    plan, the final θ, wall seconds per stage and, if run, the polish's summary."""

    multistart: Multistart
    stage: Problem
    plan: StagePlan
    theta: np.ndarray
    seconds: dict[str, float] = field(default_factory=dict)
    polish: dict | None = None
    #: The stage-1 optimum (θ before the polish).
    stage_theta: np.ndarray | None = None


def polish_along_profile(
    problem: Problem,
    stage: Problem,
    theta1: np.ndarray,
    chi2_1: float,
    settings: CalibrationSettings,
) -> tuple[np.ndarray, float, dict]:
    """The full χ² minimised along the stage-1 profile of one parameter (module docstring).

    The parameter (``polish_parameter``, default the first fitted) is fixed on
    ``polish_scan`` points spread over its box, the others re-fitted to the stage-1 rows by
    least squares (warm-started from the nearest point done), and every row evaluated by the
    protocol there; then a bounded Brent search between the best point's neighbours with the
    rest of the ``polish_evaluations`` budget. Returns (θ, full χ², summary with the path:
    value of the parameter (edge unit), full and stage-1 χ² per point)."""
    sp = problem.space
    name = settings.polish_parameter or sp.names[0]
    k = next((i for i, s in enumerate(sp.specs) if name in (s.name, s.edge_name)), None)
    if k is None:
        raise ValueError(f"polish parameter {name!r} is not fitted")
    spec = sp.specs[k]
    done: dict[float, tuple[np.ndarray, float, float]] = {
        float(theta1[k]): (theta1.copy(), chi2_1, stage.evaluate(theta1).chi2)
    }

    def at(t: float) -> float:
        t = float(t)
        if t in done:
            return done[t][1]
        warm = done[min(done, key=lambda u: abs(u - t))][0]
        th, c1 = refit_fixed(stage, k, t, warm, settings)
        done[t] = (th, problem.evaluate(th).chi2, c1)
        return done[t][1]

    lo, hi = float(sp.scaled_lo[k]), float(sp.scaled_hi[k])
    n_scan = max(2, min(settings.polish_scan, settings.polish_evaluations))
    scan = sorted(np.linspace(lo, hi, n_scan), key=lambda t: abs(t - theta1[k]))
    for t in scan:
        at(t)
    left = settings.polish_evaluations - n_scan
    ts = sorted(done)
    i = int(np.argmin([done[t][1] for t in ts]))
    msg = f"profile of {spec.edge_name}: {n_scan} scan points"
    if left > 0 and len(ts) > 1:
        a, b = ts[max(i - 1, 0)], ts[min(i + 1, len(ts) - 1)]
        minimize_scalar(
            at, bounds=(a, b), method="bounded", options={"maxiter": left, "xatol": 1e-3}
        )
        msg += f", then Brent in [{spec.to_edge(sp.from_scaled(_with(theta1, k, a))[k]):.4g}, "
        msg += f"{spec.to_edge(sp.from_scaled(_with(theta1, k, b))[k]):.4g}] "
        msg += spec.edge_unit or spec.unit
    best = min(done, key=lambda t: done[t][1])
    th, c, _ = done[best]
    path = [
        {
            "value": float(spec.to_edge(sp.from_scaled(_with(theta1, k, t))[k])),
            "chi2": done[t][1],
            "chi2_stage1": done[t][2],
        }
        for t in sorted(done)
    ]
    summary = {
        "parameter": spec.edge_name,
        "evaluations": len(done) - 1,
        "chi2_before": chi2_1,
        "chi2_after": min(c, chi2_1),
        "path": path,
        "message": msg,
    }
    return th, c, summary


def _with(theta: np.ndarray, k: int, t: float) -> np.ndarray:
    out = np.array(theta, dtype=float)
    out[k] = t
    return out


def fit_two_stage(
    problem: Problem,
    settings: CalibrationSettings,
    progress: Callable[[float], None] | None = None,
) -> TwoStage:
    """Stage 1 (least squares on the smooth equivalents), stage 2 (protocol evaluation of every
    row at that point, optional Nelder–Mead polish). Raises ValueError when no row has a smooth
    equivalent (use the derivative-free path then)."""
    plan = plan_stages(problem.data)
    if not plan.data.rows:
        raise ValueError("no outer edge or max swing row: nothing for the first stage")
    stage = Problem(
        problem.model,
        problem.ps,
        plan.data,
        problem.space,
        settings,
        tick=problem.tick,
        warm_store=problem.warm_store,
        smooth_swing=True,
    )
    t0 = time.perf_counter()
    ms = fit_multistart(stage, settings, (lambda f: progress(0.7 * f)) if progress else None)
    t1 = time.perf_counter()
    theta = ms.theta.copy()
    theta1 = theta.copy()
    chi2 = problem.evaluate(theta).chi2
    t2 = time.perf_counter()
    seconds = {"stage1": t1 - t0, "stage2": t2 - t1}
    polish = None
    if settings.polish_evaluations > 0:
        th, c, polish = polish_along_profile(problem, stage, theta, chi2, settings)
        if c < chi2:
            n = polish["evaluations"]
            ms.runs.append(StartRun(theta.copy(), th, c, "polished", n, polish["message"]))
            ms = replace(ms, best=len(ms.runs) - 1)
            theta = th
        seconds["polish"] = time.perf_counter() - t2
    if progress is not None:
        progress(1.0)
    return TwoStage(ms, stage, plan, theta, seconds, polish, theta1)
