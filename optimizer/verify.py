"""Re-verification reports of a design: full-model sweep metrics, Hopf points with sensitivities,
the friction-excluded margin and (when the dynamics package provides it) the stability report
with folds of cycles, fold-based coexistence and the trigger threshold.

Colleagues' modules are used where present: :func:`dynamics.linear.find_hopf_points` for Hopf
points and the stability report :func:`dynamics.analysis.run_analysis` (or, without it,
:func:`dynamics.continuation.stability_report`) for folds, fold-based coexistence and the
trigger threshold (:func:`stability_summary`). Without them, a grid scan of the batched spectrum
gives the Hopf points and the fold fields are None.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.optimize import brentq

from dynamics.model import Model
from dynamics.params import ParamSet
from dynamics.units import KMH

from .evaluate import NonlinearMetrics
from .linear import MARGIN_TOL, OMEGA_MIN, EigenPair, LinearDesign
from .result import DesignReport, HopfInfo, MarginInfo
from .space import DesignSpace

__all__ = ["hopf_points", "stability_summary", "design_report", "margin_info", "sensitivities"]


def _per_edge(space: DesignSpace, grad_si: np.ndarray) -> dict[str, float | None]:
    """Gradient per SI unit (m,) -> {edge name: per edge unit} (× the edge factor)."""
    out: dict[str, float | None] = {}
    for s, g in zip(space.specs, grad_si):
        out[s.edge_name] = float(g * s.edge_factor) if math.isfinite(g) else None
    return out


def _scan_hopf(lin: LinearDesign, d: np.ndarray, v_lo: float, v_hi: float) -> list[tuple]:
    """Fallback: sign changes of the shimmy-mode abscissa on a grid, refined by Brent."""
    vs = np.linspace(v_lo, v_hi, 201)
    a = lin.margins(d, vs).abscissa[0]

    def f(v: float) -> float:
        return float(lin.margins(d, np.array([v])).abscissa[0, 0])

    out = []
    for k in range(vs.size - 1):
        if a[k] * a[k + 1] < 0:
            v = brentq(f, vs[k], vs[k + 1], xtol=1e-10)
            pairs = lin.shimmy_modes(d, v, band=0.0, limit=1)
            om = pairs[0].omega if pairs else 0.0
            lost = a[k + 1] > a[k]
            out.append(
                (
                    v,
                    om,
                    "stability_lost" if lost else "stability_regained",
                    None,
                    None,
                    pairs[0].w if pairs else None,
                )
            )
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
    raw: list[tuple] = []
    try:
        from dynamics.linear import find_hopf_points
    except ImportError:  # colleague's module absent: own scan
        raw = _scan_hopf(lin, d, v_lo, v_hi)
    else:
        for hp in find_hopf_points(model, ps_d, v_lo, v_hi, friction=lin.friction):
            raw.append(
                (
                    hp.speed,
                    hp.omega,
                    hp.direction,
                    hp.kind,
                    hp.first_lyapunov,
                    hp.eigenvector if hp.converged else None,
                )
            )
    out = []
    for v, om, direction, kind, l1, w in raw:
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
        out.append(HopfInfo(v / KMH, om / (2 * math.pi), direction, kind, l1, sens))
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
    )


def sensitivities(
    lin: LinearDesign,
    space: DesignSpace,
    d: np.ndarray,
    speeds_ms: np.ndarray,
    hopf: list[HopfInfo],
) -> dict[str, Any]:
    """Margin gradient at the worst (speed, mode) (envelope theorem: dm/dd = −∂σ/∂d there) and
    the Hopf-speed gradients, per edge unit of each design variable."""
    me = lin.margins(d, speeds_ms)
    v = float(me.worst_speed_kmh[0]) * KMH
    pairs = lin.shimmy_modes(d, v, band=0.0, limit=1)
    margin = {n: None for n in space.edge_names}
    if pairs:
        g, _ = lin.eigen_sensitivity(d, pairs[0])
        margin = _per_edge(space, -g)
    return {
        "margin_per_unit": margin,
        "margin_worst_speed_kmh": float(me.worst_speed_kmh[0]),
        "hopf_speed_kmh_per_unit": [
            {"speed_kmh": h.speed_kmh, "direction": h.direction, "per_unit": h.dspeed_kmh}
            for h in hopf
        ],
        "units": {s.edge_name: f"per {s.edge_unit or s.unit}" for s in space.specs},
        "method": "implicit-function theorem on J(d, v) w = λ w (CasADi exact Jacobians)",
    }


def stability_summary(
    model: Model, ps_d: ParamSet, lo_kmh: float, hi_kmh: float
) -> dict[str, Any] | None:
    """Folds-of-cycles stability report summarised, or None if the dynamics package has none.

    Uses :func:`dynamics.analysis.run_analysis` (the project's stability report) when present,
    else :func:`dynamics.continuation.stability_report`. Keys: ok, message, coexistence_kmh
    ([[lo, hi]] km/h with more than one attractor), folds_kmh, threshold ({min_deg, at_speed_kmh,
    speeds_kmh}: smallest trigger amplitude, max over wheels, or None), elapsed_s, source.
    """
    try:
        from dynamics.analysis import run_analysis
    except ImportError:
        run_analysis = None
    try:
        if run_analysis is not None:
            return _from_analysis(run_analysis(model, ps_d, [lo_kmh, hi_kmh]), model)
        from dynamics.continuation import stability_report
    except ImportError:
        return None
    except Exception as exc:  # noqa: BLE001 - a failed analysis is reported as data
        return _failed(exc)
    try:
        rep = stability_report(model, ps_d, lo_kmh * KMH, hi_kmh * KMH)
    except Exception as exc:  # noqa: BLE001
        return _failed(exc)
    nw = len(model.wheels)
    best = None
    for v, a in rep.threshold.segments:
        amp = np.degrees(np.max(a[:, :nw], axis=1))
        k = int(np.argmin(amp))
        if best is None or amp[k] < best[0]:
            best = (float(amp[k]), float(v[k]), [float(v[0]), float(v[-1])])
    return {
        "ok": rep.status == 0,
        "message": rep.message,
        "coexistence_kmh": [[float(a), float(b)] for a, b in rep.coexistence_kmh],
        "folds_kmh": [float(f) for f in rep.folds_kmh],
        "threshold": _threshold(best),
        "elapsed_s": float(rep.elapsed_s),
        "source": "dynamics.continuation.stability_report",
    }


def _threshold(best: tuple | None) -> dict[str, Any] | None:
    if best is None:
        return None
    return {"min_deg": best[0], "at_speed_kmh": best[1], "speeds_kmh": best[2]}


def _failed(exc: Exception) -> dict[str, Any]:
    return {
        "ok": False,
        "message": f"stability report failed: {exc}",
        "coexistence_kmh": None,
        "folds_kmh": [],
        "threshold": None,
        "elapsed_s": None,
        "source": None,
    }


def _from_analysis(rep, model: Model) -> dict[str, Any]:
    """Summary of a :class:`dynamics.analysis.AnalysisReport` (edge units already)."""
    rows = rep.trigger_threshold_deg
    best = None
    if rows:
        keys = [f"{w}_deg" for w in model.wheels]
        amp = [max(r[k] for k in keys if k in r) for r in rows]
        k = int(np.argmin(amp))
        v = [r["speed_kmh"] for r in rows]
        best = (float(amp[k]), float(v[k]), [float(min(v)), float(max(v))])
    return {
        "ok": rep.status == "ok",
        "message": rep.message,
        "coexistence_kmh": [[float(a), float(b)] for a, b in rep.coexistence_kmh],
        "folds_kmh": [float(f) for f in rep.folds_kmh],
        "threshold": _threshold(best),
        "elapsed_s": float(rep.wall_seconds),
        "source": "dynamics.analysis.run_analysis",
    }


def design_report(
    space: DesignSpace,
    d: np.ndarray,
    nl: NonlinearMetrics,
    margin: MarginInfo,
    hopf_ex: list[HopfInfo],
    hopf_in: list[HopfInfo],
    stab: dict[str, Any] | None,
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
        sweep={
            "speeds_kmh": [sp[0], sp[-1], fidelity_step],
            "excitations_deg": list(excitations),
            "cases": nl.cases,
            "fidelity": nl.fidelity,
        },
        hopf_points=hopf_ex,
        hopf_points_friction_included=hopf_in,
        margin=margin,
        fold_coexistence_kmh=None if stab is None else stab.get("coexistence_kmh"),
        trigger_threshold_deg=None if stab is None else stab.get("threshold"),
        stability_report=stab,
        goals=goals,
        distance=float(space.distance(d)[0]),
    )
