"""The stability report: one schema shared by the CLI and the service.

:func:`run_analysis` combines the linear stability of straight running (Hopf points with both
friction treatments, :mod:`dynamics.linear`) with the cycle branches, folds, coexistence
intervals and trigger threshold from continuation (:mod:`dynamics.continuation`), and converts
them to edge units (km/h, degrees). Numbers the analysis could not compute are None with a
message, never NaN.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field

import numpy as np

from . import continuation as cont
from . import linear
from .errors import ParameterError
from .explain import explain_analysis
from .metrics import intervals_from_mask
from .model import Model
from .params import ParamSet
from .units import KMH, edge_output

__all__ = [
    "AnalysisReport",
    "HopfPointReport",
    "CycleBranchReport",
    "CyclePointReport",
    "EquilibriumCurve",
    "SpecialPointReport",
    "FoldCurveReport",
    "FoldTipReport",
    "run_analysis",
    "report_from_dict",
]


@dataclass
class HopfPointReport:
    """A Hopf point of straight running: speed (km/h), frequency (Hz), friction treatment
    ("excluded": M = 0 in the linearisation; "included": smoothed law as is), direction as speed
    increases, first Lyapunov coefficient (1/rad², sign decides: < 0 supercritical) and kind."""

    speed_kmh: float
    frequency_hz: float
    friction: str
    direction: str
    first_lyapunov: float | None
    kind: str | None
    converged: bool
    message: str
    other_unstable: int | None = None


@dataclass
class CyclePointReport:
    """One limit cycle: speed (km/h), period (s), amplitude per wheel (deg, max |θ| over the
    cycle), largest non-trivial Floquet multiplier modulus, other outputs' amplitudes (units in
    ``AnalysisReport.output_units``)."""

    speed_kmh: float
    period_s: float
    amplitude_deg: dict[str, float]
    floquet_max_abs: float
    output_amplitude: dict[str, float] = field(default_factory=dict)


@dataclass
class CycleBranchReport:
    """A run of cycles of one stability along a continued branch (stable: every non-trivial
    Floquet multiplier inside the unit circle)."""

    stable: bool
    points: list[CyclePointReport]
    branch: int = 0


@dataclass
class EquilibriumCurve:
    """Straight running: largest real part of the Jacobian eigenvalues (1/s) vs speed (km/h)."""

    friction: str
    speeds_kmh: list[float]
    max_real_per_s: list[float]
    stable_kmh: list[list[float]]


@dataclass
class SpecialPointReport:
    """Bifurcation of cycles on a branch: LPC (fold), PD (period doubling), NS (torus)."""

    kind: str
    speed_kmh: float
    period_s: float
    floquet_max_abs: float
    refined: bool
    message: str


@dataclass
class FoldTipReport:
    """A special point of a fold curve: its turning point ("tip") with respect to the
    parameter, e.g. the smallest caster with coexisting cycles: value (edge unit), speed (km/h),
    period (s) of the cycle there; refined: located by Newton on the fold-of-the-fold system
    (False: estimated from the computed points, see message)."""

    kind: str
    value: float
    speed_kmh: float
    period_s: float
    refined: bool
    message: str


@dataclass
class FoldCurveReport:
    """Fold-of-cycles curve in (speed, parameter): boundary of the coexistence region, with its
    turning points as special points."""

    param: str
    unit: str
    speed_kmh: list[float]
    value: list[float]
    status: int  # 0 complete, 1 incomplete, 2 failed (continuation.STATUS_CODES)
    message: str
    special_points: list[FoldTipReport] = field(default_factory=list)


@dataclass
class AnalysisReport:
    """Stability report for one vehicle and adhesion set over a speed range (edge units)."""

    model: str
    mu: list[float]
    speed_range_kmh: list[float]
    hopf_points: list[HopfPointReport]
    equilibrium: list[EquilibriumCurve]
    cycle_branches: list[CycleBranchReport]
    folds_kmh: list[float]
    coexistence_kmh: list[list[float]]
    trigger_threshold_deg: list[dict[str, float]]
    special_points: list[SpecialPointReport]
    fold_curves: list[FoldCurveReport] = field(default_factory=list)
    output_units: dict[str, str] = field(default_factory=dict)
    branch_messages: list[str] = field(default_factory=list)
    status: str = "ok"
    message: str = ""
    parameters: dict[str, float] = field(default_factory=dict)
    wall_seconds: float = 0.0
    explanation: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return asdict(self)


def _finite(x: float | None) -> float | None:
    return float(x) if x is not None and math.isfinite(x) else None


def _hopf(points: list[linear.HopfPoint]) -> list[HopfPointReport]:
    return [
        HopfPointReport(
            h.speed_kmh,
            h.frequency_hz,
            h.friction,
            h.direction,
            _finite(h.first_lyapunov),
            h.kind,
            h.converged,
            h.message,
            h.other_unstable,
        )
        for h in points
    ]


def _cycle_point(model: Model, pt) -> CyclePointReport:
    nw = len(model.wheels)
    amp = np.asarray(pt.amplitude, dtype=float)
    wheels = {w: float(np.degrees(amp[i])) for i, w in enumerate(model.wheels)}
    other = {}
    for j, name in enumerate(model.output_names[nw:], start=nw):
        _, fac = edge_output(model.output_units.get(name, "-"))
        other[name] = float(amp[j] * fac)
    return CyclePointReport(
        float(pt.speed / KMH), float(pt.period_s), wheels, float(pt.floquet_max_abs), other
    )


def _split(model: Model, branch: cont.Branch, k: int) -> list[CycleBranchReport]:
    """Runs of equal stability; the junction point (a fold) belongs to both runs."""
    out: list[CycleBranchReport] = []
    pts = branch.points
    if not pts:
        return out
    segs = branch.segments()
    if not segs:
        return [CycleBranchReport(bool(pts[0].stable), [_cycle_point(model, pts[0])], k)]
    cur = CycleBranchReport(segs[0][2], [_cycle_point(model, pts[0])], k)
    for i, (_, _, st) in enumerate(segs):
        if st != cur.stable:
            out.append(cur)
            cur = CycleBranchReport(st, [_cycle_point(model, pts[i])], k)
        cur.points.append(_cycle_point(model, pts[i + 1]))
    out.append(cur)
    return out


def _curve(eq: linear.EquilibriumStability) -> EquilibriumCurve:
    """The report's equilibrium curve (km/h, 1/s) of one friction treatment."""
    kmh = (eq.speeds / KMH).tolist()
    sa = [float(a) for a in eq.max_real]
    return EquilibriumCurve(eq.friction, kmh, sa, intervals_from_mask(kmh, eq.max_real < 0))


def run_analysis(
    model: Model,
    ps: ParamSet,
    speeds_kmh: Sequence[float],
    mu: float | Sequence[float] | None = None,
    fold_params: Sequence[str] = (),
    progress: Callable[..., None] | None = None,
    n_probe: int = 12,
    on_continuation: Callable[[cont.StabilityReport], None] | None = None,
) -> AnalysisReport:
    """Stability report over [min(speeds_kmh), max(speeds_kmh)]; the speed list also sets the
    grid of the equilibrium curves. fold_params: parameters (edge names, or "mu") whose
    two-parameter fold curves (speed, parameter) to add, each with its turning points (found
    during the curve's run and refined by Newton on the fold-of-the-fold system, or estimated
    from the computed curve where that fails: :mod:`dynamics.continuation.tips`).
    progress(fraction, phase) is called with a phase text as the work proceeds.
    on_continuation(report) receives the continuation's report the branches come from (states,
    multipliers and scales for :mod:`dynamics.result_files`)."""
    t0 = time.perf_counter()
    speeds = np.asarray(sorted(float(v) for v in speeds_kmh))
    if speeds.size < 2 or not np.all(np.isfinite(speeds)) or speeds[0] < 0 or speeds[-1] > 400:
        raise ParameterError("speeds_kmh", "give at least two finite speeds in [0, 400] km/h")
    if speeds.size > 2000:
        raise ParameterError("speeds_kmh", f"{speeds.size} speeds exceed the cap of 2000")
    ps = model.with_adhesion(ps, mu)
    fold_names = []
    for name in fold_params:
        if name == "mu":
            fold_names.append(("mu", "mu", "-", 1.0))
        else:
            spec, factor = ps.resolve(name)
            fold_names.append((spec.name, spec.edge_name, spec.edge_unit or spec.unit, factor))
    lo, hi = speeds[0] * KMH, speeds[-1] * KMH
    step = progress or (lambda f, phase=None: None)
    mu_text = ", ".join(f"{m:g}" for m in sorted({ps.values[k] for k in model.adhesion_params}))
    step(0.0, "straight-running stability: eigenvalues and Hopf points")
    eqs = {
        fr: linear.equilibrium_stability(model, ps, lo, hi, friction=fr, speeds_ms=speeds * KMH)
        for fr in ("excluded", "included")
    }
    hopf = eqs["excluded"].hopf_points + eqs["included"].hopf_points
    eq_curves = [_curve(eqs[fr]) for fr in ("included", "excluded")]
    step(0.1, f"continuation at μ = {mu_text}: limit-cycle branches")
    rep = cont.stability_report(
        model, ps, max(lo, linear.HOPF_V_MIN), hi, equilibrium=eqs["included"], n_probe=n_probe
    )
    step(0.7 if fold_names else 1.0, "limit-cycle branches done")
    if on_continuation is not None:
        on_continuation(rep)
    branches: list[CycleBranchReport] = []
    for k, br in enumerate(rep.branches):
        branches += _split(model, br, k)
    thr: list[dict[str, float]] = []
    for seg_v, seg_a in rep.threshold.segments:  # (speed_kmh (k,), amplitude (k, ny) SI)
        for v, a in zip(np.asarray(seg_v), np.asarray(seg_a)):
            row = {"speed_kmh": float(v)}  # segments are in km/h already
            row.update({f"{w}_deg": float(np.degrees(a[i])) for i, w in enumerate(model.wheels)})
            thr.append(row)
    thr.sort(key=lambda r: r["speed_kmh"])
    special = [
        SpecialPointReport(
            s.kind,
            float(s.speed / KMH),
            float(s.period_s),
            float(s.floquet_max_abs),
            bool(s.refined),
            s.message,
        )
        for s in rep.special
    ]
    curves: list[FoldCurveReport] = []
    for i, (si, edge, unit, factor) in enumerate(fold_names):
        step(0.7 + 0.3 * i / len(fold_names), f"fold curve in (speed, {edge}) at μ = {mu_text}")
        for fc in cont.fold_curves(model, ps, si, lo, hi, report=rep):
            tips = [
                FoldTipReport(
                    t.kind,
                    float(t.value / factor),
                    float(t.speed / KMH),
                    float(t.period_s),
                    bool(t.refined),
                    t.message,
                )
                for t in fc.tips
            ]
            curves.append(
                FoldCurveReport(
                    edge,
                    unit,
                    [float(v) for v in fc.speed_kmh],
                    [float(q / factor) for q in fc.value],
                    cont.STATUS_CODES[fc.status],
                    fc.message,
                    tips,
                )
            )
        step(0.7 + 0.3 * (i + 1) / len(fold_names), f"fold curve in (speed, {edge}) done")
    units = {}
    for name in model.output_names[len(model.wheels) :]:
        units[name] = edge_output(model.output_units.get(name, "-"))[0]
    report = AnalysisReport(
        model=model.name,
        mu=[ps.values[k] for k in model.adhesion_params],
        speed_range_kmh=[float(speeds[0]), float(speeds[-1])],
        hopf_points=_hopf(hopf),
        equilibrium=eq_curves,
        cycle_branches=branches,
        folds_kmh=[float(v) for v in rep.folds_kmh],
        coexistence_kmh=[[float(a), float(b)] for a, b in rep.coexistence_kmh],
        trigger_threshold_deg=thr,
        special_points=special,
        fold_curves=curves,
        output_units=units,
        branch_messages=[br.message for br in rep.branches],
        status="ok" if rep.status == cont.BRANCH_COMPLETE else "partial",
        message=rep.message,
        parameters=ps.edge_dict(),
        wall_seconds=time.perf_counter() - t0,
    )
    report.explanation = explain_analysis(report)
    return report


def report_from_dict(data: dict) -> AnalysisReport:
    """An :class:`AnalysisReport` from its JSON form (``to_dict()``, a job's result)."""
    from .dataload import from_dict

    return from_dict(AnalysisReport, data)
