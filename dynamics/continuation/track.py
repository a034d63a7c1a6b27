"""A fold of cycles (LPC) followed to new parameter values, and its speed's sensitivity.

:func:`track_fold` puts a known fold (a point of the minimally augmented system
[F; g] = 0 of :class:`.systems.FoldSystem`, unknowns z = (W x0, T, v)) back on the fold for
other parameter values by Newton on that square system at fixed parameters: one solve instead
of a branch continuation. :func:`fold_speed_sensitivity` gives the exact derivative of the fold
speed by the implicit-function theorem on the cycle system at the fold,

    dv_fold/dq = −(ψᵀ ∂F/∂q) / (ψᵀ ∂F/∂v),

ψ the left null vector of the shooting Jacobian F_(ξ,T) there (the adjoint of the bordered
system), ∂F/∂q from the compiled period map's parameter-direction sensitivities. Speeds m/s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import Model
from ..params import ParamSet
from .settings import DEFAULT, ContinuationSettings
from .systems import CycleSystem, FoldSystem

__all__ = ["TrackedFold", "fold_newton", "track_fold", "fold_speed_sensitivity"]


@dataclass
class TrackedFold:
    """A fold of cycles at one parameter set: speed (m/s), period_s (s), x0 (nx,) a point of
    the fold cycle, scale (nx,) the state scales used; ok False means Newton failed and the
    other fields hold the start; message says why; iterations: Newton steps."""

    speed: float
    period_s: float
    x0: np.ndarray
    scale: np.ndarray
    ok: bool
    message: str
    iterations: int = 0


def fold_newton(
    fs: FoldSystem,
    z: np.ndarray,
    settings: ContinuationSettings = DEFAULT,
    remesh: bool = False,
) -> tuple[np.ndarray | None, int]:
    """Newton on the square fold system G(z) = [F; g] = 0 from z (remeshing as the period
    moves if ``remesh``). Returns (z, iterations), z None when it fails or leaves the valid
    region."""
    s = settings
    cyc = fs.cyc
    for it in range(1, s.fold_newton_max_iter + 1):
        if remesh:
            fs.remesh(z)
        out = fs.jacobian(z)
        if out is None:
            return None, it
        r, J, _ = out
        if np.max(np.abs(r[:-1])) < s.fold_residual_tol and abs(r[-1]) < s.fold_test_tol:
            return z, it
        try:
            dz = np.linalg.solve(J, -r)
        except np.linalg.LinAlgError:
            return None, it
        z = z + dz
        if not cyc.valid(z):
            return None, it
    return None, s.fold_newton_max_iter


def track_fold(
    model: Model,
    ps: ParamSet,
    x0: np.ndarray,
    period_s: float,
    speed: float,
    scale: np.ndarray,
    *,
    settings: ContinuationSettings = DEFAULT,
    max_shift: float = np.inf,
) -> TrackedFold:
    """The fold of cycles near (x0 (nx,), period_s, speed m/s) for the parameters ps.

    Newton on [F; g] = 0 at fixed parameters, phase section and borders from the start.
    Fails (ok False, with the reason) when Newton does not converge or the fold moved by more
    than ``max_shift`` m/s (it would be another fold).
    """
    cyc = CycleSystem(model, ps, scale, period_s)
    z = cyc.z_of(x0, period_s, speed)
    start = TrackedFold(speed, period_s, np.array(x0, float), np.array(scale, float), False, "")
    if not cyc.reanchor(z):
        start.message = "fold tracking: the start point is an equilibrium"
        return start
    fs = FoldSystem.at(cyc, z, settings)
    if fs is None:
        start.message = "fold tracking: shooting Jacobian failed at the start"
        return start
    fs.reanchor(z)
    z_new, its = fold_newton(fs, z, settings, remesh=True)
    start.iterations = its
    if z_new is None:
        start.message = f"fold tracking: Newton on the fold system failed ({its} iterations)"
        return start
    v = float(z_new[cyc.nx + 1])
    if abs(v - speed) > max_shift:
        start.message = f"fold tracking: the fold jumped by {abs(v - speed):.3g} m/s"
        return start
    return TrackedFold(v, float(z_new[cyc.nx]), cyc.x0(z_new), cyc.scale.copy(), True, "ok", its)


def fold_speed_sensitivity(
    model: Model,
    ps: ParamSet,
    fold: TrackedFold,
    directions: np.ndarray,
    settings: ContinuationSettings = DEFAULT,
) -> np.ndarray:
    """dv_fold/dq (k,) (m/s per unit q) of a converged fold along the parameter directions
    (np_full, k), by the implicit-function theorem (module docstring)."""
    cyc = CycleSystem(model, ps, fold.scale, fold.period_s)
    z = cyc.z_of(fold.x0, fold.period_s, fold.speed)
    cyc.reanchor(z)
    nx = cyc.nx
    out = cyc.jacobian(z)
    if out is None:
        raise np.linalg.LinAlgError("shooting Jacobian failed at the fold")
    _, J, _ = out
    fs = FoldSystem(cyc, J[:, : nx + 1], settings)
    _, _, psi = fs._bordered(J[:, : nx + 1])
    Fv = J[:, nx + 1]
    D_all = np.asarray(directions, dtype=float).reshape(model.np_full, -1)
    k = D_all.shape[1]
    sh, W, p = cyc.sh, cyc.W, cyc.p(z)
    dv = np.zeros(k)
    for c0 in range(0, k, 2):
        cols = list(range(c0, min(c0 + 2, k)))
        D = np.zeros((model.np_full, 2))
        D[:, : len(cols)] = D_all[:, cols]
        _, _, _, dxD = sh.flow_jac(cyc.x0(z), fold.period_s, p, cyc.shooting.m, D)
        Fq = np.vstack([W[:, None] * dxD, np.zeros((1, 2))])
        dv[cols] = (-(psi @ Fq) / (psi @ Fv))[: len(cols)]
    return dv
