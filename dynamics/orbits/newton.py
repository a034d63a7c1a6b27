"""Periodic orbits at a fixed speed by Newton shooting, with Floquet stability.

Newton with a backtracking line search on the shooting system of
:class:`dynamics.orbits.system.ShootingSystem`, unknowns (x0, T), the phase section through the
seed. Every result carries ``status``/``message``; failures are never exceptions and never NaN.
"""

from __future__ import annotations

import math
from functools import partial
from typing import Any

import numpy as np

from ..model import Model
from ..params import ParamSet
from .floquet import orbit_scale
from .result import (
    ORBIT_BAD_SEED,
    ORBIT_DIVERGED,
    ORBIT_EQUILIBRIUM,
    ORBIT_MAX_ITER,
    PeriodicOrbit,
    converged_orbit,
    failed_orbit,
)
from .seeds import seed_from_simulation
from .shooter import Shooter, get_shooter
from .system import ShootingSystem

__all__ = ["shoot", "find_orbit"]


def shoot(
    model: Model,
    ps: ParamSet,
    speed: float,
    x0: np.ndarray,
    period_s: float,
    tol: float = 1e-9,
    max_iter: int = 30,
    scale: np.ndarray | None = None,
    equilibrium_tol: float = 1e-6,
    allow_cover_fix: bool = True,
) -> PeriodicOrbit:
    """Periodic orbit at a fixed speed (m/s) by Newton shooting from a seed (x0 (nx,), T s).

    Unknowns (x0, T); equations φ_T(x0) − x0 = 0 and the phase condition
    <W f(x_ref), W (x0 − x_ref)> = 0 with x_ref the seed, W = 1/scale (scale from the seed's
    orbit unless given). Converged when the scaled residual ∞-norm is below tol. Collapse to an
    equilibrium is detected when the scaled vector field at x0 is below ``equilibrium_tol``. A
    solution that is a multiple cover of a shorter cycle (the orbit returns to x0 early) is
    re-solved with the shorter period.
    """
    p = model.pvec(ps, speed)
    x0 = np.asarray(x0, dtype=float)
    fail = partial(failed_orbit, model, speed)  # (T, x, status, message, iterations, residual)
    if x0.shape != (model.nx,) or not np.all(np.isfinite(x0)):
        return fail(period_s, x0, ORBIT_BAD_SEED, "bad seed: x0 not finite/shape")
    if not (math.isfinite(period_s) and period_s > 0):
        return fail(0.0, x0, ORBIT_BAD_SEED, "bad seed: period must be > 0")
    sh = get_shooter(model)
    m = sh.segments_for(period_s)
    if scale is None:
        _, Xs, _ = sh.trajectory(x0, period_s, p, m)
        if not np.all(np.isfinite(Xs)):
            msg = "bad seed: integration of the seed is non-finite"
            return fail(period_s, x0, ORBIT_BAD_SEED, msg)
        scale = orbit_scale(Xs)
    sys_ = ShootingSystem(sh, scale, period_s)
    W = sys_.W
    nx = model.nx
    nrm = sys_.anchor(W * x0, p, x=x0)
    if not nrm > equilibrium_tol:
        msg = "bad seed: the seed is an equilibrium (vector field ≈ 0)"
        return fail(period_s, x0, ORBIT_BAD_SEED, msg)
    xi, T = sys_.xi_ref.copy(), float(period_s)
    r = sys_.residual(xi, T, p)
    rn = float(np.max(np.abs(r))) if np.all(np.isfinite(r)) else math.inf
    if not math.isfinite(rn):
        return fail(T, x0, ORBIT_BAD_SEED, "bad seed: integration non-finite")
    M = None
    it = 0
    last_step = math.inf
    for it in range(1, max_iter + 1):
        _, A, M = sys_.jacobian(xi, T, p)
        try:
            du = -np.linalg.solve(A, r)
        except np.linalg.LinAlgError:
            msg = f"singular shooting Jacobian at iteration {it}"
            return fail(T, xi / W, ORBIT_DIVERGED, msg, it, rn)
        lam = 1.0
        for _ in range(8):
            T_new = T + lam * du[nx]
            if T_new > 0:
                r_new = sys_.residual(xi + lam * du[:nx], T_new, p)
                rn_new = float(np.max(np.abs(r_new))) if np.all(np.isfinite(r_new)) else math.inf
                if rn_new < max(rn, 1e-300) * (1.0 - 0.1 * lam) or rn_new < tol:
                    break
            lam *= 0.5
        else:
            msg = f"Newton step rejected at iteration {it} (residual {rn:.2e})"
            return fail(T, xi / W, ORBIT_DIVERGED, msg, it, rn)
        xi, T, r, rn = xi + lam * du[:nx], T_new, r_new, rn_new
        last_step = lam * float(np.max(np.abs(du)))
        if rn < tol:
            if sys_.remesh(T):  # period changed: re-mesh and polish
                r = sys_.residual(xi, T, p)
                rn = float(np.max(np.abs(r)))
                if rn >= tol:
                    continue
            break
    else:
        msg = f"no convergence in {max_iter} iterations (residual {rn:.2e})"
        return fail(T, xi / W, ORBIT_MAX_ITER, msg, it, rn)
    x_sol = xi / W
    fs = np.linalg.norm(W * sh.rhs(x_sol, p))
    if fs < equilibrium_tol * max(1.0, nrm) or T < 1e-6:
        msg = "collapsed to an equilibrium (vector field ≈ 0 on the solution)"
        return fail(T, x_sol, ORBIT_EQUILIBRIUM, msg, it, rn)
    m = sys_.m
    T_min = _first_return(sh, x_sol, T, p, m, scale) if allow_cover_fix else None
    if T_min is not None:
        args = (tol, max_iter, scale, equilibrium_tol)
        orb = shoot(model, ps, speed, x_sol, T_min, *args, allow_cover_fix=False)
        if orb.converged:
            orb.message = f"converged (seed period {T:.4g} s was a {T / T_min:.0f}-fold cover)"
            return orb
    if last_step > 1e-6:  # monodromy at the converged point
        _, M, _, _ = sh.flow_jac(x_sol, T, p, m)
    return converged_orbit(sh, p, x_sol, T, m, M, scale, it, rn)


def _first_return(
    sh: Shooter,
    x0: np.ndarray,
    T: float,
    p: np.ndarray,
    m: int,
    scale: np.ndarray,
    tol: float = 0.03,
) -> float | None:
    """Time of an early return (t < 0.9 T) of the orbit to within tol (scaled) of x0, i.e. the
    solution is a multiple cover of a shorter cycle; None if there is none."""
    t, X, _ = sh.trajectory(x0, T, p, m)
    d = np.max(np.abs(X - x0) / scale, axis=1)
    n = len(t)
    inner = np.arange(n // 20, int(0.9 * n))
    if inner.size == 0:
        return None
    cand = inner[d[inner] < tol]
    if cand.size == 0:
        return None
    # local minimum around the first candidate cluster
    first = cand[cand < cand[0] + n // 20]
    i = int(first[np.argmin(d[first])])
    return float(t[i])


def find_orbit(
    model: Model, ps: ParamSet, speed: float, *, tol: float = 1e-9, **seeding: Any
) -> PeriodicOrbit:
    """Attracting cycle reached from an initial excitation: a simulation seed
    (:func:`seed_from_simulation` with ``seeding``: excitation_rad, t_settle, t_record, ...),
    then shooting to ``tol``."""
    seed = seed_from_simulation(model, ps, speed, **seeding)
    if not seed.ok:
        msg = f"no seed from simulation: {seed.message}"
        return failed_orbit(model, speed, seed.period_s, seed.x0, ORBIT_BAD_SEED, msg)
    return shoot(model, ps, speed, seed.x0, seed.period_s, tol=tol)
