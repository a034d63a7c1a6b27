"""The scaled shooting system of a periodic orbit: residual, Jacobian and phase condition.

Unknowns ξ = W x0 (nx,) with W = 1/scale, the period T (s) and, for continuation, up to two
parameter directions (speed, and one design parameter or group). Equations

    F(ξ, T, p) = [W φ_T(ξ/W; p) − ξ;  <n, ξ − ξ_ref>]        (nx+1,)

where the phase condition puts ξ on the hyperplane through the anchor ξ_ref orthogonal to the
scaled flow n = W f(x_ref)/|W f(x_ref)|. :func:`dynamics.orbits.shoot` solves it at a fixed
speed; the continuation's cycle system adds the parameter columns and the arclength row.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .shooter import Shooter

__all__ = ["ShootingSystem"]


class ShootingSystem:
    """Shooting equations of one model on the mesh of m RK4 segments (period T = m·K·h).

    scale (nx,): state scales (W = 1/scale); period (s): sets the first mesh; q_indices:
    indices in the full parameter vector of the design parameter moved by the second parameter
    direction (the first is the speed, the last entry of p); more_q: further parameter
    directions (each a group of indices moved together), after the second.
    """

    def __init__(
        self,
        shooter: Shooter,
        scale: np.ndarray,
        period: float,
        q_indices: Sequence[int] = (),
        more_q: Sequence[Sequence[int]] = (),
    ) -> None:
        self.sh = shooter
        self.nx = shooter.nx
        self.W = 1.0 / np.asarray(scale, dtype=float)
        self.scale = np.asarray(scale, dtype=float)
        self.m = shooter.segments_for(period)
        self.D = np.zeros((shooter.model.np_full, 2 + len(more_q)))
        self.D[-1, 0] = 1.0
        if len(q_indices):
            self.D[list(q_indices), 1] = 1.0
        for j, group in enumerate(more_q):
            self.D[list(group), 2 + j] = 1.0
        self.xi_ref = np.zeros(self.nx)
        self.n = np.zeros(self.nx)

    def anchor(self, xi: np.ndarray, p: np.ndarray, x: np.ndarray | None = None) -> float:
        """Phase section through ξ (nx,) orthogonal to the scaled flow at x = ξ/W (or the
        given x, state units). Returns |W f(x)|; the section is kept unless that is finite
        and > 0."""
        x = xi / self.W if x is None else x
        f = self.W * self.sh.rhs(x, p)
        nrm = float(np.linalg.norm(f))
        if np.isfinite(nrm) and nrm > 0:
            self.xi_ref = np.array(xi, dtype=float)
            self.n = f / nrm
        return nrm

    def remesh(self, T: float) -> bool:
        """New mesh if the period T (s) moved the RK4 step out of range; True if it changed."""
        if self.sh.mesh_ok(T, self.m):
            return False
        self.m = self.sh.segments_for(T)
        return True

    def residual(self, xi: np.ndarray, T: float, p: np.ndarray) -> np.ndarray:
        """F(ξ, T, p) (nx+1,) from the value-only period map (may hold non-finite values)."""
        xT = self.sh.flow(xi / self.W, T, p, self.m)
        return np.concatenate([self.W * xT - xi, [self.n @ (xi - self.xi_ref)]])

    def rephase(self, xi: np.ndarray, r: np.ndarray, J: np.ndarray) -> None:
        """Rewrite in place the phase condition's entries of a residual r (nx+1,) and its
        Jacobian J (nx+1, ·) at ξ for the current section (the flow rows do not depend on it)."""
        nx = self.nx
        r[nx] = self.n @ (xi - self.xi_ref)
        J[nx, :] = 0.0
        J[nx, :nx] = self.n

    def jacobian(self, xi: np.ndarray, T: float, p: np.ndarray, n_params: int = 0):
        """(F (nx+1,), dF/d(ξ, T, parameters) (nx+1, nx+1+n_params), monodromy M (nx, nx)).

        n_params: how many parameter columns (0: none, 1: speed, 2: speed and design
        parameter, more: the ``more_q`` directions, two per extra pass of the sensitivity map);
        F here comes from the sensitivity map.
        """
        nx, W = self.nx, self.W
        xT, M, dT, dD = self.sh.flow_jac(xi / W, T, p, self.m, self.D[:, :2], ndir=min(n_params, 2))
        for k in range(2, n_params, 2):  # the compiled flow carries two directions a pass
            Dk = np.zeros((self.D.shape[0], 2))
            Dk[:, : min(2, n_params - k)] = self.D[:, k : k + 2]
            nd = min(2, n_params - k)
            dD = np.hstack([dD, self.sh.flow_jac(xi / W, T, p, self.m, Dk, ndir=nd)[3]])
        J = np.zeros((nx + 1, nx + 1 + n_params))
        J[:nx, :nx] = (W[:, None] * M) / W[None, :] - np.eye(nx)
        J[:nx, nx] = W * dT
        J[:nx, nx + 1 :] = W[:, None] * dD[:, :n_params]
        r = np.concatenate([W * xT - xi, [0.0]])
        self.rephase(xi, r, J)
        return r, J, M
