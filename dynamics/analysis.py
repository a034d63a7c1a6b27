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
from dataclasses import asdict, dataclass

import numpy as np

from . import continuation as cont
from . import linear
from .described import described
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

    speed_kmh: float = described("Speed of the Hopf point.", unit="km/h", example=7.47)
    frequency_hz: float = described(
        "Frequency of the critical eigenvalue pair.", unit="Hz", example=1.35
    )
    friction: str = described(
        "'excluded' (M = 0 in the linearisation) or 'included'.", example="excluded"
    )
    direction: str = described(
        "'stability_lost' or 'stability_regained' as speed increases.", example="stability_lost"
    )
    first_lyapunov: float | None = described(
        "First Lyapunov coefficient l1, over the SI state vector (< 0: supercritical); null if "
        "not computed.",
        unit="1/rad²",
        example=-0.0087,
    )
    kind: str | None = described(
        "'supercritical', 'subcritical', 'degenerate' or null.", example="supercritical"
    )
    converged: bool = described("Newton refinement converged (bool).", example=True)
    message: str = described(
        "Status of the refinement.", example="converged in 3 Newton iterations"
    )
    other_unstable: int | None = described(
        "Other eigenvalues with positive real part there (count); 0 means straight running "
        "itself changes stability.",
        example=0,
        default=None,
    )


@dataclass
class CyclePointReport:
    """One limit cycle: speed (km/h), period (s), amplitude per wheel (deg, max |θ| over the
    cycle), largest non-trivial Floquet multiplier modulus, other outputs' amplitudes (units in
    ``AnalysisReport.output_units``)."""

    speed_kmh: float = described("Speed of the cycle.", unit="km/h", example=65.0)
    period_s: float = described("Period of the cycle.", unit="s", example=0.498)
    amplitude_deg: dict[str, float] = described(
        "Wheel -> max |θ| on the cycle.", unit="deg", example={"theta1": 1.74}
    )
    floquet_max_abs: float = described(
        "Largest modulus of the non-trivial Floquet multipliers (> 1: unstable).", example=0.853
    )
    output_amplitude: dict[str, float] = described(
        "Other output -> amplitude on the cycle, unit in output_units.",
        example={"r": 3.6},
        default_factory=dict,
    )


@dataclass
class CycleBranchReport:
    """A run of cycles of one stability along a continued branch (stable: every non-trivial
    Floquet multiplier inside the unit circle)."""

    stable: bool = described(
        "All non-trivial Floquet multipliers inside the unit circle (bool).", example=True
    )
    points: list[CyclePointReport] = described("Cycles along the run, in branch order.")
    branch: int = described(
        "Index of the continued branch this run belongs to (count).", example=0, default=0
    )


@dataclass
class EquilibriumCurve:
    """Straight running: largest real part of the Jacobian eigenvalues (1/s) vs speed (km/h)."""

    friction: str = described("'included' or 'excluded' (M = 0).", example="included")
    speeds_kmh: list[float] = described("Speed grid.", unit="km/h", example=[1.0, 2.0])
    max_real_per_s: list[float] = described(
        "Largest real part of the Jacobian eigenvalues at x = 0.", unit="1/s", example=[-0.5, -0.4]
    )
    stable_kmh: list[list[float]] = described(
        "Speed intervals [lo, hi] where x = 0 is linearly stable.",
        unit="km/h",
        example=[[1.0, 120.0]],
    )


@dataclass
class SpecialPointReport:
    """Bifurcation of cycles on a branch: LPC (fold), PD (period doubling), NS (torus)."""

    kind: str = described(
        "'LPC' (fold of cycles), 'PD' (period doubling) or 'NS' (torus).", example="LPC"
    )
    speed_kmh: float = described("Speed of the bifurcation.", unit="km/h", example=71.87)
    period_s: float = described("Period of the cycle there.", unit="s", example=0.47)
    floquet_max_abs: float = described(
        "Largest non-trivial multiplier modulus (≈ 1 at a fold).", example=1.0
    )
    refined: bool = described(
        "Located by Newton on the bifurcation condition (bool).", example=True
    )
    message: str = described("Refinement note, empty when refined.", example="")


@dataclass
class FoldTipReport:
    """A special point of a fold curve: its turning point ("tip") with respect to the
    parameter, e.g. the smallest caster with coexisting cycles: value (edge unit), speed (km/h),
    period (s) of the cycle there; refined: located by Newton on the fold-of-the-fold system
    (False: estimated from the computed points, see message)."""

    kind: str = described("'tip': the curve turns back in the parameter.", example="tip")
    value: float = described(
        "Parameter value at the tip, edge unit of the curve's param.", example=0.74
    )
    speed_kmh: float = described("Speed of the tip.", unit="km/h", example=29.27)
    period_s: float = described("Period of the cycle there.", unit="s", example=0.42)
    refined: bool = described(
        "Located by Newton on the fold-of-the-fold system (bool); false: estimated from the "
        "computed points (see message).",
        example=False,
    )
    message: str = described(
        "How it was located.",
        example=(
            "estimated from the computed curve (parabola through 3 points); not refined by Newton"
        ),
    )


@dataclass
class FoldCurveReport:
    """Fold-of-cycles curve in (speed, parameter): boundary of the coexistence region, with its
    turning points as special points."""

    param: str = described(
        "Second parameter of the curve (edge name, or 'mu').", example="caster_deg"
    )
    unit: str = described("Edge unit of param.", example="deg")
    speed_kmh: list[float] = described(
        "Speeds along the curve.", unit="km/h", example=[11.0, 29.0, 71.9]
    )
    value: list[float] = described(
        "Parameter values along the curve, edge unit.", example=[2.5, 0.74, 2.5]
    )
    status: int = described("0 when both ends ended normally, else 1 (count).", example=0)
    message: str = described(
        "How the curve ended, in edge units.",
        example="towards larger caster_deg: reached speed boundary at caster_deg = 6.616 deg",
    )
    special_points: list[FoldTipReport] = described(
        "Turning points of the curve with respect to the parameter (kind 'tip'), e.g. the "
        "smallest caster with coexisting cycles, with their speed.",
        default_factory=list,
    )


@dataclass
class AnalysisReport:
    """Stability report for one vehicle and adhesion set over a speed range (edge units)."""

    model: str = described("Model analysed.", example="dual_axle_9dof")
    mu: list[float] = described(
        "Road adhesion used, one value per adhesion parameter (dimensionless).",
        example=[0.8, 0.8, 0.8, 0.8],
    )
    speed_range_kmh: list[float] = described(
        "[lo, hi] of the analysis.", unit="km/h", example=[1.0, 120.0]
    )
    hopf_points: list[HopfPointReport] = described(
        "Hopf points of straight running, friction excluded and included."
    )
    equilibrium: list[EquilibriumCurve] = described(
        "Largest real part of the eigenvalues at x = 0 vs speed, per friction treatment."
    )
    cycle_branches: list[CycleBranchReport] = described(
        "Runs of limit cycles of one stability along the continued branches (stable solid, "
        "unstable = trigger threshold)."
    )
    folds_kmh: list[float] = described(
        "Speeds of the folds of cycles (LPC).", unit="km/h", example=[10.95, 71.87]
    )
    coexistence_kmh: list[list[float]] = described(
        "Speed intervals [lo, hi] where more than one attractor exists, from the branches "
        "(independent of any excitation).",
        unit="km/h",
        example=[[10.95, 71.87]],
    )
    trigger_threshold_deg: list[dict[str, float]] = described(
        "Unstable-cycle amplitude per wheel vs speed: the smallest disturbance that triggers "
        "shimmy. Keys speed_kmh (km/h) and <wheel>_deg (deg).",
        example=[{"speed_kmh": 65.0, "theta1_deg": 0.94}],
    )
    special_points: list[SpecialPointReport] = described(
        "Bifurcations of cycles on the branches (LPC fold, PD, NS)."
    )
    fold_curves: list[FoldCurveReport] = described(
        "Two-parameter fold curves (speed, parameter): boundary of the coexistence region.",
        default_factory=list,
    )
    output_units: dict[str, str] = described(
        "Edge unit of each non-wheel output in output_amplitude.",
        example={"r": "deg/s", "a_y": "m/s^2"},
        default_factory=dict,
    )
    branch_messages: list[str] = described(
        "How each continued branch ended.", example=["closed loop (isola)"], default_factory=list
    )
    status: str = described(
        "'ok', or 'partial' when a branch or a probe's cycle was lost, so a cycle may be missing "
        "(see message).",
        example="ok",
        default="ok",
    )
    message: str = described(
        "Summary of the branch search.",
        example="branch seeded at 13.8 km/h: closed loop",
        default="",
    )
    parameters: dict[str, float] = described(
        "All parameter values used, by edge name in edge units.",
        example={"caster_deg": 2.5},
        default_factory=dict,
    )
    wall_seconds: float = described(
        "Wall-clock time of the analysis.", unit="s", example=2.3, default=0.0
    )
    explanation: list[str] = described(
        "The report in plain sentences for engineers (stability of straight running with and "
        "without friction, the cycles, coexistence, trigger).",
        example=[
            "Straight running (kingpin friction included) is stable at every speed from 1 to "
            "120 km/h."
        ],
        default_factory=list,
    )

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
