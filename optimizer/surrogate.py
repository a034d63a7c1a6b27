"""Convex surrogate of the sampled shimmy violation (cvxpy) and the Pareto front.

Why cvxpy here: the sampled violation (km/h of operating speeds with coexistence or amplitude
above the limit) is expensive, noisy at the grid scale and 0 on the whole feasible set. A convex
quadratic q(u) = ½ (u − u0)ᵀ P (u − u0) + bᵀ(u − u0) + c with P ⪰ 0, fitted by least squares to
the violations of the infeasible samples and by a one-sided (hinge) loss to the feasible ones,
is a small semidefinite least-squares problem; the design closest to nominal (weighted L1) in its
sublevel set {q <= −τ} is a convex QCQP. Both are solved to global optimality by cvxpy, so the
proposal is reproducible; it is only a proposal: the line search checks it with the full model.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

__all__ = ["ConvexQuadratic", "fit_convex_surrogate", "closest_in_sublevel", "pareto_front"]


@dataclass
class ConvexQuadratic:
    """q(u) = ½ (u − u0)ᵀ P (u − u0) + bᵀ(u − u0) + c, P ⪰ 0 (m, m); status of the fit."""

    P: np.ndarray
    b: np.ndarray
    c: float
    u0: np.ndarray
    status: str
    residual: float
    iterations: int = 0
    seconds: float = 0.0

    def __call__(self, u: np.ndarray) -> np.ndarray:
        du = np.atleast_2d(u) - self.u0
        return 0.5 * np.einsum("ni,ij,nj->n", du, self.P, du) + du @ self.b + self.c


def fit_convex_surrogate(
    u: np.ndarray,
    y: np.ndarray,
    feasible: np.ndarray,
    u0: np.ndarray,
    tau: float = 0.02,
    reg: float = 1e-4,
) -> ConvexQuadratic | None:
    """Fit q to samples u (n, m) with scaled violations y (n,) (0 where feasible).

    Loss: Σ_infeasible (q(u_i) − y_i)² + Σ_feasible max(0, q(u_i) + τ)² + reg (‖P‖² + ‖b‖²).
    Returns None without infeasible or without feasible samples, or if the solver fails.
    """
    u = np.atleast_2d(u)
    feas = np.asarray(feasible, bool)
    if feas.all() or not feas.any():
        return None
    m = u.shape[1]
    du = u - u0
    P = cp.Variable((m, m), PSD=True)
    b = cp.Variable(m)
    c = cp.Variable()
    quad = 0.5 * cp.hstack([cp.sum(cp.multiply(P, np.outer(r, r))) for r in du])
    q = quad + du @ b + c
    loss = (
        cp.sum_squares(q[~feas] - y[~feas])
        + cp.sum_squares(cp.pos(q[feas] + tau))
        + reg * (cp.sum_squares(P) + cp.sum_squares(b))
    )
    prob = cp.Problem(cp.Minimize(loss))
    t0 = time.perf_counter()
    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.SolverError:
        try:
            prob.solve(solver=cp.SCS)
        except cp.SolverError:
            return None
    if P.value is None or prob.status not in ("optimal", "optimal_inaccurate"):
        return None
    Pv = 0.5 * (P.value + P.value.T)
    lam, vec = np.linalg.eigh(Pv)
    Pv = (vec * np.maximum(lam, 0.0)) @ vec.T
    return ConvexQuadratic(
        Pv,
        np.asarray(b.value).ravel(),
        float(c.value),
        u0.copy(),
        str(prob.status),
        float(prob.value),
        _iters(prob),
        time.perf_counter() - t0,
    )


def _iters(prob: cp.Problem) -> int:
    stats = prob.solver_stats
    return int(stats.num_iters) if stats is not None and stats.num_iters is not None else 0


def closest_in_sublevel(
    q: ConvexQuadratic,
    u0: np.ndarray,
    cost: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    tau: float = 0.02,
    cuts: list[tuple[np.ndarray, float]] | None = None,
) -> tuple[np.ndarray | None, str, int]:
    """argmin Σ cost_i |u_i − u0_i| s.t. q(u) <= −τ, lo <= u <= hi, and linear cuts a·u >= r.

    Returns (u or None, solver status, solver iterations).
    """
    m = u0.size
    u = cp.Variable(m)
    du = u - q.u0
    L = np.linalg.cholesky(q.P + 1e-12 * np.eye(m))
    cons = [0.5 * cp.sum_squares(L.T @ du) + q.b @ du + q.c <= -tau, u >= lo, u <= hi]
    for a, r in cuts or []:
        cons.append(a @ u >= r)
    prob = cp.Problem(cp.Minimize(cost @ cp.abs(u - u0)), cons)
    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.SolverError:
        return None, "solver error", 0
    if u.value is None or prob.status not in ("optimal", "optimal_inaccurate"):
        return None, str(prob.status), _iters(prob)
    return np.clip(np.asarray(u.value).ravel(), lo, hi), str(prob.status), _iters(prob)


def pareto_front(objectives: np.ndarray) -> np.ndarray:
    """Indices of the non-dominated rows of objectives (n, k) (all minimised), sorted by col 0."""
    obj = np.asarray(objectives, float)
    keep = []
    for i in range(obj.shape[0]):
        dominated = np.any(np.all(obj <= obj[i], axis=1) & np.any(obj < obj[i], axis=1))
        if not dominated:
            keep.append(i)
    keep = np.array(keep, dtype=int)
    if keep.size:
        _, first = np.unique(obj[keep], axis=0, return_index=True)
        keep = keep[np.sort(first)]
        keep = keep[np.argsort(obj[keep, 0], kind="stable")]
    return keep
