"""The calibration entry point: data + parameters to fit -> :class:`.result.CalibrationResult`.

:func:`calibrate` checks everything that can be checked (fit names, bounds that exclude the
start, the data rows) before any computation, then runs the Sobol multistart of
:mod:`.solver`, the confidence analysis of :mod:`.confidence` (Wald, profiles, correlation,
goodness of fit) and, on request, the model curves for the plots. ``progress(fraction)`` is
called at every residual evaluation; it may raise :class:`dynamics.errors.Cancelled` to stop.
:func:`uncertainty_box` gives the 95 % intervals for the robust design.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from dynamics.errors import ParameterError
from dynamics.model import Model
from dynamics.params import ParamSet
from dynamics.runners import ChunkRunner, InlineRunner, describe

from ..space import mu_case
from .confidence import Z95, Profile, goodness_of_fit, profile, wald
from .curves import model_curves
from .data import CalibrationData
from .parallel import fit_multistart_on
from .residuals import Evaluation, Problem
from .result import (
    CalibrationResult,
    Correlation,
    MultistartRun,
    MultistartSummary,
    ParameterFit,
    ProfileCurve,
    ResidualRow,
    StagedCalibrationResult,
    clean,
)
from .rows.decay import censored_met
from .settings import DEFAULT_SETTINGS, CalibrationSettings
from .solver import Multistart, fit_derivative_free, fit_multistart
from .space import FitSpace, build_fit_space
from .staged import PROTOCOL_METHODS, TwoStage, fit_two_stage

__all__ = ["calibrate", "prepare", "uncertainty_box"]


class _Progress:
    """Phase-weighted progress: fraction = lo + (hi − lo) · phase fraction."""

    def __init__(self, cb: Callable[[float], None] | None) -> None:
        self.cb, self.lo, self.hi, self.f = cb, 0.0, 1.0, 0.0

    def phase(self, lo: float, hi: float) -> None:
        self.lo, self.hi, self.f = lo, hi, 0.0
        self.tick()

    def set(self, f: float) -> None:
        self.f = min(max(f, 0.0), 1.0)
        self.tick()

    def tick(self) -> None:
        if self.cb is not None:
            self.cb(self.lo + (self.hi - self.lo) * self.f)


def prepare(
    model: Model,
    ps: ParamSet,
    fit: Sequence[str],
    bounds: Mapping[str, tuple[float, float]] | None = None,
    mu: float | Sequence[float] | None = None,
) -> tuple[ParamSet, FitSpace]:
    """The parameter set with the call's μ and the checked fit space, before any work
    (raises :class:`.space.FitSetupError` / :class:`dynamics.ParameterError`)."""
    if mu is not None:
        ps = ps.copy(**dict(zip(model.adhesion_params, mu_case(model, mu))))
    return ps, build_fit_space(model, ps, fit, bounds)


def _interval(space: FitSpace, k: int, lo_t: float | None, hi_t: float | None) -> list | None:
    if lo_t is None and hi_t is None:
        return None
    spec = space.specs[k]

    def edge(t: float | None) -> float | None:
        if t is None:
            return None
        th = np.array(space.scaled_start)
        th[k] = t
        return float(spec.to_edge(space.from_scaled(th)[k]))

    return [edge(lo_t), edge(hi_t)]


def _parameters(
    space: FitSpace,
    theta: np.ndarray,
    se: np.ndarray,
    profiles: list[Profile] | None,
) -> dict[str, ParameterFit]:
    out = {}
    p = space.from_scaled(theta)
    bound = space.at_bound(theta)
    for k, spec in enumerate(space.specs):
        ci = None
        if np.isfinite(se[k]):
            ci = _interval(space, k, theta[k] - Z95 * se[k], theta[k] + Z95 * se[k])
        prof = profiles[k] if profiles else None
        if prof is not None:
            ci_p = _interval(space, k, prof.lo, prof.hi)
            ident, flat = prof.identifiable, prof.flat_side
        else:
            ci_p, ident, flat = None, bool(np.isfinite(se[k])), None
        msgs = []
        if bound[k]:
            lower = theta[k] - space.scaled_lo[k] <= space.scaled_hi[k] - theta[k]
            where = "lower" if lower else "upper"
            msgs.append(f"ends at its {where} bound")
        if flat is not None:
            msgs.append(
                f"not identifiable from these data: the profile stays below the threshold "
                f"on the {flat} side{'s' if flat == 'both' else ''}"
            )
        if not np.isfinite(se[k]):
            msgs.append("Wald interval undefined (flat direction of JᵀJ)")
        if prof is not None:
            msgs += prof.notes
        out[spec.edge_name] = ParameterFit(
            value=float(spec.to_edge(p[k])),
            unit=spec.edge_unit or spec.unit,
            start=float(spec.to_edge(space.start[k])),
            ci95=ci,
            ci95_profile=ci_p,
            identifiable=ident,
            at_bound=bool(bound[k]),
            flat_side=flat,
            message="; ".join(msgs),
            bounds=[float(spec.to_edge(space.lo[k])), float(spec.to_edge(space.hi[k]))],
        )
    return out


def _residual_rows(problem: Problem, ev: Evaluation) -> list[ResidualRow]:
    return [
        ResidualRow(
            **row.to_dict(),
            model=val.model,
            residual=float(r),
            penalized=bool(val.penalized),
            reason=val.reason,
            unit=row.unit,
        )
        for row, val, r in zip(problem.data.rows, ev.values, ev.r)
    ]


def _profile_curve(space: FitSpace, prof: Profile) -> ProfileCurve:
    spec = space.specs[prof.k]
    vals = []
    for t in prof.theta:
        th = np.array(space.scaled_start)
        th[prof.k] = t
        vals.append(float(spec.to_edge(space.from_scaled(th)[prof.k])))
    return ProfileCurve(values=vals, delta_chi2=prof.delta_chi2, flat_side=prof.flat_side)


def _multistart(space: FitSpace, ms: Multistart, ran_on: ChunkRunner) -> MultistartSummary:
    return MultistartSummary(
        starts=len(ms.runs),
        converged=ms.converged,
        best_share=ms.best_share,
        runs=[
            MultistartRun(
                start=space.edge(space.from_scaled(r.start)),
                value=space.edge(space.from_scaled(r.theta)),
                chi2=r.chi2,
                status=r.status,
                evaluations=r.nfev,
            )
            for r in ms.runs
        ],
        runner=describe(ran_on),
    )


def _stages(
    problem: Problem, staged: TwoStage, theta: np.ndarray, settings: CalibrationSettings
) -> dict[str, Any]:
    """What the two-stage method did: stage-1 rows and χ², wall times, the protocol's
    intervals and swings per condition at the fit (and at the start, with every row's model
    value there under "start", which the caller moves into the residual rows)."""
    st = staged.stage
    ev1 = st.evaluate(theta)
    dof1, p1, s1 = goodness_of_fit(ev1.chi2, st.n, problem.space.dim)
    out: dict[str, Any] = {
        "method": "two_stage",
        "stage1": {
            "rows": _residual_rows(st, ev1),
            "source_rows": [problem.data.rows[i].row for i in staged.plan.source],
            "chi2": ev1.chi2,
            "dof": dof1,
            "p_value": p1,
            "chi2_per_dof": s1,
            "evaluations": st.n_evaluations,
            "seconds": staged.seconds["stage1"],
        },
        "stage2": {
            "protocol_only_rows": [problem.data.rows[i].row for i in staged.plan.protocol_only],
            "speed_step_kmh": settings.protocol_speed_step_kmh,
            "caster_step_deg": settings.protocol_caster_step_deg,
            "seconds": staged.seconds["stage2"],
            "polish_seconds": staged.seconds.get("polish"),
        },
        "polish": staged.polish,
        "protocol": {"fitted": problem.protocol_summary(theta)},
        "start": None,
    }
    if settings.evaluate_start:
        t0 = time.perf_counter()
        start = problem.space.scaled_start
        out["start"] = problem.evaluate(start).values
        out["protocol"]["start"] = problem.protocol_summary(start)
        out["start_seconds"] = time.perf_counter() - t0
    return clean({k: v for k, v in out.items() if k != "start"}) | {"start": out["start"]}


def calibrate(
    model: Model,
    ps: ParamSet,
    data: CalibrationData,
    fit: Sequence[str],
    bounds: Mapping[str, tuple[float, float]] | None = None,
    *,
    mu: float | Sequence[float] | None = None,
    settings: CalibrationSettings = DEFAULT_SETTINGS,
    progress: Callable[[float], None] | None = None,
    curves: bool = False,
    warm_store: dict | None = None,
    runner: ChunkRunner | None = None,
) -> CalibrationResult:
    """Fit the named parameters (edge or SI names) to the data (module docstring).

    bounds: {name: (lo, hi)} in the name's edge unit; mu: the call's adhesion for rows without
    their own (one value, per axle or per wheel). curves: also compute the model curves of the
    plots (a protocol run per condition and excitation). warm_store: a dict shared between
    calls on the same design (replicates) so that solutions at earlier θ warm-start the cases.
    runner: a chunk runner other than the inline one (a Dask cluster) runs the least-squares
    multistart's starts as its tasks (:mod:`.parallel`); the result's multistart.runner says
    where they ran. Derivative-free and two-stage fits run here.
    """
    t0 = time.perf_counter()
    if settings.protocol_method not in PROTOCOL_METHODS:
        raise ParameterError(
            "protocol_method",
            f"unknown method {settings.protocol_method!r}: "
            f"use one of {', '.join(PROTOCOL_METHODS)}",
        )
    ps, space = prepare(model, ps, fit, bounds, mu)
    bar = _Progress(progress)
    problem = Problem(model, ps, data, space, settings, tick=bar.tick, warm_store=warm_store)
    n_prof = space.dim if settings.profiles else 0
    ms_end = 0.9 if not n_prof else 0.55
    bar.phase(0.0, ms_end)
    # the problem the confidence intervals are computed on: the stage-1 one of the two-stage method
    unc, staged = problem, None
    # where the starts ran (an inline runner given by a service carries its fallback reason)
    ran_on: ChunkRunner = runner if isinstance(runner, InlineRunner) else InlineRunner()
    if problem.derivative_free and settings.protocol_method == "two_stage":
        staged = fit_two_stage(problem, settings, bar.set)
        ms, unc, theta = staged.multistart, staged.stage, staged.theta
    else:
        if problem.derivative_free:
            ms = fit_derivative_free(problem, settings, bar.set)
        elif runner is not None and not isinstance(runner, InlineRunner):
            ms = fit_multistart_on(runner, problem, settings, bar.set)
            ran_on = runner
        else:
            ms = fit_multistart(problem, settings, bar.set)
        theta = ms.theta
    ev = problem.evaluate(theta)
    J = unc.jacobian(theta)
    w = wald(J, settings)
    profiles: list[Profile] | None = None
    if n_prof:
        profiles = []
        c_min = unc.evaluate(theta).chi2
        for k in range(space.dim):
            lo = ms_end + (0.9 - ms_end) * k / space.dim
            bar.phase(lo, lo + (0.9 - ms_end) / space.dim)
            profiles.append(profile(unc, k, theta, c_min, float(w.se[k]), settings, bar.set))
        ev = problem.evaluate(theta)
    bar.phase(0.9, 1.0)
    crv = model_curves(problem, theta, ev) if curves else []
    dof, p_value, s2 = goodness_of_fit(ev.chi2, problem.n - censored_met(problem, ev), space.dim)
    params = _parameters(space, theta, w.se, profiles)
    residual_rows = _residual_rows(problem, ev)
    pen = [v for v in ev.values if v.penalized]
    status = "failed" if len(pen) == problem.n else "ok"
    msgs = []
    if s2 is not None:
        msgs.append(f"chi2/dof = {s2:.3g} (p = {p_value:.3g})")
    if pen:
        msgs.append(f"{len(pen)} of {problem.n} rows the fitted model cannot produce")
    for name, p in params.items():
        if not p.identifiable:
            msgs.append(f"{name}: {p.message}")
    if staged is not None:
        moved = not np.array_equal(theta, staged.stage_theta)
        msgs.append(
            "intervals are stage 1's (the smooth rows), "
            + ("at the polished point, not its optimum; " if moved else "")
            + "the protocol rows are piecewise constant: see stages.polish.path for the full χ²"
        )
    result = dict(
        parameters=params,
        correlation=Correlation(names=list(space.edge_names), matrix=clean(w.corr)),
        residuals=residual_rows,
        chi2=ev.chi2,
        dof=dof,
        p_value=p_value,
        multistart=_multistart(space, ms, ran_on),
        status=status,
        message="; ".join(msgs),
        wall_seconds=time.perf_counter() - t0,
        chi2_per_dof=s2,
        profiles={space.edge_names[p.k]: _profile_curve(space, p) for p in (profiles or [])},
        curves=crv,
        model=model.name,
        mu=[ps.values[n] for n in model.adhesion_params],
        parameters_used=ps.copy(**space.values(theta)).edge_dict(),
        evaluations=problem.n_evaluations + (staged.stage.n_evaluations if staged else 0),
        source=data.source,
    )
    if staged is None:
        bar.set(1.0)
        return CalibrationResult(**result)
    stages = _stages(problem, staged, theta, settings)
    start = [(v.model, v.reason) for v in stages.pop("start") or []]
    bar.set(1.0)
    return StagedCalibrationResult(**result, stages=stages, start_values=start)


def uncertainty_box(
    result: CalibrationResult | Mapping[str, Any],
) -> dict[str, tuple[float, float]]:
    """{edge name: (lo, hi)} 95 % intervals of the fitted parameters (edge units) for the
    robust design: the profile interval, else the Wald one; an end that is not defined (a flat
    side) is replaced by the fit's bound on that side, the widest range these data allow."""
    d = result.to_dict() if isinstance(result, CalibrationResult) else result
    out = {}
    for name, p in d["parameters"].items():
        lo_b, hi_b = p.get("bounds") or [None, None]
        lo = hi = None
        for ci in (p.get("ci95_profile"), p.get("ci95")):
            if ci:
                lo = ci[0] if lo is None else lo
                hi = ci[1] if hi is None else hi
        if not p.get("identifiable", True):
            side = p.get("flat_side")
            if side in ("lower", "both"):
                lo = None
            if side in ("upper", "both"):
                hi = None
        lo = lo_b if lo is None else lo
        hi = hi_b if hi is None else hi
        out[name] = (float(lo), float(hi))
    return out
