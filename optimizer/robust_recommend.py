"""Public entry point of robust design: one design for the whole uncertain box, certified by its
distance to the critical manifold and audited by brute force.

``recommend_robust(model, ps, box, ...)`` runs the search of :mod:`.robust_search`, traces the
critical manifold through the closest point (two uncertain parameters: for plots), re-verifies
the design at the box centre with the per-μ design's reports (``before`` / ``after``, as
:mod:`.recommend` makes them), computes the per-μ recommendation at the top of the adhesion range
(the nominal per-μ design) and audits both designs over the box (:mod:`.audit`). The result is a
:class:`~.result.Recommendation` with ``robust`` set: the per-μ keys plus ``robust``.
Infeasibility is reported (status and message), never raised.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from dynamics.continuation.critical import trace_manifold
from dynamics.continuation.pac import Bound
from dynamics.continuation.settings import DEFAULT, ContinuationSettings
from dynamics.continuation.tips import TIP
from dynamics.linear import spectral_abscissa
from dynamics.model import Model
from dynamics.params import ParamSet
from dynamics.runners import ChunkRunner
from dynamics.units import KMH

from .audit import AUDIT_SAMPLES, AuditResult, run_audit
from .linear_design import LinearDesign
from .normal_vector import critical_system
from .options import RecommendOptions, check_speeds, make_options
from .recommend import candidate_report, margin_definition, recommend_case
from .result import EvaluationCounts, HopfMarginResult, Recommendation, SolverRun
from .robust_result import (
    BoxParameter,
    ClosestCritical,
    DesignStep,
    FrictionIncludedCheck,
    HopfInBox,
    ManifoldNormal,
    ManifoldTrace,
    NlpInfo,
    NominalAudit,
    PerMu,
    RobustResult,
)
from .robust_search import DistanceEval, RobustSearch
from .search import CaseSearch
from .space import build_space
from .stages import StageClock
from .uncertainty import UncertainBox
from .verify import sensitivities

__all__ = ["recommend_robust", "ROBUST_STATUSES"]

#: Statuses of a robust recommendation.
ROBUST_STATUSES = ("ok", "nominal_ok", "distance_unreachable", "audit_failed", "no_critical_point")
#: Points per direction of the traced critical manifold (plots).
TRACE_POINTS = 25
#: The traced manifold stays within this many half-widths of the box centre.
TRACE_EXTENT = 2.5


def _centre_case(model: Model, ps: ParamSet, box: UncertainBox) -> tuple[ParamSet, list[float]]:
    """ps at the box centre and its adhesion values per adhesion parameter."""
    ps_c = box.apply(ps, box.centre)
    return ps_c, [float(ps_c.values[n]) for n in model.adhesion_params]


def _top_mu(model: Model, ps_c: ParamSet, box: UncertainBox) -> list[float]:
    """Adhesion per adhesion parameter at the top of the adhesion range(s)."""
    out = {n: ps_c.values[n] for n in model.adhesion_params}
    for p in box.params:
        if p.source == "mu_range":
            out.update({n: p.hi for n in p.names})
    return [float(out[n]) for n in model.adhesion_params]


def _closest(box: UncertainBox, ev: DistanceEval) -> ClosestCritical | None:
    cp = ev.closest
    if cp is None:
        return None
    return ClosestCritical(
        kind=cp.kind,
        parameters=box.edge(cp.alpha),
        scaled={k: float(v) for k, v in zip(box.labels, cp.s)},
        speed_kmh=cp.speed / KMH,
        period_s=cp.period_s,
        frequency_hz=1.0 / cp.period_s if cp.period_s > 0 else None,
        critical=cp.critical,
        side_known=cp.side_known,
        kkt_angle_deg=cp.kkt_angle_deg,
        nlp=NlpInfo(solver="ipopt", status=cp.nlp_status, iterations=cp.iterations),
        message=cp.message,
    )


def _normal(box: UncertainBox, ev: DistanceEval) -> ManifoldNormal | None:
    cp = ev.closest
    if cp is None:
        return None
    # unscaled: the normal's components per edge unit of each parameter, normalised
    per_edge = np.array([n * p.factor for n, p in zip(cp.normal, box.params)])
    per_edge = per_edge / np.linalg.norm(per_edge)
    return ManifoldNormal(
        scaled={k: float(v) for k, v in zip(box.labels, cp.normal_scaled)},
        unscaled={k: float(v) for k, v in zip(box.labels, per_edge)},
        units={p.label: f"per {p.unit}" if p.unit != "-" else "-" for p in box.params},
        points_to="coexistence",
    )


def _gradient_dict(space, ev: DistanceEval) -> dict[str, float] | None:
    if ev.grad_u is None:
        return None
    g_si = ev.grad_u / space.width
    return {s.edge_name: float(g * s.edge_factor) for s, g in zip(space.specs, g_si)}


def _trace(
    model: Model, ps_d: ParamSet, box: UncertainBox, ev: DistanceEval, speeds, settings
) -> ManifoldTrace | None:
    """The critical curve through the closest point (two uncertain parameters), scaled."""
    cp = ev.closest
    if cp is None or box.dim != 2:
        return None
    sys_, y0, ia_s = critical_system(model, ps_d, box, cp.kind, cp, cp.scale, settings)
    if sys_ is None:
        return None
    nx = model.nx
    ia = ia_s.start
    lo = box.centre - TRACE_EXTENT * box.half
    hi = box.centre + TRACE_EXTENT * box.half
    specs = {s.name: s for s in model.params}
    bounds = []
    for j, p in enumerate(box.params):
        a = max(lo[j], max(specs[n].lo for n in p.names))
        b = min(hi[j], min(specs[n].hi for n in p.names))
        bounds.append(Bound(ia + j, a, b, p.label))
    if cp.kind == TIP:
        bounds.append(Bound(nx + 1, speeds[0], speeds[1], "speed"))
    pts, msg = trace_manifold(sys_, y0, bounds, box.half / 10.0, settings, TRACE_POINTS)
    s = box.to_scaled(pts[:, ia : ia + 2])
    sp = pts[:, nx + 1] / KMH if cp.kind == TIP else np.full(len(pts), cp.speed / KMH)
    return ManifoldTrace(kind=cp.kind, scaled=s.tolist(), speed_kmh=sp.tolist(), message=msg)


def _hopf_in_box(model: Model, ps_d: ParamSet, box: UncertainBox, lo_kmh, hi_kmh) -> HopfInBox:
    """Friction-included straight-running stability at the centre and corners of the box."""
    vs = np.linspace(lo_kmh, hi_kmh, 40) * KMH
    worst = -math.inf
    unstable = []
    for a in [box.centre, *box.corners()]:
        ab = spectral_abscissa(model, box.apply(ps_d, a), vs, "included")
        worst = max(worst, float(np.max(ab)))
        if np.max(ab) > 0:
            unstable.append(box.edge(a))
    return HopfInBox(
        friction_included=FrictionIncludedCheck(
            max_real_per_s=worst,
            unstable_points=unstable,
            checked="box centre and corners, 40 speeds",
            exists=bool(unstable),
        ),
        friction_excluded="see after.hopf_points (reported as today)",
    )


def recommend_robust(
    model: Model,
    ps: ParamSet,
    box: UncertainBox,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    speeds_kmh: Sequence[float] = (5.0, 100.0),
    options: RecommendOptions | Mapping | None = None,
    progress: Callable[[float], None] | None = None,
    seed: int = 0,
    runner: ChunkRunner | None = None,
    audit_samples: int = AUDIT_SAMPLES,
    settings: ContinuationSettings = DEFAULT,
    nominal_design: Mapping[str, float] | None = None,
) -> Recommendation:
    """Robust recommendation over the uncertain box (see the module docstring).

    bounds, speeds_kmh, options, seed: as :func:`optimizer.recommend`. runner: chunk runner of
    the audits (default :func:`dynamics.runners.get_runner`). audit_samples: Sobol samples per
    audit. nominal_design: the per-μ design to audit beside (edge values; default: the per-μ
    recommendation at the top of the adhesion range, computed here). progress(fraction).
    Raises BoundsError/OptionError/ParameterError for invalid input before any work.
    """
    t0 = time.perf_counter()
    opts = make_options(options)
    lo, hi = check_speeds(speeds_kmh)
    ps_c, mu_c = _centre_case(model, ps, box)
    space = build_space(model, ps_c, bounds, opts.weights, opts.min_caster_deg)
    prog = progress or (lambda f: None)
    clock = StageClock(prog)
    stage, lap = clock.seconds, clock.lap
    calls = [0]

    def tick() -> None:  # the search's length is not known: approach 0.35
        calls[0] += 1
        prog(0.35 * (1.0 - math.exp(-calls[0] / 30.0)))

    R = RobustSearch(model, ps, box, space, (lo, hi), settings, tick)
    need = box.required_distance
    if opts.priorities[0] == "closeness":
        ev = R.evaluate(np.clip(space.scaled_nominal, space.scaled_floor, 1.0))
        reached, limiting = ev.distance >= need, []
    else:
        ev, reached, limiting = R.design(need)
    lap("search", 0.35)
    d = ev.d
    ps_d = space.apply(ps, d)
    trace = _trace(model, ps_d, box, ev, (lo * KMH, hi * KMH), settings)
    lap("manifold", 0.4)
    if nominal_design is None:
        top = _top_mu(model, ps_c, box)
        rec_mu = recommend_case(model, ps_c, top, bounds, (lo, hi), opts, None, seed)
        nominal_design = rec_mu.recommended
        nominal_src = PerMu(mu=top, status=rec_mu.status, source="optimizer.recommend")
    else:
        nominal_src = PerMu(mu=None, status=None, source="given")
    d_nom = space.from_edge(nominal_design)
    lap("nominal_per_mu", 0.55)
    S = CaseSearch(model, ps_c, space, opts, (lo, hi), seed)
    lin_in = LinearDesign(model, ps_c, space, friction="included")
    after_c, before_c = S.run(
        np.array([d, space.nominal]), ["after", "before"], opts.verify, screen=False
    )
    rep_after = candidate_report(S, after_c, S.stability(d), lin_in)
    rep_before = candidate_report(S, before_c, S.stability(space.nominal), lin_in)
    lap("reports", 0.65)

    def sub(a: float, b: float) -> Callable[[float], None]:
        return lambda f: prog(a + (b - a) * max(0.0, min(1.0, f)))

    audit_kw = dict(
        amplitude_limit_deg=opts.amplitude_limit_deg,
        excitations_deg=opts.verify.excitations_deg,
        n_samples=audit_samples,
        seed=seed,
        runner=runner,
    )
    audit = run_audit(
        model, ps_d, box, (lo, hi), space.edge(d), progress=sub(0.65, 0.82), **audit_kw
    )
    lap("audit", 0.82)
    ps_n = space.apply(ps, d_nom)
    nom_audit = run_audit(
        model, ps_n, box, (lo, hi), space.edge(d_nom), progress=sub(0.82, 0.99), **audit_kw
    )
    lap("nominal_audit", 0.99)
    hopf = _hopf_in_box(model, ps_d, box, lo, hi)
    status, message = _status(R, ev, reached, limiting, audit, nom_audit, need, opts)
    robust = RobustResult(
        box={k: BoxParameter(**v) for k, v in box.to_dict().items()},
        required_distance=need,
        distance=ev.distance if math.isfinite(ev.distance) else None,
        met=bool(reached),
        closest_critical=_closest(box, ev),
        normal=_normal(box, ev),
        distance_gradient=_gradient_dict(space, ev),
        limiting=limiting,
        manifold=trace,
        audit=audit,
        nominal_audit=NominalAudit(**vars(nom_audit), per_mu=nominal_src),
        hopf=hopf,
        design_path=[
            DesignStep(
                design=space.edge(e.d),
                distance=e.distance if math.isfinite(e.distance) else None,
            )
            for e in R.evals
        ],
        method=(
            "closest critical point: IPOPT (CasADi) on the tip / edge-fold augmented system; "
            "design: SLSQP on the weighted L1 change, l >= sqrt(n) (+buffer)"
        ),
        status=status,
        message=message,
    )
    sens = sensitivities(S.lin, space, d, S.check_v, rep_after.hopf_points)
    rec, nom = space.edge(d), space.edge(space.nominal)
    goals = dict(rep_after.goals)
    goals["robust_distance"] = bool(reached)
    goals["audit_clean"] = audit.shimmy == 0 and audit.coexistence == 0
    m = rep_after.margin
    return Recommendation(
        model=model.name,
        mu=mu_c,
        speeds_kmh=[lo, hi],
        design_variables=list(space.edge_names),
        bounds=space.bounds_edge(),
        nominal=nom,
        recommended=rec,
        change={k: rec[k] - nom[k] for k in rec},
        distance=float(space.distance(d)[0]),
        before=rep_before,
        after=rep_after,
        hopf_margin=HopfMarginResult(
            m.achieved,
            m.required,
            m.met,
            m.met,
            m.achieved,
            m.speeds_kmh,
            False,
            nominal=rep_before.margin.achieved,
            definition=margin_definition(rep_after, (lo, hi), opts),
        ),
        margin_first=None,
        sensitivities=sens,
        local_check=[],
        samples=[],
        pareto=[],
        goals=goals,
        priorities=list(opts.priorities),
        status=status,
        message=message,
        solvers=[
            SolverRun(
                "ipopt",
                "closest critical point",
                "see robust.closest_critical",
                ev.closest is not None,
                R.nlp_iterations,
                0.0,
                f"{R.nlp_solves} solves",
            ),
            SolverRun(
                "slsqp",
                "robust design",
                "; ".join(R.notes) or "not run",
                bool(reached),
                len(R.evals),
                stage.get("search", 0.0),
            ),
        ],
        model_evaluations=audit.cases + nom_audit.cases + S.ev.cases,
        evaluation_counts=EvaluationCounts(
            simulated_cases=audit.cases + nom_audit.cases + S.ev.cases,
            simulated_designs=S.ev.designs,
            simulated_seconds=S.ev.simulated_s,
            linearisations=S.lin.evaluations + lin_in.evaluations,
            samples=audit.samples + nom_audit.samples,
            stage_seconds=stage,
            distance_evaluations=len(R.evals),
            seeks=R.seeks,
            nlp_solves=R.nlp_solves,
        ),
        options=opts,
        seed=int(seed),
        wall_seconds=time.perf_counter() - t0,
        robust=robust,
    )


def _status(
    R: RobustSearch,
    ev: DistanceEval,
    reached: bool,
    limiting: list[str],
    audit: AuditResult,
    nom: AuditResult,
    need: float,
    opts: RecommendOptions,
) -> tuple[str, str]:
    """Status code and a plain-language message."""
    sp = R.space
    clean_audit = audit.shimmy == 0 and audit.coexistence == 0
    parts = []
    if ev.closest is None:
        status = "no_critical_point"
        parts.append(
            "No fold of cycles was found at the box centre or corners, so no critical "
            "manifold and no certified distance: the audit alone speaks for the design."
        )
    elif not reached:
        status = "distance_unreachable"
        lim = ", ".join(limiting) or "no single variable (a local maximum inside the box)"
        parts.append(
            f"No design in the box reaches the distance {need:.4g}: the best found is "
            f"{ev.distance:.4g}, limited by {lim}."
        )
    elif not clean_audit:
        status = "audit_failed"
        parts.append(
            f"Distance {ev.distance:.4g} >= {need:.4g}, but the audit found {audit.shimmy} "
            f"shimmy and {audit.coexistence} coexistence points: a critical region the "
            "search did not see."
        )
    elif np.allclose(ev.d, sp.clip(sp.nominal)):
        status = "nominal_ok"
        parts.append(f"The nominal design already has distance {ev.distance:.4g} >= {need:.4g}.")
    else:
        status = "ok"
        parts.append(
            f"Distance {ev.distance:.4g} >= {need:.4g} (the box's circumscribing sphere) "
            "closest to nominal."
        )
    if ev.closest is not None:
        cp = ev.closest
        parts.append(
            f"Closest critical point: {cp.kind} at "
            + ", ".join(f"{k} = {v:.4g}" for k, v in R.box.edge(cp.alpha).items())
            + f", {cp.speed / KMH:.3g} km/h."
        )
    parts.append(
        f"Audit: {audit.shimmy} shimmy / {audit.coexistence} coexistence of "
        f"{audit.samples + audit.corner_points} points; nominal per-mu design: {nom.shimmy} / "
        f"{nom.coexistence}."
    )
    if opts.priorities[0] == "closeness":
        parts.append("Closeness ranks first: the nominal design is kept.")
    return status, " ".join(parts)
