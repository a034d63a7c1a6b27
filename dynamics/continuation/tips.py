"""Tips of fold-of-cycles curves and folds at the speed edges: the critical points of robust design.

A fold curve (the LPC continued in (speed v, parameter α), :mod:`.folds`) has a **tip** where its
tangent has no α component: two folds of cycles meet there and the speed interval of coexisting
attractors is born (an isola of cycles appears) or dies. With z = (W x0, T, v) and the fold
system G(z; α) = [F; g] = 0 (:class:`.systems.FoldSystem`, nx + 2 equations) a tip is where
∂G/∂z ((nx+2) × (nx+2)) is singular. Its bordered test function h
([[G_z, b], [cᵀ, 0]] [w; h] = [0; 1]) closes the **tip system** T(z, α) = [G; h] = 0 (nx + 3
equations). With k free parameters α the tips form a manifold of dimension k − 1 in α-space; for
k = 1 the tip is a point (:func:`refine_tip`, from a fold curve's lowest or highest point).

The second kind of critical point is an **edge fold**: a fold at an edge v_e of the operating
speed range, G(W x0, T; v_e, α) = 0 (nx + 2 equations in nx + 1 + k unknowns,
:class:`EdgeSystem`), where the coexistence interval enters the range through that edge. It is
critical only where the fold's cycles lie outside the range (else the interval already reaches
the edge from inside).

**Normal vector.** With u the left null vector of the z-part of the Jacobian (G_z at a tip,
G_(x0,T) at an edge fold), points of the manifold near α* satisfy uᵀ G_α δα = 0 to first order,
so n = G_αᵀ u is its normal in α. Its orientation (towards the side with coexistence) comes from
two fold points at v* ± Δv on the line α* + t n: the folds exist on the side where t lies.

**What is exact.** The shooting residual F and its Jacobian with respect to (x0, T, v, α) are
exact derivatives of the discrete RK4 period map (compiled sensitivities). g's value is a
bordered solve with that Jacobian; g's gradient is a directional difference of the exact
Jacobian along the fold's null vector (step ``fold_jacobian_step``). h's value is a bordered
solve with G_z, which holds g's gradient; h's gradient is a directional difference of G's
Jacobian along h's null vector (step ``tip_jacobian_step``).

**Tips during a fold-curve run.** :func:`tip_brackets` finds them as :mod:`.events` finds folds
of cycles: where the parameter component of the curve's tangent changes sign between two
consecutive points. :func:`curve_tips` refines each by Newton on the tip system from the
computed point nearer the extremum (:func:`refine_tip`); where refinement is off or fails,
:func:`estimate_tip` estimates the tip from the computed points (the vertex of the parabola
through three of them) and says so. :func:`dynamics.continuation.continue_fold` calls it and
keeps the tips on the curve.

Units: speeds m/s, parameters SI, y = the system's unknowns (scaled states W x0, T in s, v in
m/s, α SI). Tips are special points (:class:`~.special.SpecialPoint`) of kind "tip" (TIP and
EDGE are re-exported from there); failures are data (status "failed" or "estimated" and a
message), never exceptions or NaN.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..model import Model
from ..orbits import orbit_amplitude
from ..params import ParamSet
from .results import FoldCurve
from .settings import DEFAULT, ContinuationSettings
from .special import EDGE, ESTIMATED, FAILED, REFINED, TIP, SpecialPoint
from .systems import (
    CycleSystem,
    FoldSystem,
    ParamName,
    border_vectors,
    bordered_test,
    param_indices,
)

__all__ = [
    "TIP",
    "EDGE",
    "TipSystem",
    "EdgeSystem",
    "fold_system",
    "newton",
    "tip_brackets",
    "refine_tip",
    "estimate_tip",
    "curve_tips",
]


class TipSystem:
    """T(y) = [G(y); h(y)] (nx+3,), y = (W x0, T, v, α_1..α_k) the fold system's unknowns.

    A pseudo-arclength system (:mod:`.pac`): nz, shooting, reanchor, remesh, residual,
    jacobian. Build it with :meth:`at` (None where the Jacobian fails at the start)."""

    def __init__(
        self, fold: FoldSystem, Gz: np.ndarray, settings: ContinuationSettings = DEFAULT
    ) -> None:
        self.fold = fold
        self.cyc = fold.cyc
        self.shooting = fold.shooting
        self.nx = fold.cyc.nx
        self.nzz = self.nx + 2  # (W x0, T, v)
        self.nz = fold.nz
        self.neq = self.nzz + 1
        self.eps = settings.tip_jacobian_step
        self.b, self.c = border_vectors(Gz)
        self._cache: tuple | None = None

    @classmethod
    def at(
        cls, fold: FoldSystem, y: np.ndarray, settings: ContinuationSettings = DEFAULT
    ) -> TipSystem | None:
        """Tip system bordered by the singular vectors of G_z at y."""
        out = fold.jacobian(y)
        if out is None:
            return None
        return cls(fold, out[1][:, : fold.cyc.nx + 2], settings)

    def _eval(self, y: np.ndarray):
        if self._cache is not None and np.array_equal(self._cache[0], y):
            return self._cache[1]
        out = self.fold.jacobian(y)
        if out is None:
            return None
        G, GY, M = out
        try:
            w, h, psi = bordered_test(GY[:, : self.nzz], self.b, self.c)
        except np.linalg.LinAlgError:
            return None
        res = (G, GY, M, w, h, psi)
        self._cache = (y.copy(), res)
        return res

    def residual(self, y: np.ndarray) -> np.ndarray | None:
        """T(y) (nx+3,) or None."""
        ev = self._eval(y)
        return None if ev is None else np.concatenate([ev[0], [ev[4]]])

    def jacobian(self, y: np.ndarray):
        """(T (nx+3,), dT/dy (nx+3, nz), monodromy) or None."""
        ev = self._eval(y)
        if ev is None:
            return None
        G, GY, M, w, h, psi = ev
        wn = float(np.linalg.norm(w))
        dy = np.zeros(self.nz)
        dy[: self.nzz] = w / wn
        out2 = self.fold.jacobian(y + self.eps * dy)
        if out2 is None:
            return None
        hy = -psi @ ((out2[1] - GY) / self.eps * wn)
        return np.concatenate([G, [h]]), np.vstack([GY, hy]), M

    def null_vectors(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """(w, ψ, G_y) at y: right and left null vectors of G_z (where h = 0) and G's Jacobian."""
        ev = self._eval(y)
        return None if ev is None else (ev[3], ev[5], ev[1])

    def reanchor(self, y: np.ndarray) -> bool:
        """Phase section, fold borders and tip borders at y."""
        ok = self.fold.reanchor(y)
        self._cache = None
        ev = self._eval(y)
        if ev is not None:
            self.b = ev[5] / np.linalg.norm(ev[5])
            self.c = ev[3] / np.linalg.norm(ev[3])
            self._cache = None
        return ok

    def remesh(self, y: np.ndarray) -> bool:
        changed = self.fold.remesh(y)
        if changed:
            self._cache = None
        return changed


class EdgeSystem:
    """The fold system with the speed fixed at v_edge (m/s): y = (W x0, T, α_1..α_k)
    (nz = nx+1+k), G(y) (nx+2,). Same interface as :class:`TipSystem`."""

    def __init__(self, fold: FoldSystem, v_edge: float) -> None:
        self.fold = fold
        self.cyc = fold.cyc
        self.shooting = fold.shooting
        self.nx = fold.cyc.nx
        self.v = float(v_edge)
        self.iv = self.nx + 1
        self.nz = fold.nz - 1
        self.neq = fold.neq

    def full(self, y: np.ndarray) -> np.ndarray:
        """The fold system's unknowns (W x0, T, v_edge, α) of y."""
        return np.insert(np.asarray(y, float), self.iv, self.v)

    def reduce(self, z: np.ndarray) -> np.ndarray:
        """y of the fold system's unknowns z (the speed dropped)."""
        return np.delete(np.asarray(z, float), self.iv)

    def residual(self, y: np.ndarray) -> np.ndarray | None:
        return self.fold.residual(self.full(y))

    def jacobian(self, y: np.ndarray):
        out = self.fold.jacobian(self.full(y))
        if out is None:
            return None
        return out[0], np.delete(out[1], self.iv, axis=1), out[2]

    def reanchor(self, y: np.ndarray) -> bool:
        return self.fold.reanchor(self.full(y))

    def remesh(self, y: np.ndarray) -> bool:
        return self.fold.remesh(self.full(y))


# =========================================================================== building blocks
def fold_system(
    model: Model,
    ps: ParamSet,
    params: Sequence[ParamName],
    x0: np.ndarray,
    period_s: float,
    speed: float,
    alpha: Sequence[float],
    scale: np.ndarray,
    settings: ContinuationSettings = DEFAULT,
) -> tuple[FoldSystem | None, np.ndarray]:
    """Fold system with free parameters ``params`` (each a name, a group or "mu") at a fold
    cycle through x0 (nx,) with period (s) at speed (m/s) and α (k,) SI. Returns (system or
    None, y (nx+2+k,)); the phase section and borders are set at y."""
    groups = [param_indices(model, p)[1] for p in params]
    cyc = CycleSystem(model, ps, scale, period_s, groups[0], groups[1:])
    y = cyc.z_of(x0, period_s, speed, alpha)
    cyc.reanchor(y)
    return FoldSystem.at(cyc, y, settings), y


def newton(
    sys_,
    y: np.ndarray,
    A: np.ndarray | None = None,
    b: np.ndarray | None = None,
    settings: ContinuationSettings = DEFAULT,
    col_scale: np.ndarray | None = None,
) -> tuple[np.ndarray | None, int, float]:
    """Newton on [sys_(y); A y − b] = 0 (A (r, nz), b (r,)): a square system by solve, an
    under-determined one by the least-norm step in the variables y / col_scale; a step that
    does not lower the residual is halved (up to ``tip_newton_backtracks`` times). Returns
    (y or None, iterations, residual ∞-norm)."""
    nz = sys_.nz
    A = np.zeros((0, nz)) if A is None else np.atleast_2d(np.asarray(A, float))
    b = np.zeros(0) if b is None else np.atleast_1d(np.asarray(b, float))
    S = np.ones(nz) if col_scale is None else np.asarray(col_scale, float)
    y = np.asarray(y, float).copy()
    rn = math.inf
    for it in range(1, settings.tip_newton_max_iter + 1):
        out = sys_.jacobian(y)
        if out is None:
            return None, it, rn
        r = np.concatenate([out[0], A @ y - b])
        J = np.vstack([out[1], A]) * S[None, :]
        rn = float(np.max(np.abs(r)))
        if not math.isfinite(rn):
            return None, it, rn
        if rn < settings.tip_tol:
            return y, it, rn
        try:
            if J.shape[0] == J.shape[1]:
                dy = np.linalg.solve(J, -r)
            else:
                dy = np.linalg.lstsq(J, -r, rcond=None)[0]
        except np.linalg.LinAlgError:
            return None, it, rn
        y = _backtrack(sys_, y, S * dy, A, b, rn, settings.tip_newton_backtracks)
    return None, settings.tip_newton_max_iter, rn


def _backtrack(sys_, y, dy, A, b, rn: float, tries: int) -> np.ndarray:
    """y + λ dy with the first λ = 1, 1/2, ... that lowers the residual (else the last one)."""
    lam = 1.0
    for _ in range(tries):
        r = sys_.residual(y + lam * dy)
        if r is not None:
            rr = float(np.max(np.abs(np.concatenate([r, A @ (y + lam * dy) - b]))))
            if math.isfinite(rr) and rr < rn:
                break
        lam *= 0.5
    return y + lam * dy


# =========================================================================== tips of a curve
def tip_brackets(value: np.ndarray, slope: np.ndarray) -> list[tuple[int, str]]:
    """The tips of a computed fold curve: (index of the computed point nearer the extremum,
    "min" or "max") wherever the parameter's tangent component ``slope`` (k,) (along the
    curve, NaN where the point has no tangent: the chord to its neighbour stands in) changes
    sign between consecutive points; value (k,) SI."""
    q = np.asarray(value, dtype=float)
    d = np.asarray(slope, dtype=float).copy()
    if q.size < 2:
        return []
    chord = np.append(np.diff(q), q[-1] - q[-2])
    d[np.isnan(d)] = chord[np.isnan(d)]
    out = []
    for j in range(q.size - 1):
        if d[j] == 0 or np.sign(d[j]) == np.sign(d[j + 1]):
            continue
        kind = "max" if d[j] > 0 else "min"
        lower = q[j] <= q[j + 1]
        out.append((j if lower == (kind == "min") else j + 1, kind))
    return out


def refine_tip(
    model: Model,
    ps: ParamSet,
    curve: FoldCurve,
    index: int,
    extremum: str = "min",
    settings: ContinuationSettings = DEFAULT,
) -> SpecialPoint:
    """A tip of a fold curve refined by Newton on the tip system from the curve point
    ``index`` (an extremum "min" or "max" in the parameter); status "failed" with the start
    point's values where Newton fails. ps: the parameters the curve was computed with (its own
    parameter is taken from the curve)."""
    i = int(index)
    if curve.states is None or curve.scale is None:
        return _tip_at(model, curve, i, extremum, "the curve carries no fold states")
    names = curve.param.split("+") if "+" in curve.param else curve.param
    fs, y = fold_system(
        model,
        ps,
        [names],
        curve.states[i],
        float(curve.period_s[i]),
        float(curve.speed[i]),
        [float(curve.value[i])],
        curve.scale,
        settings,
    )
    ts = TipSystem.at(fs, y, settings) if fs is not None else None
    if ts is None:
        return _tip_at(model, curve, i, extremum, "tip system: Jacobian failed at the start point")
    ts.reanchor(y)
    y_t, its, rn = newton(ts, y, settings=settings)
    if y_t is None:
        msg = f"Newton on the tip system failed (residual {rn:.2e})"
        return _tip_at(model, curve, i, extremum, msg)
    nx = model.nx
    return SpecialPoint(
        TIP,
        REFINED,
        float(y_t[nx + 1]),
        float(y_t[nx]),
        ts.cyc.x0(y_t),
        f"converged in {its} Newton iterations",
        params=(curve.param,),
        alpha=np.array([float(y_t[nx + 2])]),
        amplitude=_amplitude(ts.cyc, y_t),
        index=i,
        extremum=extremum,
        iterations=its,
        residual=rn,
        scale=curve.scale,
    )


def estimate_tip(curve: FoldCurve, index: int, extremum: str = "min") -> SpecialPoint:
    """A tip estimated from the computed points around ``index``: the vertex of the parabola
    q(v) through three of them (q has an extremum in v there); the computed point itself where
    the parabola is degenerate. Status "estimated"."""
    n = len(curve.value)
    i = int(index)
    mid = min(max(i, 1), n - 2)  # the three points around i, inside the curve
    v = np.asarray(curve.speed[mid - 1 : mid + 2], dtype=float)
    q = np.asarray(curve.value[mid - 1 : mid + 2], dtype=float)
    T = np.asarray(curve.period_s[mid - 1 : mid + 2], dtype=float)
    a = 0.0
    if n >= 3:
        try:
            a, b, c = np.polyfit(v, q, 2)
        except (np.linalg.LinAlgError, ValueError):
            a = 0.0
    if a == 0 or not np.isfinite(a) or np.ptp(v) == 0:
        end = "lowest" if extremum == "min" else "highest"
        why = f"{end} computed point (the parabola through its neighbours is degenerate)"
        return _tip_at(None, curve, i, extremum, why + "; not refined by Newton", ESTIMATED)
    vs = float(np.clip(-b / (2 * a), v.min(), v.max()))
    order = np.argsort(v)
    note = "estimated from the computed curve (parabola through 3 points); not refined by Newton"
    tip = _tip_at(None, curve, i, extremum, note, ESTIMATED)
    tip.speed = vs
    tip.alpha = np.array([float(np.polyval([a, b, c], vs))])
    tip.period_s = float(np.interp(vs, v[order], T[order]))
    return tip


def curve_tips(
    model: Model,
    ps: ParamSet,
    curve: FoldCurve,
    slope: np.ndarray,
    settings: ContinuationSettings = DEFAULT,
) -> list[SpecialPoint]:
    """Every tip of a computed fold curve (:func:`tip_brackets` on the tangent's parameter
    component ``slope`` (k,)), refined if ``settings.refine`` (else, or where Newton fails,
    estimated, with the reason in the message)."""
    out = []
    for k, extremum in tip_brackets(curve.value, slope):
        why = ""
        if settings.refine:
            tip = refine_tip(model, ps, curve, k, extremum, settings)
            if tip.refined:
                out.append(tip)
                continue
            why = f"Newton did not converge ({tip.message}); "
        est = estimate_tip(curve, k, extremum)
        est.message = why + est.message
        out.append(est)
    return out


def _amplitude(cyc: CycleSystem, y: np.ndarray) -> np.ndarray:
    T = float(y[cyc.nx])
    _, _, Y = cyc.sh.trajectory(cyc.x0(y), T, cyc.p(y), cyc.sh.segments_for(T))
    return orbit_amplitude(Y)[0]


def _tip_at(
    model: Model | None,
    curve: FoldCurve,
    i: int,
    extremum: str,
    message: str,
    status: str = FAILED,
) -> SpecialPoint:
    """A tip with the values of the curve point i (zeros for an empty curve)."""

    def at(a, default) -> np.ndarray:
        return np.asarray(a[i], float) if a is not None and len(a) > i else default

    nx = model.nx if model is not None else 0
    return SpecialPoint(
        TIP,
        status,
        float(at(curve.speed, np.zeros(()))),
        float(at(curve.period_s, np.zeros(()))),
        at(curve.states, np.zeros(nx)),
        message,
        params=(curve.param,),
        alpha=np.array([float(at(curve.value, np.zeros(())))]),
        amplitude=at(curve.amplitude, np.zeros(model.ny if model is not None else 0)),
        index=i,
        extremum=extremum,
        scale=curve.scale,
    )
