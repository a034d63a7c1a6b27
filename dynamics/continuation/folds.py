"""Two-parameter fold curves: the fold of cycles (LPC) continued in (speed, design parameter).

The minimally augmented system [shooting; g = 0] (:class:`.systems.FoldSystem`, g the
bordered-system test function of the shooting Jacobian) is continued by the engine of
:mod:`.pac` with the box [v_min, v_max] × [q_min, q_max] and the closed-curve rule. The curves
bound the region where several attractors coexist. Their tips (turning points in the parameter)
are detected during the run from the tangents and refined (:func:`.tips.curve_tips`). Speeds are
m/s, parameters SI.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..model import Model
from ..orbits import get_shooter, orbit_amplitude, orbit_scale
from ..params import ParamSet
from ..units import KMH
from .pac import Bound, CurveClosure, PacPoint, Strategy, correct, run_both_ways, tangent
from .report import stability_report
from .results import BRANCH_COMPLETE, BRANCH_FAILED, BRANCH_INCOMPLETE, FoldCurve, StabilityReport
from .settings import DEFAULT, TINY, ContinuationSettings
from .special import SpecialPoint
from .systems import CycleSystem, FoldSystem, ParamName, param_indices
from .tips import curve_tips

__all__ = ["continue_fold", "fold_curves", "edge_text"]

#: Keyword names of continue_fold's step control -> settings fields.
_FOLD_STEP_NAMES = {
    "ds": "fold_ds",
    "ds_min": "fold_ds_min",
    "ds_max": "fold_ds_max",
    "max_points": "fold_max_points",
}


def _param_range(model: Model, idx: list[int]) -> tuple[float, float]:
    """Common range (lo, hi) of the parameters (SI): the tightest of their specs' ranges."""
    return max(model.params[i].lo for i in idx), min(model.params[i].hi for i in idx)


class _FoldRun(Strategy):
    """One direction of a fold curve: box in (speed, parameter), closed-curve rule."""

    fresh_jacobian_after_remesh = True

    def __init__(
        self,
        bounds: tuple[Bound, Bound],
        label: str,
        closure: CurveClosure | None,
        edge: Callable[[float], str] | None = None,
    ) -> None:
        self.bounds = bounds
        self.label = label
        self.closure = closure
        self.edge = edge or (lambda q: f"{label} = {q:.4g}")
        self.iv, self.iq = bounds[0].index, bounds[1].index

    def stop(
        self, cur: PacPoint, new: PacPoint, pts: list[PacPoint], ds: float
    ) -> tuple[str, bool, bool] | None:
        if self.closure is not None and self.closure.closed(new.z, len(pts), ds):
            return "closed curve", True, True
        return None

    def lost(self, z: np.ndarray) -> str:
        return f"lost at v = {z[self.iv] / KMH:.2f} km/h, {self.edge(z[self.iq])}"

    def reached(self, k: int, value: float, pts: list[PacPoint]) -> str:
        where = ""
        if pts:
            z = pts[-1].z
            where = self.edge(z[self.iq]) if k == 0 else f"v = {z[self.iv] / KMH:.2f} km/h"
        name = "speed" if k == 0 else self.bounds[k].name
        return f"reached {name} boundary at {where}"


def edge_text(model: Model, param: ParamName) -> Callable[[float], str]:
    """q (SI) -> "caster_deg = 7.13 deg" in the edge name and unit of the parameter ("μ = 0.6"
    for the adhesion), for messages."""
    _, idx = param_indices(model, param)
    if param in ("mu", "adhesion"):
        return lambda q: f"μ = {q:.4g}"
    specs = [model.params[i] for i in idx]
    name = "+".join(s.edge_name for s in specs)
    unit = specs[0].edge_unit or specs[0].unit
    u = "" if unit in ("", "-") else f" {unit}"
    return lambda q: f"{name} = {specs[0].to_edge(q):.4g}{u}"


def _failed(label: str, model: Model, message: str) -> FoldCurve:
    """A fold curve whose start could not be computed."""
    none = np.zeros(0)
    return FoldCurve(
        label, none, none.copy(), none.copy(), np.zeros((0, model.ny)), BRANCH_FAILED, message
    )


def continue_fold(
    model: Model,
    ps: ParamSet,
    fold: SpecialPoint,
    param: ParamName,
    v_min: float,
    v_max: float,
    q_min: float | None = None,
    q_max: float | None = None,
    *,
    scale: np.ndarray | None = None,
    settings: ContinuationSettings = DEFAULT,
    **tuning: Any,
) -> FoldCurve:
    """Continue a fold of cycles (LPC) in (speed, param) with the minimally augmented system.

    param: SI parameter name, a list of names moved together, or "mu" (all adhesion
    coefficients). Ends at the speed range, the parameter range [q_min, q_max] (default: the
    specs' range), a closed curve, or when lost; the curve carries its tips. scale (nx,): state
    scales (default: from the fold's cycle). tuning: fields of ``settings`` to override; ds,
    ds_min, ds_max and max_points set the ``fold_*`` fields.
    """
    s = settings.with_(**{_FOLD_STEP_NAMES.get(k, k): v for k, v in tuning.items()})
    label, idx = param_indices(model, param)
    vals = {ps.values[model.params[i].name] for i in idx}
    if len(vals) != 1:
        raise ParameterError(label, "the grouped parameters must have one common value")
    q0 = vals.pop()
    spec_lo, spec_hi = _param_range(model, idx)
    lo = spec_lo if q_min is None else q_min
    hi = spec_hi if q_max is None else q_max
    sh = get_shooter(model)
    p = model.pvec(ps, fold.speed)
    if scale is None:
        _, X, _ = sh.trajectory(fold.x0, fold.period_s, p, sh.segments_for(fold.period_s))
        scale = orbit_scale(X)
    cyc = CycleSystem(model, ps, scale, fold.period_s, idx)
    qs = (hi - lo) / s.param_scale_divisions
    omega = cyc.weights(s, qs)
    z = cyc.z_of(fold.x0, fold.period_s, fold.speed, q0)
    cyc.reanchor(z)
    fs = FoldSystem.at(cyc, z, s)
    if fs is None:
        return _failed(label, model, "fold system: Jacobian failed at the start point")
    # polish the start on the fold with q fixed
    a = np.zeros(cyc.nz)
    a[-1] = 1.0
    z, _ = correct(fs, z, a, q0, None, s, max_iter=s.fold_start_max_iter)
    if z is None:
        return _failed(label, model, "start point: Newton on the fold system failed")
    iv, iq = cyc.nx + 1, cyc.nx + 2
    fs.reanchor(z)
    out = fs.jacobian(z)
    t0 = tangent(out[1], omega, None) if out is not None else None
    if t0 is None:
        return _failed(label, model, "start point: tangent failed")
    if t0[iq] < 0:
        t0 = -t0
    qname = "μ" if param in ("mu", "adhesion") else "+".join(model.params[i].edge_name for i in idx)
    bounds = (Bound(iv, v_min, v_max, "speed"), Bound(iq, lo, hi, qname))

    def strategy_for(forward: bool) -> _FoldRun:
        closure = CurveClosure(z, iv, iq, q0, qs, s) if forward else None
        return _FoldRun(bounds, label, closure, edge_text(model, param))

    up, down = run_both_ways(
        fs, PacPoint(z, t0, None), omega, strategy_for, s.fold_steps, s, J0=out[1]
    )
    run = [(p, -1.0) for p in (down.points if down else [])][::-1] + [(PacPoint(z, t0, None), 1.0)]
    run += [(p, 1.0) for p in up.points]
    zs = [p.z for p, _ in run]
    # the parameter's tangent component along the curve (the backward run's tangents point back)
    slope = np.array([sgn * p.t[iq] if p.t is not None else np.nan for p, sgn in run])
    per, amps = [], []
    for zz in zs:
        m_ = sh.segments_for(zz[cyc.nx])
        _, _, Y = sh.trajectory(cyc.x0(zz), zz[cyc.nx], cyc.p(zz), m_)
        amps.append(orbit_amplitude(Y)[0])
        per.append(zz[cyc.nx])
    zs_a = np.array(zs)
    edge_name = edge_text(model, param)(q0).split(" = ")[0]
    if down is None:
        msg, normal = up.message, up.normal
    else:
        msg = (
            f"towards smaller {edge_name}: {down.message}; towards larger {edge_name}: {up.message}"
        )
        normal = up.normal and down.normal
    curve = FoldCurve(
        label,
        zs_a[:, iv],
        zs_a[:, iq],
        np.array(per),
        np.array(amps),
        BRANCH_COMPLETE if normal else BRANCH_INCOMPLETE,
        msg,
        np.array([cyc.x0(zz) for zz in zs]),
        np.asarray(scale, float).copy(),
    )
    curve.tips = curve_tips(model, ps, curve, slope, s)
    return curve


def _on_curve(c: FoldCurve, v: float, q: float, qs: float, s: ContinuationSettings) -> bool:
    """True if (v, q) lies within curve_match_tol (v in speed_scale, q in units of qs) of the
    curve's polyline."""
    if c.speed.size < 2:
        return False
    P = np.column_stack([c.speed / s.speed_scale, c.value / qs])
    x = np.array([v / s.speed_scale, q / qs])
    a, d = P[:-1], P[1:] - P[:-1]
    f = np.clip(
        np.einsum("ij,ij->i", x - a, d) / np.maximum(np.einsum("ij,ij->i", d, d), TINY), 0.0, 1.0
    )
    return bool(np.min(np.linalg.norm(a + f[:, None] * d - x, axis=1)) < s.curve_match_tol)


def fold_curves(
    model: Model,
    ps: ParamSet,
    param: ParamName,
    v_min: float,
    v_max: float,
    *,
    settings: ContinuationSettings = DEFAULT,
    report: StabilityReport | None = None,
    q_min: float | None = None,
    q_max: float | None = None,
    **tuning: Any,
) -> list[FoldCurve]:
    """Fold-of-cycles curves in (speed, param) through every fold of the report's branches
    (computed if not given); a fold already on a computed curve is not continued again.
    q_min, q_max and tuning go to :func:`continue_fold`."""
    if report is None:
        report = stability_report(model, ps, v_min, v_max, settings=settings)
    curves: list[FoldCurve] = []
    _, idx = param_indices(model, param)
    q_now = float(ps.values[model.params[idx[0]].name])
    spec_lo, spec_hi = _param_range(model, idx)
    qs = (spec_hi - spec_lo) / settings.param_scale_divisions
    for br in report.branches:
        for sp in br.folds:
            if not sp.refined:
                continue
            if any(_on_curve(c, sp.speed, q_now, qs, settings) for c in curves):
                continue
            curves.append(
                continue_fold(
                    model,
                    ps,
                    sp,
                    param,
                    v_min,
                    v_max,
                    q_min,
                    q_max,
                    scale=br.scale,
                    settings=settings,
                    **tuning,
                )
            )
    return curves
