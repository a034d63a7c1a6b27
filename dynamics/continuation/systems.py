"""The two systems the continuation solves: cycles, and folds of cycles (LPC).

:class:`CycleSystem`: the shooting system of :class:`dynamics.orbits.ShootingSystem` with the
speed (and optionally one design parameter) free, unknowns z = (W x0, T, v[, q]) (nz,),
equations F(z) (nx+1,). :class:`FoldSystem`: the minimally augmented system [F(z); g(z)] whose
extra equation g = 0 holds at a fold of cycles. Both evaluate to None where the period map fails
(data, never an exception); the arclength row is added by the corrector of :mod:`.pac`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..model import Model
from ..orbits import ShootingSystem, get_shooter
from ..orbits.result import converged_orbit
from ..params import ParamSet
from .results import BranchPoint
from .settings import DEFAULT, ContinuationSettings

__all__ = [
    "CycleSystem",
    "FoldSystem",
    "ParamName",
    "bordered_test",
    "border_vectors",
    "param_indices",
]

#: A design parameter: its SI name, a group of names moved together, or "mu" (adhesion).
ParamName = str | Sequence[str]


def param_indices(model: Model, param: ParamName) -> tuple[str, list[int]]:
    """(label, indices in the parameter vector) of a parameter (SI name), a group (label: the
    names joined by '+'), or "mu" (the adhesion coefficients)."""
    if isinstance(param, str):
        names = list(model.adhesion_params) if param in ("mu", "adhesion") else [param]
        label = param
    else:
        names, label = list(param), "+".join(param)
    return label, [model.index(n) for n in names]


def bordered_test(
    A: np.ndarray, b: np.ndarray, c: np.ndarray
) -> tuple[np.ndarray, float, np.ndarray]:
    """Bordered test function of a square matrix A (n, n) with borders b, c (n,):
    [[A, b], [cᵀ, 0]] [w; g] = [0; 1] and its transpose for ψ. Returns (w (n,), g, ψ (n,));
    g = 0 exactly where A is singular, w and ψ then its right and left null vectors. Raises
    LinAlgError when the bordered matrix is singular."""
    n = A.shape[0]
    B = np.zeros((n + 1, n + 1))
    B[:n, :n] = A
    B[:n, n] = b
    B[n, :n] = c
    rhs = np.zeros(n + 1)
    rhs[n] = 1.0
    sol = np.linalg.solve(B, rhs)
    adj = np.linalg.solve(B.T, rhs)
    return sol[:n], float(sol[n]), adj[:n]


def border_vectors(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Borders (b, c) for :func:`bordered_test` at a near-singular A (n, n): its last left
    and right singular vectors, so that the bordered matrix is well conditioned there."""
    u, _, vt = np.linalg.svd(A)
    return u[:, -1].copy(), vt[-1].copy()


class CycleSystem:
    """Shooting system F(z) = [W(φ_T(x0) − x0); <n, W x0 − ξ_ref>], z = (W x0, T, v[, q]).

    scale (nx,): state scales; period (s): start period (mesh and arclength weight);
    q_indices: indices in the full parameter vector of the free design parameter (or group);
    more_q: further free parameters (each a group of indices), unknowns after q:
    z = (W x0, T, v, q, q_2, ...).
    """

    def __init__(
        self,
        model: Model,
        ps: ParamSet,
        scale: np.ndarray,
        period: float,
        q_indices: Sequence[int] | None = None,
        more_q: Sequence[Sequence[int]] = (),
    ) -> None:
        self.model = model
        self.q_idx = list(q_indices or [])
        self.more_q = [list(g) for g in more_q]
        if self.more_q and not self.q_idx:
            raise ValueError("more_q needs q_indices (the first free parameter)")
        self.shooting = ShootingSystem(get_shooter(model), scale, period, self.q_idx, self.more_q)
        self.sh = self.shooting.sh
        self.nx = model.nx
        self.W = self.shooting.W
        self.scale = self.shooting.scale
        self.base = model.pvec(ps, 0.0)
        self.nz = self.nx + 2 + (1 if self.q_idx else 0) + len(self.more_q)
        self.neq = self.nx + 1
        self.T0 = period
        self.n_evals = 0

    # -------------------------------------------------------------- coordinates
    def z_of(self, x0, T, v, q=None) -> np.ndarray:
        """z (nz,) from a state x0 (nx,), period T (s), speed v (m/s) and parameter q (SI; a
        sequence (q, q_2, ...) with ``more_q``)."""
        z = [self.W * np.asarray(x0, float), [T, v]]
        if self.q_idx:
            z.append(np.atleast_1d(np.asarray(q, float)))
        return np.concatenate(z)

    def x0(self, z) -> np.ndarray:
        """State (nx,) of z."""
        return z[: self.nx] / self.W

    def p(self, z) -> np.ndarray:
        """Full parameter vector (np_full,) of z."""
        p = self.base.copy()
        p[-1] = z[self.nx + 1]
        if self.q_idx:
            p[self.q_idx] = z[self.nx + 2]
        for j, group in enumerate(self.more_q):
            p[group] = z[self.nx + 3 + j]
        return p

    def weights(self, settings: ContinuationSettings = DEFAULT, q_scale: float = 1.0):
        """Arclength weights ω (nz,): 1/nx per scaled state, 1/T0², 1/speed_scale², 1/q_scale²
        (q_scale: one scale, or one per free parameter)."""
        w = np.empty(self.nz)
        w[: self.nx] = 1.0 / self.nx
        w[self.nx] = 1.0 / self.T0**2
        w[self.nx + 1] = 1.0 / settings.speed_scale**2
        if self.nz > self.nx + 2:
            w[self.nx + 2 :] = 1.0 / np.asarray(q_scale, float) ** 2
        return w

    # -------------------------------------------------------------- evaluation
    def reanchor(self, z) -> bool:
        """Phase section through z; False (section kept) where the vector field vanishes."""
        nrm = self.shooting.anchor(z[: self.nx], self.p(z))
        return bool(np.isfinite(nrm) and nrm > 0)

    def remesh(self, z) -> bool:
        """New mesh if z's period moved the RK4 step out of range; True if it changed."""
        return self.shooting.remesh(z[self.nx])

    def valid(self, z) -> bool:
        """Finite, positive period, non-negative speed."""
        return bool(np.all(np.isfinite(z)) and z[self.nx] > 0 and z[self.nx + 1] >= 0)

    def residual(self, z) -> np.ndarray | None:
        """F(z) (neq,) or None."""
        if not self.valid(z):
            return None
        r = self.shooting.residual(z[: self.nx], z[self.nx], self.p(z))
        self.n_evals += 1
        return r if np.all(np.isfinite(r)) else None

    def jacobian(self, z, params: bool = True):
        """(residual (neq,), J (neq, nz), monodromy M (nx, nx)) or None. params=False leaves
        the parameter columns of J out (J is (neq, nx+1): state and period only)."""
        if not self.valid(z):
            return None
        nx = self.nx
        n_par = self.nz - nx - 1 if params else 0
        r, J, M = self.shooting.jacobian(z[:nx], z[nx], self.p(z), n_par)
        self.n_evals += 1
        if not (np.all(np.isfinite(J)) and np.all(np.isfinite(r))):
            return None
        return r, J, M

    def point(self, z, M, tangent=None, kind: str = "") -> BranchPoint:
        """Branch point at a converged z: amplitudes on the RK4 grid, multipliers from M."""
        dv = 0.0 if tangent is None else float(tangent[self.nx + 1])
        return converged_orbit(
            self.sh,
            self.p(z),
            self.x0(z),
            z[self.nx],
            self.shooting.m,
            M,
            self.scale,
            cls=BranchPoint,
            dv_ds=dv,
            kind=kind,
        )


class FoldSystem:
    """Minimally augmented fold system G(z) = [F(z); g(z)], g from the bordered shooting
    Jacobian A = F_(x0,T): [[A, b], [cᵀ, 0]] [w; g] = [0; 1]. dg/dz = −ψᵀ (dA/dz) w by a
    directional difference of the full Jacobian along w (two Jacobians per evaluation).
    Unknowns are those of the cycle system: (W x0, T, v) or (W x0, T, v, q). Build it with
    :meth:`at` (None if the shooting Jacobian fails at the start)."""

    def __init__(
        self, cyc: CycleSystem, A: np.ndarray, settings: ContinuationSettings = DEFAULT
    ) -> None:
        self.cyc = cyc
        self.shooting = cyc.shooting
        self.nu = cyc.nx + 1  # (W x0, T)
        self.nz = cyc.nz
        self.neq = self.nz - 1
        self.eps = settings.fold_jacobian_step
        self.b, self.c = border_vectors(A)
        self._cache: tuple | None = None

    @classmethod
    def at(
        cls, cyc: CycleSystem, z: np.ndarray, settings: ContinuationSettings = DEFAULT
    ) -> FoldSystem | None:
        """Fold system bordered by the singular vectors of the shooting Jacobian at z."""
        out = cyc.jacobian(z)
        if out is None:
            return None
        return cls(cyc, out[1][:, : cyc.nx + 1], settings)

    def _bordered(self, A):
        return bordered_test(A, self.b, self.c)

    def _cached(self, z, params: bool = False):
        """The cached (r, J, M, w, g, psi) if the last evaluation was at z (and had the
        parameter columns, if params), else None."""
        c = self._cache
        if c is not None and np.array_equal(c[0], z) and (c[2] or not params):
            return c[1]
        return None

    def _eval(self, z, params: bool = True):
        """(r, J, M, w, g, psi) at z, cached; params=False: J without its parameter columns
        (enough for G(z); the state and period columns are the same either way)."""
        hit = self._cached(z, params)
        if hit is not None:
            return hit
        out = self.cyc.jacobian(z, params)
        if out is None:
            return None
        r, J, M = out
        try:
            w, g, psi = self._bordered(J[:, : self.nu])
        except np.linalg.LinAlgError:
            return None
        res = (r, J, M, w, g, psi)
        self._cache = (z.copy(), res, params)
        return res

    def reanchor(self, z) -> bool:
        """Phase section and borders (b, c) at z. The shooting Jacobian evaluated here (with
        its parameter columns: the engine asks for the Jacobian at z next) stays cached; only
        the bordered solve is redone with the new borders. If the last evaluation was at z with
        its parameter columns (:meth:`residual_final`), it is reused: the new section through z
        changes only the phase row (its residual is 0, its row the new normal)."""
        last = self._cached(z, params=True)
        ok = self.cyc.reanchor(z)
        self._cache = None
        ev = None
        if last is not None and ok:
            r, J = last[0].copy(), last[1].copy()
            self.shooting.rephase(z[: self.cyc.nx], r, J)
            try:
                w, g, psi = self._bordered(J[:, : self.nu])
                ev = (r, J, last[2], w, g, psi)
            except np.linalg.LinAlgError:
                ev = None
        if ev is None:
            ev = self._eval(z)
        if ev is not None:
            r, J, M, w, _, psi = ev
            self.b = psi / np.linalg.norm(psi)
            self.c = w / np.linalg.norm(w)
            self._cache = None
            try:
                w, g, psi = self._bordered(J[:, : self.nu])
            except np.linalg.LinAlgError:
                return ok
            self._cache = (z.copy(), (r, J, M, w, g, psi), True)
        return ok

    def remesh(self, z) -> bool:
        """New mesh of the cycle system if needed (drops the cached evaluation)."""
        changed = self.cyc.remesh(z)
        if changed:
            self._cache = None
        return changed

    def residual(self, z, params: bool = False):
        """G(z) (nz-1,) or None; params: evaluate the Jacobian's parameter columns too."""
        ev = self._eval(z, params)
        return None if ev is None else np.concatenate([ev[0], [ev[4]]])

    def residual_final(self, z):
        """G(z) like :meth:`residual`, with the parameter columns of the Jacobian evaluated
        too (kept for :meth:`reanchor` at z, should z be the converged point)."""
        return self.residual(z, params=True)

    def refresh_jacobian(self, z, J: np.ndarray) -> None:
        """Write into a chord matrix J (nz-1, nz) the block that G(z) evaluated exactly: the
        shooting rows' state and period columns at z (a chord step is then nearly a Newton step
        at the cost of a residual); nothing if z was not the last evaluation."""
        ev = self._cached(z)
        if ev is not None:
            A = ev[1]
            J[: A.shape[0], : self.nu] = A[:, : self.nu]

    def jacobian(self, z):
        """(G (nz-1,), dG/dz (nz-1, nz), monodromy M) or None."""
        ev = self._eval(z)
        if ev is None:
            return None
        r, J, M, w, g, psi = ev
        wn = np.linalg.norm(w)
        eps = self.eps
        dz = np.zeros(self.nz)
        dz[: self.nu] = w / wn
        out2 = self.cyc.jacobian(z + eps * dz)
        if out2 is None:
            return None
        dJ = (out2[1] - J) / eps * wn
        gz = -psi @ dJ
        return np.concatenate([r, [g]]), np.vstack([J, gz]), M
