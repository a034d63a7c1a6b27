"""Public entry point: per adhesion case, recommend the design and prove it.

``recommend(model, ps, mu_cases, ...)`` runs, for each adhesion case, the search of
:mod:`.search` and re-verifies the recommendation with a fresh full-model sweep (and the stability
report when available); the result is one :class:`~optimizer.result.Recommendation` per case.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from dynamics.errors import ParameterError
from dynamics.model import Model
from dynamics.params import ParamSet
from dynamics.units import fmt_amplitude, fmt_intervals

from .certify import certify
from .linear_design import LinearDesign
from .options import OPERATING_RANGE_KMH, RecommendOptions, check_speeds, make_options
from .result import (
    DesignReport,
    EvaluationCounts,
    HopfMarginResult,
    MarginFirst,
    ParetoPoint,
    Recommendation,
    SampleRecord,
    StabilitySummary,
)
from .search import Candidate, CaseSearch
from .space import build_space, mu_case
from .stages import StageClock
from .surrogate import pareto_front
from .verify import design_report, hopf_points, margin_info, sensitivities

__all__ = ["candidate_report", "margin_definition", "recommend", "recommend_case"]

#: progress(fraction, phase=None): fraction done 0..1 and what is being done, in words.
Progress = Callable[..., None]


def recommend(
    model: Model,
    ps: ParamSet,
    mu_cases: float | Sequence[float | Sequence[float]],
    bounds: Mapping[str, tuple[float, float]] | None = None,
    speeds_kmh: Sequence[float] = OPERATING_RANGE_KMH,
    options: RecommendOptions | Mapping | None = None,
    progress: Progress | None = None,
    seed: int = 0,
) -> list[Recommendation]:
    """Recommend design variables for each adhesion case.

    mu_cases: one μ, or a list of cases, each one μ for all wheels, one per axle or one per
    adhesion parameter. bounds: {edge name: (lo, hi)} in edge units (default: the model's design
    variables with its declared box ``model.design_bounds``); a name outside the defaults adds
    that parameter as a design variable. speeds_kmh: operating range (lo, hi) in km/h. options: see
    :class:`RecommendOptions`. progress(fraction) is called as the work proceeds. seed: Sobol
    scrambling seed (the result is deterministic for a given seed).

    Raises ParameterError/BoundsError/OptionError for invalid input (before any work); an
    infeasible goal is reported in the result, never raised.
    """
    opts = make_options(options)
    lo, hi = check_speeds(speeds_kmh)
    if isinstance(mu_cases, (int, float)):
        mu_cases = [mu_cases]
    cases = [mu_case(model, c) for c in mu_cases]
    if not cases:
        raise ParameterError("mu", "give at least one adhesion case")
    build_space(model, ps, bounds, opts.weights, opts.min_caster_deg)  # validate early
    out = []
    n = len(cases)
    for k, mu in enumerate(cases):
        mu_text = ", ".join(f"{m:g}" for m in sorted(set(mu)))

        def sub(f: float, phase: str | None = None, k: int = k, mu_text: str = mu_text) -> None:
            if progress is not None:
                where = f"case {k + 1}/{n} (μ = {mu_text})"
                progress((k + max(0.0, min(1.0, f))) / n, f"{where}: {phase}" if phase else where)

        out.append(recommend_case(model, ps, mu, bounds, (lo, hi), opts, sub, seed))
    if progress is not None:
        progress(1.0, "done")
    return out


def _goals(S: CaseSearch, c: Candidate, stab: StabilitySummary | None) -> dict[str, bool]:
    m = c.metrics
    fold_free = not (stab and stab.coexistence_kmh)
    caster = [i for i, n in enumerate(S.space.names) if n == S.model.caster_param]
    return {
        "no_coexistence": bool(m is not None and m.coexistence_length_kmh == 0 and fold_free),
        "amplitude_under_limit": bool(
            m is not None and m.over_limit_length_kmh == 0 and m.failed_length_kmh == 0
        ),
        "margin": S.margin_ok(c.margin),
        "min_caster": all(c.d[i] >= S.space.floor[i] * (1 - 1e-12) for i in caster),
        "in_bounds": bool(
            np.all((c.d >= S.space.lo * (1 - 1e-12)) & (c.d <= S.space.hi * (1 + 1e-12)))
        ),
    }


def candidate_report(
    S: CaseSearch, c: Candidate, stab: StabilitySummary | None, lin_in: LinearDesign
) -> DesignReport:
    """The design report of a simulated candidate: its sweep metrics, Hopf points with
    kingpin friction excluded (the search's linearisation) and included (``lin_in``), the
    margin, the stability summary ``stab`` and the goals met."""
    o = S.opts
    ps_d = S.space.apply(S.ps, c.d)
    hx = hopf_points(S.model, ps_d, S.lin, S.space, c.d, o.hopf_scan_max_kmh)
    hi_ = hopf_points(S.model, ps_d, lin_in, S.space, c.d, o.hopf_scan_max_kmh)
    mi = margin_info(S.lin, c.d, S.check_v, S.eps)
    return design_report(
        S.space,
        c.d,
        c.metrics,
        mi,
        hx,
        hi_,
        stab,
        _goals(S, c, stab),
        o.verify.speed_step_kmh,
        o.verify.excitations_deg,
    )


def _choose(S: CaseSearch) -> tuple[Candidate, str]:
    """The candidate to certify and how it was found ("nominal", "refined", "compromise")."""
    o, sp = S.opts, S.space
    if "shimmy" in S.hard and not S.shimmy_attainable:
        return _compromise(S), "compromise"
    if o.priorities[0] == "closeness" or not S.active:
        return S.run(sp.clip(sp.nominal), "nominal", o.refine)[0], "nominal"
    chosen = S.nominal_feasible()
    if chosen is not None:
        return chosen, "nominal"
    chosen = S.refine_stage()
    if chosen is not None:
        return chosen, "refined"
    return _compromise(S), "compromise"


def _compromise(S: CaseSearch) -> Candidate:
    """Lexicographic best by the priorities among simulated designs (no design meets all)."""
    pool = [c for c in S.cands if c.metrics is not None and c.speeds == "grid"]

    def key(c: Candidate) -> tuple:
        k: list = []
        for g in S.opts.priorities:
            if g == "shimmy":
                k += [not c.metrics.shimmy_ok, c.metrics.violation_kmh, c.metrics.amplitude_deg]
            elif g == "margin":
                k += [not S.margin_ok(c.margin), -c.margin]
            else:
                k += [c.distance]
        return tuple(k)

    return min(pool, key=key)


def recommend_case(
    model: Model,
    ps: ParamSet,
    mu: list[float],
    bounds: Mapping[str, tuple[float, float]] | None,
    speeds_kmh: tuple[float, float],
    opts: RecommendOptions,
    progress: Progress | None = None,
    seed: int = 0,
) -> Recommendation:
    """One adhesion case (mu: one value per adhesion parameter); see :func:`recommend`."""
    t0 = time.perf_counter()
    prog = progress or (lambda f, phase=None: None)
    ps_case = model.with_adhesion(ps, mu)
    space = build_space(model, ps_case, bounds, opts.weights, opts.min_caster_deg)
    S = CaseSearch(model, ps_case, space, opts, speeds_kmh, seed)
    lin_in = LinearDesign(model, ps_case, space, friction="included")
    clock = StageClock(prog)
    stage_s, lap = clock.seconds, clock.lap
    prog(0.0, "linear stability and the Hopf margin over the design box (IPOPT)")
    extra = S.linear_stage()
    lap(
        "linear",
        0.08,
        f"sampling {opts.n_samples} Sobol designs and {len(extra)} guided ones (full-model sweeps)",
    )
    S.sampling_stage(extra)
    lap("sampling", 0.3, "refining the design (line search and polishing)")
    chosen, how = _choose(S)
    lap("refine", 0.65, "verifying: full-model sweep and stability report (continuation)")
    # one ensemble for the designs certainly verified: candidate, nominal, margin-first
    batch, labels = [chosen.d, space.nominal], ["verify", "before"]
    if _margin_first_design(S) is not None and not S.margin_ok(chosen.margin):
        batch.append(_margin_first_design(S))
        labels.append("margin-first")
    S.run(np.array(batch), labels, opts.verify, screen=False)
    cert = certify(S, chosen)
    final = cert.candidate
    lap("certify", 0.8, "the nominal design: full-model sweep and stability report")
    before = S.run(space.nominal, "before", opts.verify, screen=False)[0]
    before_stab = S.stability(space.nominal, _fold_params(model, space))
    rep_after = candidate_report(S, final, cert.stability, lin_in)
    rep_before = candidate_report(S, before, before_stab, lin_in)
    lap("before_and_reports", 0.9, "the margin-first alternative")
    margin_met = rep_after.margin.met
    mf = None if margin_met else _margin_first(S, lin_in)
    lap("margin_first", 0.95, "sensitivities and the summary")
    status, message = _status(S, how, cert, rep_before, rep_after, mf)
    sens = sensitivities(S.lin, space, final.d, S.check_v, rep_after.hopf_points)
    hm = HopfMarginResult(
        achieved=rep_after.margin.achieved,
        required=S.eps,
        met=margin_met,
        reachable=S.margin_reachable,
        best_achievable=float(S.margin_max.margin) if S.margin_max else rep_after.margin.achieved,
        speeds_kmh=rep_after.margin.speeds_kmh,
        hard="margin" in S.hard and S.margin_reachable,
        nominal=rep_before.margin.achieved,
        definition=margin_definition(rep_after, speeds_kmh, opts),
    )
    rec = space.edge(final.d)
    nom = space.edge(space.nominal)
    prog(1.0, "done")
    return Recommendation(
        model=model.name,
        mu=[float(v) for v in mu],
        speeds_kmh=[speeds_kmh[0], speeds_kmh[1]],
        design_variables=list(space.edge_names),
        bounds=space.bounds_edge(),
        nominal=nom,
        recommended=rec,
        change={k: rec[k] - nom[k] for k in rec},
        distance=float(space.distance(final.d)[0]),
        before=rep_before,
        after=rep_after,
        hopf_margin=hm,
        margin_first=mf,
        sensitivities=sens,
        local_check=cert.checks,
        samples=[_sample(S, c) for c in S.cands],
        pareto=_pareto(S),
        goals=rep_after.goals,
        priorities=list(opts.priorities),
        status=status,
        message=message,
        solvers=S.solvers,
        model_evaluations=S.ev.cases,
        evaluation_counts=EvaluationCounts(
            simulated_cases=S.ev.cases,
            simulated_designs=S.ev.designs,
            simulated_seconds=S.ev.simulated_s,
            linearisations=S.lin.evaluations + lin_in.evaluations,
            samples=len(S.cands),
            stage_seconds=stage_s,
        ),
        options=opts,
        seed=int(seed),
        wall_seconds=time.perf_counter() - t0,
        warnings=_warnings(rep_after, speeds_kmh),
        amplitude_resolution_deg=opts.verify.atol_deg,
    )


def margin_definition(
    rep: DesignReport, speeds_kmh: tuple[float, float], opts: RecommendOptions
) -> str:
    """The Hopf margin in words, with the speeds it covers."""
    lo, hi = rep.margin.speeds_kmh
    return (
        f"Hopf margin = −max Re λ (1/s) of the shimmy modes of straight running with kingpin "
        f"friction excluded, over {lo:g}–{hi:g} km/h (the operating range {speeds_kmh[0]:g}–"
        f"{speeds_kmh[1]:g} km/h extended by {opts.margin_extend_kmh:g} km/h, from 1 km/h). "
        f"Positive: every shimmy mode decays even without friction; required "
        f"≥ {opts.margin_required:g} 1/s."
    )


def _warnings(rep: DesignReport, speeds_kmh: tuple[float, float]) -> list[str]:
    """What an engineer must know before using the recommended design."""
    out = []
    lo, hi = speeds_kmh
    inside = [[max(a, lo), min(b, hi)] for a, b in rep.margin.unstable_kmh if b > lo and a < hi]
    if inside:
        out.append(
            f"The recommended design relies on kingpin friction between "
            f"{fmt_intervals(inside, unit='km/h', digits=3).replace('–', ' and ', 1)}: with "
            f"friction excluded, straight running is unstable there (margin "
            f"{rep.margin.achieved:.3g} 1/s)."
            if len(inside) == 1
            else f"The recommended design relies on kingpin friction at "
            f"{fmt_intervals(inside, digits=3)}: with friction excluded, straight running is "
            f"unstable there (margin {rep.margin.achieved:.3g} 1/s)."
        )
    stab = rep.stability_report
    if stab is not None and stab.status != "ok":
        out.append(
            f"The stability report of the recommended design is {stab.status}: {stab.message}"
        )
    return out


def _fold_params(model: Model, space) -> tuple[str, ...]:
    """The design variable whose fold curve (speed, variable) the nominal design's stability
    report adds, for the design review: the caster angle when it is designed, else the first
    design variable."""
    names = dict(zip(space.names, space.edge_names))
    if model.caster_param in names:
        return (names[model.caster_param],)
    return tuple(space.edge_names[:1])


def _margin_first_design(S: CaseSearch) -> np.ndarray | None:
    """The design closest to meeting the margin: the closest one that meets it if the box
    allows, else the one with the largest margin."""
    if S.margin_reachable and S.margin_closest is not None:
        return S.margin_closest.design
    return S.margin_max.design if S.margin_max is not None else None


def _margin_first(S: CaseSearch, lin_in: LinearDesign) -> MarginFirst | None:
    d = _margin_first_design(S)
    if d is None:
        return None
    c = S.run(d, "margin-first", S.opts.verify, screen=False)[0]
    rep = candidate_report(S, c, S.stability(d), lin_in)
    mm = S.margin_max
    if S.margin_reachable and S.margin_closest is not None:
        txt = f"closest design meeting the margin {S.eps:g} 1/s; IPOPT {S.margin_closest.status}"
    else:
        txt = (
            f"largest friction-excluded margin in the box: {mm.margin:.4g} 1/s "
            f"(required {S.eps:g}); IPOPT {mm.status}"
        )
    return MarginFirst(S.space.edge(d), rep.margin.achieved, rep, txt)


def _pareto(S: CaseSearch) -> list[ParetoPoint]:
    """Non-dominated simulated samples in (distance, amplitude, coexistence length)."""
    idx = [k for k, c in enumerate(S.cands) if c.metrics is not None and c.speeds == "grid"]
    if not idx:
        return []
    obj = np.array(
        [
            [
                S.cands[k].distance,
                S.cands[k].metrics.amplitude_deg,
                S.cands[k].metrics.coexistence_length_kmh,
            ]
            for k in idx
        ]
    )
    return [
        ParetoPoint(S.space.edge(S.cands[idx[j]].d), *map(float, obj[j]), int(idx[j]))
        for j in pareto_front(obj)
    ]


def _sample(S: CaseSearch, c: Candidate) -> SampleRecord:
    m = c.metrics
    return SampleRecord(
        design=S.space.edge(c.d),
        stage=c.stage,
        fidelity=c.fidelity if m is not None else None,
        speeds=c.speeds,
        amplitude_deg=m.amplitude_deg if m else None,
        coexistence_length_kmh=m.coexistence_length_kmh if m else None,
        over_limit_length_kmh=m.over_limit_length_kmh if m else None,
        violation_kmh=m.violation_kmh if m else None,
        shimmy_ok=m.shimmy_ok if m else None,
        margin=c.margin,
        margin_ok=S.margin_ok(c.margin),
        distance=c.distance,
    )


def _all_intervals(rep: DesignReport) -> str:
    """Protocol-coexistence intervals of every axle, merged, as text (km/h)."""
    ivs = sorted({tuple(iv) for ivs in rep.protocol_coexistence_kmh.values() for iv in ivs})
    return fmt_intervals(ivs)


def _status(
    S: CaseSearch, how: str, cert, before: DesignReport, after: DesignReport, mf: MarginFirst | None
) -> tuple[str, str]:
    """Status code and a plain-language message."""
    g = after.goals
    shimmy_ok = g["no_coexistence"] and g["amplitude_under_limit"]
    parts = []
    b_sw, a_sw = before.max_amplitude_deg, after.max_amplitude_deg
    res = S.opts.verify.atol_deg
    if b_sw <= S.opts.amplitude_limit_deg and before.coexistence_length_kmh == 0:
        parts.append(
            f"The nominal design shows no shimmy above the limit here (max swing "
            f"{fmt_amplitude(b_sw, res)} deg); there is no swing to reduce."
        )
    else:
        parts.append(
            f"Max swing {fmt_amplitude(b_sw, res)} -> {fmt_amplitude(a_sw, res)} deg; protocol "
            f"coexistence {_all_intervals(before)} -> {_all_intervals(after)}."
        )
    if not cert.ok:
        status = "verification_failed"
        parts.append(
            "The full-model re-verification did not confirm the goals: " + "; ".join(cert.notes)
        )
    elif "shimmy" in S.hard and not S.shimmy_attainable:
        status = "shimmy_goal_unreachable"
        parts.append(
            "No design in the box removes the coexistence/amplitude inside the operating "
            "range; the design with the least remaining violation is recommended."
        )
    elif how == "nominal":
        status = "nominal_ok"
        parts.append("The nominal design already meets the hard goals; it is kept.")
    elif "margin" in S.hard and not S.margin_reachable:
        status = "margin_unreachable"
        parts.append("Shimmy goals met closest to nominal.")
    else:
        status = "ok"
        parts.append("Every hard goal met closest to nominal.")
    if shimmy_ok and cert.ok:
        parts.append(
            "No coexistence inside the operating range and amplitude under the limit "
            "(full-model sweep)."
        )
    m = after.margin
    if m.met:
        parts.append(f"Hopf margin met: {m.achieved:.4g} >= {m.required:g} 1/s.")
    elif not S.margin_reachable:
        parts.append(
            f"Hopf margin not reachable in the box: best {S.margin_max.margin:.4g} 1/s "
            f"< required {m.required:g} 1/s (see margin_first); recommendation has "
            f"{m.achieved:.4g} 1/s."
        )
    else:
        parts.append(
            f"Hopf margin {m.achieved:.4g} 1/s below the required {m.required:g} "
            f"(it ranks after the goals before it in the priorities)."
        )
    parts.extend(S.notes)
    if cert.ok and cert.notes:
        parts.extend(cert.notes)
    return status, " ".join(parts)
