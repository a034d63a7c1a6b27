"""Re-verification reports of a design: full-model sweep metrics, Hopf points with sensitivities,
the friction-excluded margin and the stability report (folds of cycles, fold-based coexistence,
trigger threshold).

Hopf points come from :func:`dynamics.linear.find_hopf_points`, the margin from the one definition
in :mod:`dynamics.linear` (through :class:`~optimizer.linear_design.LinearDesign`), the stability
report from :func:`dynamics.analysis.run_analysis`.
"""

from __future__ import annotations

import math

import numpy as np

from dynamics.analysis import run_analysis
from dynamics.linear import MARGIN_TOL, OMEGA_MIN, find_hopf_points
from dynamics.model import Model
from dynamics.params import ParamSet
from dynamics.units import KMH

from .evaluate import NonlinearMetrics
from .linear_design import EigenPair, LinearDesign
from .result import (
    AmplitudeCurves,
    DesignReport,
    HopfInfo,
    HopfSpeedSensitivity,
    MarginInfo,
    Sensitivities,
    StabilitySummary,
    SweepGrid,
    ThresholdSummary,
)
from .space import DesignSpace

__all__ = [
    "hopf_points",
    "stability_summary",
    "design_report",
    "margin_info",
    "unstable_intervals_kmh",
    "sensitivities",
]


def _per_edge(space: DesignSpace, grad_si: np.ndarray) -> dict[str, float | None]:
    """Gradient per SI unit (m,) -> {edge name: per edge unit} (× the edge factor)."""
    out: dict[str, float | None] = {}
    for s, g in zip(space.specs, grad_si):
        out[s.edge_name] = float(g * s.edge_factor) if math.isfinite(g) else None
    return out


def hopf_points(
    model: Model,
    ps_d: ParamSet,
    lin: LinearDesign,
    space: DesignSpace,
    d: np.ndarray,
    v_max_kmh: float,
) -> list[HopfInfo]:
    """Hopf points of x = 0 in [1, v_max_kmh] km/h with lin's friction setting, and
    d(speed_kmh)/d(design) from the implicit-function theorem: dv_H = −σ_d / σ_v."""
    v_lo, v_hi = 1.0 * KMH, v_max_kmh * KMH
    out = []
    for hp in find_hopf_points(model, ps_d, v_lo, v_hi, friction=lin.friction):
        v, om, w = hp.speed, hp.omega, hp.eigenvector if hp.converged else None
        sens: dict[str, float | None] = {n: None for n in space.edge_names}
        if w is None:
            pairs = lin.shimmy_modes(d, v, band=0.0, limit=4)
            near = [p for p in pairs if abs(p.omega - om) < 1e-3 * max(1.0, om)]
            w = near[0].w if near else None
        if w is not None and om > OMEGA_MIN:
            try:
                g, gv = lin.eigen_sensitivity(d, EigenPair(v, 0.0, om, np.asarray(w)))
                if gv != 0:
                    sens = _per_edge(space, -g / gv / KMH)
            except np.linalg.LinAlgError:
                pass
        out.append(
            HopfInfo(v / KMH, om / (2 * math.pi), hp.direction, hp.kind, hp.first_lyapunov, sens)
        )
    return out


def unstable_intervals_kmh(speeds_kmh: np.ndarray, abscissa: np.ndarray) -> list[list[float]]:
    """Speed intervals [lo, hi] (km/h) where the abscissa (1/s) is positive; the ends are the
    zero crossings, interpolated linearly between grid speeds (the grid ends where it is
    positive there)."""
    v, a = np.asarray(speeds_kmh, dtype=float), np.asarray(abscissa, dtype=float)
    out: list[list[float]] = []
    start = float(v[0]) if a[0] > 0 else None
    for i in range(1, v.size):
        if (a[i - 1] > 0) == (a[i] > 0):
            continue
        cross = float(v[i - 1] + (v[i] - v[i - 1]) * a[i - 1] / (a[i - 1] - a[i]))
        if a[i] > 0:
            start = cross
        else:
            out.append([start, cross])  # type: ignore[list-item]
            start = None
    if start is not None:
        out.append([start, float(v[-1])])
    return out


def margin_info(
    lin: LinearDesign, d: np.ndarray, speeds_ms: np.ndarray, required: float
) -> MarginInfo:
    me = lin.margins(d, speeds_ms)
    ach = float(me.margin[0])
    return MarginInfo(
        ach,
        float(required),
        bool(ach >= required - MARGIN_TOL),
        float(me.worst_speed_kmh[0]),
        float(me.worst_frequency_hz[0]),
        [round(float(speeds_ms[0] / KMH), 9), round(float(speeds_ms[-1] / KMH), 9)],
        unstable_intervals_kmh(np.asarray(speeds_ms) / KMH, me.abscissa[0]),
    )


def sensitivities(
    lin: LinearDesign,
    space: DesignSpace,
    d: np.ndarray,
    speeds_ms: np.ndarray,
    hopf: list[HopfInfo],
) -> Sensitivities:
    """Margin gradient at the worst (speed, mode) (envelope theorem: dm/dd = −∂σ/∂d there) and
    the Hopf-speed gradients, per edge unit of each design variable."""
    me = lin.margins(d, speeds_ms)
    v = float(me.worst_speed_kmh[0]) * KMH
    pairs = lin.shimmy_modes(d, v, band=0.0, limit=1)
    margin = {n: None for n in space.edge_names}
    if pairs:
        g, _ = lin.eigen_sensitivity(d, pairs[0])
        margin = _per_edge(space, -g)
    return Sensitivities(
        margin_per_unit=margin,
        margin_worst_speed_kmh=float(me.worst_speed_kmh[0]),
        hopf_speed_kmh_per_unit=[
            HopfSpeedSensitivity(h.speed_kmh, h.direction, h.dspeed_kmh) for h in hopf
        ],
        units={s.edge_name: f"per {s.edge_unit or s.unit}" for s in space.specs},
        method="implicit-function theorem on J(d, v) w = λ w (CasADi exact Jacobians)",
    )


def stability_summary(
    model: Model, ps_d: ParamSet, lo_kmh: float, hi_kmh: float, fold_params: tuple[str, ...] = ()
) -> StabilitySummary:
    """The stability report (:func:`dynamics.analysis.run_analysis`) summarised (see
    :class:`StabilitySummary`), with fold curves in (speed, each of fold_params) when asked. A
    failed report is returned as data (status "failed", its reason)."""
    try:
        rep = run_analysis(model, ps_d, [lo_kmh, hi_kmh], fold_params=fold_params)
        return _from_analysis(rep, model)
    except Exception as exc:  # noqa: BLE001 - a failed analysis is reported as data
        return StabilitySummary(
            ok=False,
            message=f"stability report failed: {exc}",
            coexistence_kmh=None,
            folds_kmh=[],
            threshold=None,
            elapsed_s=None,
            source=None,
            status="failed",
        )


def _from_analysis(rep, model: Model) -> StabilitySummary:
    """Summary of a :class:`dynamics.analysis.AnalysisReport` (edge units already)."""
    rows = rep.trigger_threshold_deg
    threshold = None
    if rows:
        keys = [f"{w}_deg" for w in model.wheels]
        amp = [max(r[k] for k in keys if k in r) for r in rows]
        k = int(np.argmin(amp))
        v = [r["speed_kmh"] for r in rows]
        threshold = ThresholdSummary(float(amp[k]), float(v[k]), [float(min(v)), float(max(v))])
    return StabilitySummary(
        ok=rep.status == "ok",
        message=rep.message,
        coexistence_kmh=[[float(a), float(b)] for a, b in rep.coexistence_kmh],
        folds_kmh=[float(f) for f in rep.folds_kmh],
        threshold=threshold,
        elapsed_s=float(rep.wall_seconds),
        source="dynamics.analysis.run_analysis",
        status=rep.status,
        report=rep,
    )


def design_report(
    space: DesignSpace,
    d: np.ndarray,
    nl: NonlinearMetrics,
    margin: MarginInfo,
    hopf_ex: list[HopfInfo],
    hopf_in: list[HopfInfo],
    stab: StabilitySummary | None,
    goals: dict[str, bool],
    fidelity_step: float,
    excitations: tuple[float, ...],
) -> DesignReport:
    """Assemble a :class:`DesignReport` (edge units)."""
    sp = nl.speeds_kmh
    return DesignReport(
        design=space.edge(d),
        max_swing_deg=dict(nl.max_swing_deg),
        max_amplitude_deg=nl.amplitude_deg,
        protocol_coexistence_kmh=nl.coexistence_kmh,
        coexistence_length_kmh=nl.coexistence_length_kmh,
        over_limit_length_kmh=nl.over_limit_length_kmh,
        failed_cases=list(nl.failures),
        unconverged_cases=nl.unconverged,
        sweep=SweepGrid([sp[0], sp[-1], fidelity_step], list(excitations), nl.cases, nl.fidelity),
        hopf_points=hopf_ex,
        hopf_points_friction_included=hopf_in,
        margin=margin,
        fold_coexistence_kmh=None if stab is None else stab.coexistence_kmh,
        trigger_threshold_deg=None if stab is None else stab.threshold,
        stability_report=stab,
        goals=goals,
        distance=float(space.distance(d)[0]),
        amplitude_curves=AmplitudeCurves(
            list(sp), list(excitations), dict(getattr(nl, "axle_amplitude_deg", {}))
        ),
    )
