"""Critical points of robust design: normal vector, side and the manifold through them.

A critical point is a tip of a fold curve (:class:`.tips.TipSystem`) or a fold at an edge of the
operating speed range (:class:`.tips.EdgeSystem`) with k free parameters α, a
:class:`~.special.SpecialPoint` of kind "tip" or "edge". This module gives for a converged point
its normal vector in α (n = G_αᵀ u, u the left null vector of the z-part
of the Jacobian), oriented towards the side where attractors coexist, and (k = 2) the curve of
such points by the pseudo-arclength engine of :mod:`.pac`. See :mod:`.tips` for the systems and
what is exact. Speeds m/s, parameters SI.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..units import KMH
from .pac import Bound, PacPoint, Strategy, run_both_ways, tangent
from .settings import DEFAULT, ContinuationSettings
from .special import EDGE, REFINED, TIP, SpecialPoint
from .systems import CycleSystem, FoldSystem, bordered_test
from .tips import EdgeSystem, TipSystem, newton

__all__ = ["tip_point", "edge_point", "trace_manifold"]


def _complement(n: np.ndarray) -> np.ndarray:
    """Rows spanning the orthogonal complement of the unit vector n (k,): (k−1, k)."""
    return np.linalg.svd(n[None, :])[2][1:]


def _fold_side(
    fold: FoldSystem, y: np.ndarray, n: np.ndarray, settings: ContinuationSettings
) -> tuple[int, str]:
    """Side (+1 along n, −1 against, 0 unknown) of the folds near the tip y: the fold points at
    v* ± Δv on the line α* + t n (fold system, Newton) have t on that side."""
    nx, k = fold.cyc.nx, len(n)
    iv, ia = nx + 1, nx + 2
    dv = max(settings.tip_side_speed_fraction * y[iv], settings.tip_side_speed_floor)
    ev = np.zeros((1, fold.nz))
    ev[0, iv] = 1.0
    P = np.zeros((k - 1, fold.nz))
    P[:, ia : ia + k] = _complement(n)
    A = np.vstack([ev, P])
    ts = []
    for sgn in (1.0, -1.0):
        y0 = y.copy()
        y0[iv] += sgn * dv
        sol, _, _ = newton(fold, y0, A, A @ y0, settings)
        if sol is not None:
            ts.append(float(n @ (sol[ia : ia + k] - y[ia : ia + k])))
    fold.reanchor(y)
    if not ts or (len(ts) == 2 and ts[0] * ts[1] <= 0):
        return 0, f"side not told: fold offsets {ts} at ±{dv / KMH:.3g} km/h"
    return int(math.copysign(1.0, sum(ts))), (
        f"coexistence side: the fold points at ±{dv / KMH:.3g} km/h from the tip"
    )


def tip_point(
    ts: TipSystem, y: np.ndarray, params: Sequence[str], settings: ContinuationSettings = DEFAULT
) -> SpecialPoint | None:
    """Critical point of a converged tip y (nx+2+k,): normal n = G_αᵀ ψ (ψ: left null vector
    of G_z) towards the folds. None where the Jacobian fails."""
    nv = ts.null_vectors(y)
    if nv is None:
        return None
    _, psi, GY = nv
    nx, k = ts.nx, len(params)
    n = GY[:, nx + 2 : nx + 2 + k].T @ psi
    nn = float(np.linalg.norm(n))
    if not (math.isfinite(nn) and nn > 0):
        return None
    n = n / nn
    side, msg = _fold_side(ts.fold, y, n, settings)
    cyc = ts.cyc
    return SpecialPoint(
        TIP,
        REFINED,
        float(y[nx + 1]),
        float(y[nx]),
        cyc.x0(y),
        msg,
        params=tuple(params),
        alpha=y[nx + 2 : nx + 2 + k].copy(),
        y=y.copy(),
        normal=side * n,
        side_known=side != 0,
        critical=True,
    )


def _cycle_side(
    cyc: CycleSystem, fold: FoldSystem, z: np.ndarray, settings: ContinuationSettings
) -> int:
    """Side in speed (+1 faster, −1 slower, 0 unknown) on which the fold z's cycles exist:
    cycles a step ± ε along the fold's null vector (α fixed) have their speed there."""
    nx = cyc.nx
    out = cyc.jacobian(z)
    if out is None:
        return 0
    try:
        w, _, _ = bordered_test(out[1][:, : nx + 1], fold.b, fold.c)
    except np.linalg.LinAlgError:
        return 0
    w = w / np.linalg.norm(w)
    nq = cyc.nz - nx - 2
    A = np.zeros((nq + 1, cyc.nz))
    A[:nq, nx + 2 :] = np.eye(nq)
    A[nq, : nx + 1] = w
    dvs = []
    for sgn in (1.0, -1.0):
        z0 = z.copy()
        z0[: nx + 1] += sgn * settings.edge_side_step * w
        sol, _, _ = newton(cyc, z0, A, A @ z0, settings)
        if sol is not None:
            dvs.append(float(sol[nx + 1] - z[nx + 1]))
    if not dvs or (len(dvs) == 2 and dvs[0] * dvs[1] <= 0):
        return 0
    return int(math.copysign(1.0, sum(dvs)))


def edge_point(
    es: EdgeSystem,
    y: np.ndarray,
    params: Sequence[str],
    low_edge: bool,
    settings: ContinuationSettings = DEFAULT,
) -> SpecialPoint | None:
    """Critical point of a converged edge fold y (nx+1+k,) at the low (``low_edge``) or high
    edge: normal n = G_αᵀ u (u: left null vector of G_(x0,T)), oriented along the α-direction
    that moves the fold speed into the range; critical if its cycles lie outside the range."""
    nx, k = es.nx, len(params)
    z = es.full(y)
    out = es.fold.jacobian(z)
    if out is None:
        return None
    GY = out[1]
    Ga = GY[:, nx + 2 : nx + 2 + k]
    u = np.linalg.svd(GY[:, : nx + 1])[0][:, -1]
    n = Ga.T @ u
    nn = float(np.linalg.norm(n))
    if not (math.isfinite(nn) and nn > 0):
        return None
    n = n / nn
    try:
        lam = np.linalg.solve(GY[:, : nx + 2].T, np.eye(nx + 2)[nx + 1])
    except np.linalg.LinAlgError:
        return None
    dv_da = -lam @ Ga  # fold speed per unit α (IFT on the fold system)
    inward = dv_da if low_edge else -dv_da
    side = int(math.copysign(1.0, float(n @ inward)))
    cyc_side = _cycle_side(es.cyc, es.fold, z, settings)
    es.fold.reanchor(z)
    critical = cyc_side == (-1 if low_edge else 1)
    where = "below" if cyc_side < 0 else "above" if cyc_side > 0 else "on an unknown side of"
    msg = f"fold at the {'low' if low_edge else 'high'} speed edge; its cycles lie {where} it: " + (
        "the coexistence interval enters the range here" if critical else "not critical"
    )
    return SpecialPoint(
        EDGE,
        REFINED,
        es.v,
        float(y[nx]),
        es.cyc.x0(z),
        msg,
        params=tuple(params),
        alpha=y[nx + 1 : nx + 1 + k].copy(),
        y=y.copy(),
        normal=side * n,
        side_known=cyc_side != 0,
        critical=critical,
    )


class _Trace(Strategy):
    """A critical curve (k = 2) inside a box of α (and, for tips, of the speed)."""

    def __init__(self, bounds: Sequence[Bound]) -> None:
        self.bounds = tuple(bounds)


def trace_manifold(
    sys_: TipSystem | EdgeSystem,
    y0: np.ndarray,
    bounds: Sequence[Bound],
    q_scales: Sequence[float],
    settings: ContinuationSettings = DEFAULT,
    max_points: int = 40,
) -> tuple[np.ndarray, str]:
    """The curve of critical points (two free parameters) through y0, both ways, until the
    bounds (indices into y) or max_points per direction. Returns (points (n, nz) in curve
    order, message)."""
    cyc = sys_.cyc
    omega = cyc.weights(settings, q_scales)
    if isinstance(sys_, EdgeSystem):
        omega = np.delete(omega, sys_.iv)
    sys_.reanchor(y0)
    out = sys_.jacobian(y0)
    t0 = tangent(out[1], omega, None) if out is not None else None
    if t0 is None:
        return y0[None, :].copy(), "tangent failed at the start point"
    steps = settings.fold_steps._replace(max_points=max_points)
    up, down = run_both_ways(
        sys_, PacPoint(y0, t0, None), omega, lambda fwd: _Trace(bounds), steps, settings, out[1]
    )
    pts = [p.z for p in (down.points if down else [])][::-1] + [y0] + [p.z for p in up.points]
    msg = up.message if down is None else f"one way: {up.message}; other way: {down.message}"
    return np.array(pts), msg
