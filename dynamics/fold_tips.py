"""Turning points ("tips") of two-parameter fold curves: where the fold-of-cycles curve in
(speed, parameter) turns back with respect to the parameter, e.g. the smallest caster at which
several attractors coexist. There the curve has a fold of its own (a fold of the fold with
respect to the second parameter), so its lowest *computed* point is not the tip.

:func:`fold_curve_tips` finds the interior turning points of a computed curve and hands each to
a refiner with the signature ``refine_tip(model, ps, curve, index=k) -> TipPoint``: Newton on
the fold-of-the-fold system, :func:`dynamics.continuation.tips.refine_tip`, which
:func:`dynamics.analysis.run_analysis` uses by default. Without one, or where Newton does not
converge, :func:`interpolated_tip` estimates the tip from the computed points (a parabola
through the three points around the turn) and says so (``converged`` False).
Speeds are m/s, parameter values SI, as in :class:`~dynamics.continuation.FoldCurve`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .continuation import FoldCurve
from .model import Model
from .params import ParamSet

__all__ = ["TipPoint", "TipRefiner", "turning_indices", "interpolated_tip", "fold_curve_tips"]


@dataclass
class TipPoint:
    """A turning point of a fold curve: param (its label), value (SI), speed (m/s), period (s)
    of the cycle there; converged: located by Newton on the fold-of-the-fold system (False:
    estimated from the computed points); message: how it was located."""

    param: str
    value: float
    speed: float
    period_s: float
    converged: bool
    message: str


#: ``refine_tip(model, ps, curve, index=k) -> TipPoint``: k is the computed point nearest the tip.
TipRefiner = Callable[..., TipPoint]


def turning_indices(curve: FoldCurve) -> list[int]:
    """Interior indices of the computed curve where the parameter value turns (a strict local
    minimum or maximum along the curve); the ends are boundaries, not tips."""
    q = np.asarray(curve.value, dtype=float)
    if q.size < 3:
        return []
    dq = np.diff(q)
    out = []
    for i in range(1, q.size - 1):
        if dq[i - 1] * dq[i] < 0:
            out.append(i)
    return out


def interpolated_tip(model: Model, ps: ParamSet, curve: FoldCurve, index: int) -> TipPoint:
    """The tip estimated from the computed points around ``index``: the vertex of the parabola
    q(v) through the three points (q has an extremum in v there); the computed point itself
    when the parabola is degenerate."""
    v = np.asarray(curve.speed[index - 1 : index + 2], dtype=float)
    q = np.asarray(curve.value[index - 1 : index + 2], dtype=float)
    T = np.asarray(curve.period_s[index - 1 : index + 2], dtype=float)
    note = "estimated from the computed curve (parabola through 3 points); not refined by Newton"
    try:
        a, b, c = np.polyfit(v, q, 2)
    except (np.linalg.LinAlgError, ValueError):
        a = 0.0
    if a == 0 or not np.isfinite(a) or np.ptp(v) == 0:
        return TipPoint(
            curve.param,
            float(curve.value[index]),
            float(curve.speed[index]),
            float(curve.period_s[index]),
            False,
            "lowest computed point (the parabola through its neighbours is degenerate); not "
            "refined by Newton",
        )
    vs = float(np.clip(-b / (2 * a), v.min(), v.max()))
    qs = float(np.polyval([a, b, c], vs))
    order = np.argsort(v)
    Ts = float(np.interp(vs, v[order], T[order]))
    return TipPoint(curve.param, qs, vs, Ts, False, note)


def fold_curve_tips(
    model: Model, ps: ParamSet, curve: FoldCurve, refine: TipRefiner | None = None
) -> list[TipPoint]:
    """Every turning point of ``curve``, refined by ``refine`` when given (else interpolated).
    A refiner that fails is reported as data: the interpolated estimate with its reason."""
    out = []
    for k in turning_indices(curve):
        if refine is None:
            out.append(interpolated_tip(model, ps, curve, k))
            continue
        tip = refine(model, ps, curve, index=k)
        if not tip.converged:
            est = interpolated_tip(model, ps, curve, k)
            est.message = f"Newton did not converge ({tip.message}); {est.message}"
            tip = est
        out.append(tip)
    return out
