"""Continuation of limit-cycle branches in speed and of their folds in a design plane.

Pseudo-arclength continuation (predictor along the tangent, chord/Newton corrector on the
shooting system of :mod:`dynamics.orbits` plus the arclength condition, step-size control) of
z = (W·x0, T, v): it passes folds of cycles. Detected on the way: folds of cycles (LPC, sign change
of dv/ds, refined by Newton on the minimally augmented system), period doubling (PD, a real
multiplier through −1) and Neimark–Sacker (NS, a complex pair through the unit circle), refined by
secant steps along the branch. From the branches: the speed intervals where several attractors
coexist (:func:`coexistence_kmh`), the trigger threshold (the saddle cycle's amplitude,
:func:`trigger_threshold`) and :func:`stability_report`, which finds all branches in a speed
range. Two-parameter fold curves (:func:`continue_fold`, :func:`fold_curves`) continue the LPC in
(speed, design parameter) with the minimally augmented system [shooting; g = 0], where g is the
bordered-system test function of the shooting Jacobian.

Speeds are m/s inside; names ending ``_kmh`` are km/h.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from .errors import ParameterError
from .model import Model
from .orbits import (
    PeriodicOrbit,
    Shooter,
    floquet_multipliers,
    get_shooter,
    orbit_amplitude,
    orbit_scale,
    seed_from_trajectory,
    shoot,
)
from .params import ParamSet
from .simulate import simulate, trajectory
from .units import KMH

__all__ = [
    "BRANCH_COMPLETE",
    "BRANCH_INCOMPLETE",
    "BRANCH_FAILED",
    "BranchPoint",
    "SpecialPoint",
    "Branch",
    "EquilibriumStability",
    "ThresholdCurve",
    "StabilityReport",
    "FoldCurve",
    "continue_cycles",
    "branch_from_hopf",
    "cycles_at",
    "equilibrium_stability",
    "find_branches",
    "coexistence_kmh",
    "trigger_threshold",
    "stability_report",
    "continue_fold",
    "fold_curves",
]

BRANCH_COMPLETE = 0  # both ends: boundary, closed loop, shrank to equilibrium or period limit
BRANCH_INCOMPLETE = 1  # an end was lost (corrector failure) or hit the point limit
BRANCH_FAILED = 2  # the start point could not be computed

#: Arclength weight scales: speed (m/s).
V_SCALE = 1.0
_KIND_REGULAR = ""


# =========================================================================== results
@dataclass
class BranchPoint:
    """One cycle on a branch. speed (m/s), period_s (s), amplitude/half_p2p (ny,) SI per output,
    multipliers (nx-1,) non-trivial Floquet multipliers, x0 (nx,), dv_ds: speed component of the
    unit tangent (orientation of the branch), kind: "" or "LPC", "PD", "NS", "BP" (refined
    special point inserted in the branch)."""

    speed: float
    period_s: float
    amplitude: np.ndarray
    half_p2p: np.ndarray
    multipliers: np.ndarray
    floquet_max_abs: float
    stable: bool
    n_unstable: int
    x0: np.ndarray
    dv_ds: float = 0.0
    kind: str = _KIND_REGULAR

    @property
    def speed_kmh(self) -> float:
        return self.speed / KMH


@dataclass
class SpecialPoint:
    """A bifurcation of cycles on a branch: kind "LPC" (fold), "PD", "NS" or "BP"; index is the
    position of the inserted point in ``Branch.points``; refined False means the location is the
    linear interpolation between two branch points (refinement failed)."""

    kind: str
    speed: float
    period_s: float
    amplitude: np.ndarray
    floquet_max_abs: float
    multipliers: np.ndarray
    x0: np.ndarray
    index: int
    refined: bool
    message: str = ""

    @property
    def speed_kmh(self) -> float:
        return self.speed / KMH


@dataclass
class Branch:
    """A branch of cycles in speed, points ordered along the arclength.

    status: BRANCH_COMPLETE / BRANCH_INCOMPLETE / BRANCH_FAILED; message: both ends' reasons
    ("reached boundary v = … km/h", "closed loop (isola)", "cycle shrank to equilibrium at …",
    "branch lost: corrector failed at v = … km/h", …). scale (nx,): state scales used.
    """

    points: list[BranchPoint]
    special: list[SpecialPoint]
    status: int
    message: str
    end_messages: tuple[str, str] = ("", "")
    scale: np.ndarray = field(default_factory=lambda: np.zeros(0))
    closed: bool = False
    output_names: tuple[str, ...] = ()

    @property
    def speed(self) -> np.ndarray:
        return np.array([p.speed for p in self.points])

    @property
    def speed_kmh(self) -> np.ndarray:
        return self.speed / KMH

    @property
    def period_s(self) -> np.ndarray:
        return np.array([p.period_s for p in self.points])

    @property
    def amplitude(self) -> np.ndarray:
        """(n, ny) max |y| per output (SI)."""
        return np.array([p.amplitude for p in self.points]).reshape(len(self.points), -1)

    @property
    def stable(self) -> np.ndarray:
        return np.array([p.stable for p in self.points], dtype=bool)

    @property
    def floquet_max_abs(self) -> np.ndarray:
        return np.array([p.floquet_max_abs for p in self.points])

    @property
    def folds(self) -> list[SpecialPoint]:
        return [s for s in self.special if s.kind == "LPC"]

    def segments(self) -> list[tuple[float, float, bool]]:
        """(v_lo, v_hi, stable) per pair of consecutive points; a special point takes the
        stability of its regular neighbour."""
        out = []
        for a, b in zip(self.points[:-1], self.points[1:]):
            if a.kind and not b.kind:
                st = b.stable
            elif b.kind and not a.kind:
                st = a.stable
            else:
                st = a.stable and b.stable
            out.append((min(a.speed, b.speed), max(a.speed, b.speed), st))
        return out


@dataclass
class EquilibriumStability:
    """Linear stability of straight running x = 0 on a speed grid (friction as in ps).

    speeds (n,) m/s; max_real (n,) 1/s: largest real part of the Jacobian's eigenvalues;
    hopf: refined crossings [(speed m/s, angular frequency rad/s)].
    """

    speeds: np.ndarray
    max_real: np.ndarray
    hopf: list[tuple[float, float]]
    is_equilibrium: bool = True
    message: str = "ok"

    def stable_intervals(self) -> list[tuple[float, float]]:
        """Speed intervals (m/s) where x = 0 is linearly stable, edges at Hopf points."""
        if not self.is_equilibrium:
            return []
        edges = [float(self.speeds[0])] + [h[0] for h in self.hopf] + [float(self.speeds[-1])]
        out = []
        for a, b in zip(edges[:-1], edges[1:]):
            mid = 0.5 * (a + b)
            if np.interp(mid, self.speeds, self.max_real) < 0:
                out.append((a, b))
        return out

    def stable_at(self, speed: float) -> bool:
        return any(a <= speed <= b for a, b in self.stable_intervals())


@dataclass
class ThresholdCurve:
    """Trigger threshold: amplitude of the saddle cycle (one unstable multiplier) vs speed,
    where straight running is stable. segments: list of (speed_kmh (k,), amplitude (k, ny))
    along the branches, sorted by speed."""

    segments: list[tuple[np.ndarray, np.ndarray]]
    output_names: tuple[str, ...] = ()

    def at(self, speed_kmh: float) -> np.ndarray | None:
        """Smallest saddle-cycle amplitude (ny,) at a speed (linear interpolation), or None."""
        best = None
        for v, a in self.segments:
            if len(v) < 2 or not (v[0] <= speed_kmh <= v[-1]):
                continue
            amp = np.array([np.interp(speed_kmh, v, a[:, j]) for j in range(a.shape[1])])
            if best is None or amp.max() < best.max():
                best = amp
        return best


@dataclass
class StabilityReport:
    """Everything about cycles and straight running in [v_min, v_max] (m/s) for one ps."""

    model: str
    v_min: float
    v_max: float
    equilibrium: EquilibriumStability
    branches: list[Branch]
    coexistence_kmh: list[tuple[float, float]]
    threshold: ThresholdCurve
    folds_kmh: list[float]
    special: list[SpecialPoint]
    elapsed_s: float
    status: int
    message: str


@dataclass
class FoldCurve:
    """Fold of cycles continued in (speed, parameter): speed (k,) m/s, value (k,) SI,
    period_s (k,), amplitude (k, ny); status 0 if both ends ended normally."""

    param: str
    speed: np.ndarray
    value: np.ndarray
    period_s: np.ndarray
    amplitude: np.ndarray
    status: int
    message: str

    @property
    def speed_kmh(self) -> np.ndarray:
        return self.speed / KMH


# =========================================================================== systems
def _param_indices(model: Model, param: str | Sequence[str]) -> tuple[str, list[int]]:
    """Indices in the parameter vector of a parameter (SI name), a group, or "mu" (adhesion)."""
    if isinstance(param, str):
        names = list(model.adhesion_params) if param in ("mu", "adhesion") else [param]
        label = param
    else:
        names, label = list(param), "+".join(param)
    return label, [model.index(n) for n in names]


class _CycleSystem:
    """Shooting system F(z) = [W(φ_T(x0) − x0); <n, W x0 − ξ_ref>], z = (W x0, T, v[, q])."""

    def __init__(
        self,
        model: Model,
        ps: ParamSet,
        scale: np.ndarray,
        period: float,
        q_indices: list[int] | None = None,
    ) -> None:
        self.model = model
        self.sh: Shooter = get_shooter(model)
        self.nx = model.nx
        self.W = 1.0 / np.asarray(scale, dtype=float)
        self.scale = np.asarray(scale, dtype=float)
        self.m = self.sh.segments_for(period)
        self.base = model.pvec(ps, 0.0)
        self.q_idx = list(q_indices or [])
        self.D = np.zeros((model.np_full, 2))
        self.D[-1, 0] = 1.0
        if self.q_idx:
            self.D[self.q_idx, 1] = 1.0
        self.nz = self.nx + 2 + (1 if self.q_idx else 0)
        self.neq = self.nx + 1
        self.T0 = period
        self.xi_ref = np.zeros(self.nx)
        self.n = np.zeros(self.nx)
        self.n_evals = 0

    # -------------------------------------------------------------- helpers
    def z_of(self, x0, T, v, q=None) -> np.ndarray:
        z = [self.W * np.asarray(x0, float), [T, v]]
        if self.q_idx:
            z.append([q])
        return np.concatenate(z)

    def x0(self, z) -> np.ndarray:
        return z[: self.nx] / self.W

    def p(self, z) -> np.ndarray:
        p = self.base.copy()
        p[-1] = z[self.nx + 1]
        if self.q_idx:
            p[self.q_idx] = z[self.nx + 2]
        return p

    def reanchor(self, z) -> bool:
        f = self.W * self.sh.rhs(self.x0(z), self.p(z))
        nrm = np.linalg.norm(f)
        if not (np.isfinite(nrm) and nrm > 0):
            return False
        self.xi_ref = z[: self.nx].copy()
        self.n = f / nrm
        return True

    def valid(self, z) -> bool:
        return bool(np.all(np.isfinite(z)) and z[self.nx] > 0 and z[self.nx + 1] >= 0)

    # -------------------------------------------------------------- evaluation
    def residual(self, z) -> np.ndarray | None:
        if not self.valid(z):
            return None
        nx = self.nx
        xT = self.sh.flow(self.x0(z), z[nx], self.p(z), self.m)
        self.n_evals += 1
        r = np.concatenate([self.W * xT - z[:nx], [self.n @ (z[:nx] - self.xi_ref)]])
        return r if np.all(np.isfinite(r)) else None

    def jacobian(self, z):
        """(residual (neq,), J (neq, nz), monodromy M (nx, nx)) or None."""
        if not self.valid(z):
            return None
        nx, W = self.nx, self.W
        xT, M, dT, dD = self.sh.flow_jac(self.x0(z), z[nx], self.p(z), self.m, self.D)
        self.n_evals += 1
        J = np.zeros((self.neq, self.nz))
        J[:nx, :nx] = (W[:, None] * M) / W[None, :] - np.eye(nx)
        J[:nx, nx] = W * dT
        J[:nx, nx + 1] = W * dD[:, 0]
        if self.q_idx:
            J[:nx, nx + 2] = W * dD[:, 1]
        J[nx, :nx] = self.n
        r = np.concatenate([W * xT - z[:nx], [self.n @ (z[:nx] - self.xi_ref)]])
        if not (np.all(np.isfinite(J)) and np.all(np.isfinite(r))):
            return None
        return r, J, M

    def point(self, z, M, tangent=None, kind: str = _KIND_REGULAR) -> BranchPoint:
        """Branch point data at a converged z: amplitudes on the RK4 grid, multipliers."""
        x0, p, T = self.x0(z), self.p(z), z[self.nx]
        _, _, Y = self.sh.trajectory(x0, T, p, self.m)
        amp, hp = orbit_amplitude(Y)
        mult, _ = floquet_multipliers(M, self.sh.rhs(x0, p), self.scale)
        mods = np.abs(mult)
        n_uns = int(np.sum(mods > 1.0))
        dv = 0.0 if tangent is None else float(tangent[self.nx + 1])
        return BranchPoint(
            speed=float(z[self.nx + 1]),
            period_s=float(T),
            amplitude=amp,
            half_p2p=hp,
            multipliers=mult,
            floquet_max_abs=float(mods[0]) if mods.size else 0.0,
            stable=n_uns == 0,
            n_unstable=n_uns,
            x0=x0.copy(),
            dv_ds=dv,
            kind=kind,
        )


class _FoldSystem:
    """Minimally augmented fold system G(z) = [F(z); g(z)], g from the bordered shooting
    Jacobian A = F_(x0,T): [[A, b], [cᵀ, 0]] [w; g] = [0; 1]. dg/dz = −ψᵀ (dA/dz) w by a
    directional difference of the full Jacobian along w (two Jacobians per evaluation).
    Unknowns are those of the cycle system: (W x0, T, v) or (W x0, T, v, q)."""

    def __init__(self, cyc: _CycleSystem, z: np.ndarray) -> None:
        self.cyc = cyc
        self.nu = cyc.nx + 1  # (W x0, T)
        self.nz = cyc.nz
        self.neq = self.nz - 1
        out = cyc.jacobian(z)
        if out is None:
            raise RuntimeError("fold system: Jacobian failed at the start point")
        A = out[1][:, : self.nu]
        u, _, vt = np.linalg.svd(A)
        self.b, self.c = u[:, -1].copy(), vt[-1].copy()
        self._cache: tuple | None = None

    def _bordered(self, A):
        nu = self.nu
        B = np.zeros((nu + 1, nu + 1))
        B[:nu, :nu] = A
        B[:nu, nu] = self.b
        B[nu, :nu] = self.c
        rhs = np.zeros(nu + 1)
        rhs[nu] = 1.0
        sol = np.linalg.solve(B, rhs)
        adj = np.linalg.solve(B.T, rhs)
        return sol[:nu], sol[nu], adj[:nu]

    def _eval(self, z):
        if self._cache is not None and np.array_equal(self._cache[0], z):
            return self._cache[1]
        out = self.cyc.jacobian(z)
        if out is None:
            return None
        r, J, M = out
        try:
            w, g, psi = self._bordered(J[:, : self.nu])
        except np.linalg.LinAlgError:
            return None
        res = (r, J, M, w, g, psi)
        self._cache = (z.copy(), res)
        return res

    def reanchor(self, z) -> bool:
        ok = self.cyc.reanchor(z)
        self._cache = None
        ev = self._eval(z)
        if ev is not None:
            _, _, _, w, _, psi = ev
            self.b = psi / np.linalg.norm(psi)
            self.c = w / np.linalg.norm(w)
            self._cache = None
        return ok

    def residual(self, z):
        ev = self._eval(z)
        if ev is None:
            return None
        return np.concatenate([ev[0], [ev[4]]])

    def jacobian(self, z):
        ev = self._eval(z)
        if ev is None:
            return None
        r, J, M, w, g, psi = ev
        wn = np.linalg.norm(w)
        eps = 1e-6
        dz = np.zeros(self.nz)
        dz[: self.nu] = w / wn
        out2 = self.cyc.jacobian(z + eps * dz)
        if out2 is None:
            return None
        dJ = (out2[1] - J) / eps * wn
        gz = -psi @ dJ
        return np.concatenate([r, [g]]), np.vstack([J, gz]), M


# =========================================================================== PAC engine
def _weights(cyc: _CycleSystem, nz: int, q_scale: float = 1.0) -> np.ndarray:
    w = np.empty(nz)
    w[: cyc.nx] = 1.0 / cyc.nx
    w[cyc.nx] = 1.0 / cyc.T0**2
    w[cyc.nx + 1] = 1.0 / V_SCALE**2
    if nz > cyc.nx + 2:
        w[cyc.nx + 2] = 1.0 / q_scale**2
    return w


def _tangent(J: np.ndarray, omega: np.ndarray, prev: np.ndarray | None) -> np.ndarray | None:
    """Unit tangent (ω-norm) of the null space of J (n, n+1), oriented along prev."""
    nz = J.shape[1]
    try:
        if prev is None:
            t = np.linalg.svd(J / np.sqrt(omega)[None, :])[2][-1] / np.sqrt(omega)
        else:
            A = np.vstack([J, omega * prev])
            rhs = np.zeros(nz)
            rhs[-1] = 1.0
            t = np.linalg.solve(A, rhs)
    except np.linalg.LinAlgError:
        return None
    nrm = math.sqrt(float(np.sum(omega * t * t)))
    if not (np.isfinite(nrm) and nrm > 0):
        return None
    t = t / nrm
    if prev is not None and np.sum(omega * t * prev) < 0:
        t = -t
    return t


def _correct(
    sys_,
    z_pred: np.ndarray,
    a: np.ndarray,
    b: float,
    J0: np.ndarray | None,
    tol: float = 1e-8,
    max_iter: int = 12,
):
    """Solve [F(z); a·z − b] = 0 from z_pred; chord steps with J0, then Newton.

    Returns (z, iterations) or (None, iterations)."""
    z = z_pred.copy()
    J = None if J0 is None else J0.copy()
    rn_prev = math.inf
    r_prev = dz = None
    fresh = 0  # Jacobians evaluated here
    for it in range(1, max_iter + 1):
        if J is None:
            out = sys_.jacobian(z)
            if out is None:
                return None, it
            r, J, _ = out
            fresh += 1
        else:
            r = sys_.residual(z)
            if r is None:
                return None, it
            if dz is not None:  # rank-one (good Broyden) update of the chord matrix
                J += np.outer(r - r_prev - J @ dz, dz) / float(dz @ dz)
        rn = float(np.max(np.abs(r)))
        c = float(a @ z - b)
        if rn < tol and abs(c) < 1e-9 * max(1.0, float(np.max(np.abs(a)))):
            return z, it
        if rn > 0.7 * rn_prev and dz is not None:
            if rn > 2.0 * rn_prev or fresh >= 3:
                return None, it
            J, dz = None, None  # slow convergence: fresh Jacobian at the current iterate
            continue
        try:
            dz = np.linalg.solve(np.vstack([J, a]), -np.concatenate([r, [c]]))
        except np.linalg.LinAlgError:
            return None, it
        z = z + dz
        rn_prev, r_prev = rn, r
    return None, max_iter


#: Target predictor error (weighted norm) of the step-size control.
PREDICTOR_ERROR = 0.02


def _next_step(
    ds: float, its: int, err: np.ndarray, omega: np.ndarray, ds_min: float, ds_max: float
) -> float:
    """Step-size control from the predictor error (second order: ds ∝ sqrt(target/err))."""
    e = math.sqrt(float(np.sum(omega * err * err)))
    fac = math.sqrt(PREDICTOR_ERROR / e) if e > 0 else 2.0
    if its >= 8:
        fac = min(fac, 0.7)
    return float(min(max(ds * min(max(fac, 0.5), 2.0), ds_min), ds_max))


@dataclass
class _Raw:
    z: np.ndarray
    t: np.ndarray
    M: np.ndarray
    pt: BranchPoint
    refined: bool = True
    msg: str = ""


def _hopf_raw(cyc: _CycleSystem, speed: float, omega_h: float, like: _Raw) -> _Raw:
    """End point of a branch at a Hopf point of x = 0: zero amplitude, multipliers exp(λT) of
    the non-critical eigenvalues."""
    p = cyc.base.copy()
    p[-1] = speed
    if cyc.q_idx:
        p[cyc.q_idx] = like.z[cyc.nx + 2]
    lam = np.linalg.eigvals(np.asarray(cyc.model.jac_x(np.zeros(cyc.nx), p)))
    T = 2 * math.pi / omega_h
    crit = np.argsort(np.abs(lam.real) + np.abs(np.abs(lam.imag) - omega_h))[:2]
    mult = np.exp(np.delete(lam, crit) * T)
    mult = mult[np.argsort(-np.abs(mult))]
    n_uns = int(np.sum(np.abs(mult) > 1.0))
    z = like.z.copy()
    z[: cyc.nx] = 0.0
    z[cyc.nx], z[cyc.nx + 1] = T, speed
    ny = like.pt.amplitude.shape[0]
    pt = BranchPoint(
        speed=float(speed),
        period_s=float(T),
        amplitude=np.zeros(ny),
        half_p2p=np.zeros(ny),
        multipliers=mult,
        floquet_max_abs=float(np.abs(mult[0])) if mult.size else 0.0,
        stable=n_uns == 0,
        n_unstable=n_uns,
        x0=np.zeros(cyc.nx),
        dv_ds=0.0,
        kind="HB",
    )
    return _Raw(z, like.t, like.M, pt, True, "branch ends at a Hopf point of straight running")


def _near_hopf(hopf: Sequence[tuple[float, float]], v: float, tol: float):
    best = min(hopf, key=lambda h: abs(h[0] - v), default=None)
    return best if best is not None and abs(best[0] - v) <= tol else None


# =========================================================================== one-parameter runs
def _run_direction(
    cyc: _CycleSystem,
    start: _Raw,
    v_min: float,
    v_max: float,
    ds: float,
    ds_min: float,
    ds_max: float,
    max_points: int,
    shrink: float,
    period_max: float,
    omega: np.ndarray,
    ref_amp: float,
    hopf: Sequence[tuple[float, float]] = (),
    allow_close: bool = True,
) -> tuple[list[_Raw], str, bool, bool]:
    """Continue from start along start.t. Returns (points without start, message, normal, closed).

    A cycle that shrinks (amplitude below shrink·max(branch maximum, ref_amp)) ends the run; if
    a Hopf point of x = 0 is near, the branch is closed there with a zero-amplitude "HB" point.
    """
    nx = cyc.nx
    iv = nx + 1
    pts: list[_Raw] = []
    cur = start
    cyc.reanchor(cur.z)
    out = cyc.jacobian(cur.z)
    if out is None:
        return pts, f"branch lost: Jacobian failed at v = {cur.z[iv] / KMH:.2f} km/h", False, False
    J = out[1]
    amp_max = max(ref_amp, float(np.max(start.pt.amplitude)))
    v0, T0, amp0 = start.z[iv], start.z[nx], start.pt.amplitude
    dir0 = math.copysign(1.0, start.t[iv]) if start.t[iv] != 0 else 0.0
    nfold = 0
    while len(pts) < max_points:
        z_pred = cur.z + ds * cur.t
        a = omega * cur.t
        z_new, its = _correct(cyc, z_pred, a, float(a @ z_pred), J)
        ok = z_new is not None
        if ok and ds > 4 * ds_min:
            # cheap checks before the Jacobian: the secant must follow the tangent, and the
            # cycle's size must not jump (the corrector can fall onto x = 0, which solves the
            # shooting equations for any period)
            d = z_new - cur.z
            cos = float(np.sum(omega * d * cur.t)) / max(
                math.sqrt(float(np.sum(omega * d * d))), 1e-300
            )
            ratio = np.linalg.norm(z_new[:nx]) / max(np.linalg.norm(cur.z[:nx]), 1e-300)
            ok = cos > 0.9 and 0.5 < ratio < 2.0
        ok = ok and cyc.reanchor(z_new)
        if ok:
            out_new = cyc.jacobian(z_new)
            ok = out_new is not None
        if ok:
            t_new = _tangent(out_new[1], omega, cur.t)
            ok = t_new is not None
        if ok and float(np.sum(omega * t_new * cur.t)) < 0.8 and ds > 4 * ds_min:
            ok = False  # sharp turn: step too long
        if not ok:
            cyc.reanchor(cur.z)
            ds *= 0.5
            if ds < ds_min:
                msg = f"branch lost: corrector failed at v = {cur.z[iv] / KMH:.2f} km/h"
                return pts, msg, False, False
            continue
        _, J, M = out_new
        T_new = z_new[nx]
        pt = cyc.point(z_new, M, t_new)
        if not cyc.sh.mesh_ok(T_new, cyc.m):
            # the period moved the RK4 step out of range: new mesh from the next step on (the
            # next corrector absorbs the O(h^4) change; J stays a good chord matrix)
            cyc.m = cyc.sh.segments_for(T_new)
        new = _Raw(z_new, t_new, M, pt)
        # boundary
        v_new = z_new[iv]
        if v_new > v_max or v_new < v_min:
            vb = v_max if v_new > v_max else v_min
            ev = np.zeros(cyc.nz)
            ev[iv] = 1.0
            s = (vb - cur.z[iv]) / (v_new - cur.z[iv])
            cyc.reanchor(cur.z)
            z_b, _ = _correct(cyc, cur.z + s * (z_new - cur.z), ev, vb, J)
            if z_b is not None and cyc.reanchor(z_b):
                out_b = cyc.jacobian(z_b)
                if out_b is not None:
                    t_b = _tangent(out_b[1], omega, cur.t)
                    if t_b is not None:
                        pts.append(_Raw(z_b, t_b, out_b[2], cyc.point(z_b, out_b[2], t_b)))
            return pts, f"reached boundary v = {vb / KMH:.2f} km/h", True, False
        pts.append(new)
        if (
            np.sign(new.t[iv]) != np.sign(cur.t[iv])
            and float(np.max(pt.amplitude)) >= 0.1 * amp_max
        ):
            nfold += 1
        # closed loop: back at the start speed, same direction, same cycle
        if allow_close and nfold >= 2 and dir0 != 0:
            dv_prev, dv_new = cur.z[iv] - v0, v_new - v0
            if dv_prev * dv_new <= 0 and math.copysign(1.0, v_new - cur.z[iv]) == dir0:
                s = dv_prev / (dv_prev - dv_new) if dv_prev != dv_new else 0.0
                amp_i = cur.pt.amplitude + s * (pt.amplitude - cur.pt.amplitude)
                T_i = cur.z[nx] + s * (T_new - cur.z[nx])
                if np.max(np.abs(amp_i - amp0)) < 0.02 * np.max(amp0) and abs(T_i - T0) < 0.01 * T0:
                    return pts, "closed loop (isola)", True, True
        amp_now = float(np.max(pt.amplitude))
        amp_max = max(amp_max, amp_now)
        folded = np.sign(new.t[iv]) != np.sign(cur.t[iv])
        small = amp_now < shrink * amp_max or (folded and amp_now < 0.1 * amp_max)
        if small:
            h = _near_hopf(hopf, v_new, 1.0)
            if folded and amp_now >= shrink * amp_max and h is None:
                small = False  # a genuine fold of small cycles
        if small:
            h = _near_hopf(hopf, v_new, 1.0)
            if folded:
                pts.pop()  # passed through the Hopf point: drop the reflected point
            if h is not None:
                pts.append(_hopf_raw(cyc, h[0], h[1], pts[-1] if pts else cur))
                return (
                    pts,
                    f"cycle shrank to the Hopf point at v = {h[0] / KMH:.2f} km/h",
                    True,
                    False,
                )
            return pts, f"cycle shrank to equilibrium at v = {v_new / KMH:.2f} km/h", True, False
        if T_new > period_max:
            return (
                pts,
                f"period exceeds {period_max:.2f} s at v = {v_new / KMH:.2f} km/h",
                True,
                False,
            )
        ds = _next_step(ds, its, z_new - (cur.z + ds * cur.t), omega, ds_min, ds_max)
        cur = new
    return (
        pts,
        f"maximum of {max_points} points reached at v = {cur.z[iv] / KMH:.2f} km/h",
        False,
        False,
    )


def _phi_pd(mult: np.ndarray) -> float:
    real_neg = mult[(np.abs(mult.imag) <= 1e-9 * np.maximum(1.0, np.abs(mult))) & (mult.real < 0)]
    return float(np.max(np.abs(real_neg))) - 1.0 if real_neg.size else -1.0


def _phi_ns(mult: np.ndarray) -> float:
    cplx = mult[np.abs(mult.imag) > 1e-9 * np.maximum(1.0, np.abs(mult))]
    return float(np.max(np.abs(cplx))) - 1.0 if cplx.size else -1.0


def _refine_fold(cyc: _CycleSystem, a: _Raw, b: _Raw, omega: np.ndarray):
    """Newton on the minimally augmented system from the endpoint nearer the fold."""
    iv = cyc.nx + 1
    wa, wb = abs(a.t[iv]), abs(b.t[iv])
    z0 = (wb * a.z + wa * b.z) / (wa + wb) if wa + wb > 0 else a.z
    start = a if wa <= wb else b
    cyc.reanchor(start.z)
    # put the interpolated guess back on the branch (arclength through it)
    z_g, _ = _correct(cyc, z0, omega * start.t, float((omega * start.t) @ z0), None)
    if z_g is None:
        z_g = start.z.copy()
    cyc.reanchor(z_g)
    try:
        fs = _FoldSystem(cyc, z_g)
    except RuntimeError:
        return None
    z = z_g.copy()
    for _ in range(12):
        out = fs.jacobian(z)
        if out is None:
            return None
        r, J, _ = out
        if np.max(np.abs(r[:-1])) < 1e-9 and abs(r[-1]) < 1e-8:
            break
        try:
            dz = np.linalg.solve(J, -r)
        except np.linalg.LinAlgError:
            return None
        z = z + dz
        if not cyc.valid(z):
            return None
    else:
        return None
    # must lie between the two bracketing points in speed (±small margin)
    lo, hi = sorted([a.z[iv], b.z[iv]])
    if not (lo - 0.5 <= z[iv] <= hi + 0.5):
        return None
    cyc.reanchor(z)
    out = cyc.jacobian(z)
    if out is None:
        return None
    t = _tangent(out[1], omega, a.t)
    return _Raw(z, t, out[2], cyc.point(z, out[2], t, kind="LPC"))


def _refine_crossing(cyc: _CycleSystem, a: _Raw, b: _Raw, phi, omega: np.ndarray, kind: str):
    """Secant on phi(multipliers) along the branch between a and b."""
    fa, fb = phi(a.pt.multipliers), phi(b.pt.multipliers)
    za, ta = a.z, a.t
    sa, sb = 0.0, float(np.sum(omega * ta * (b.z - za)))
    best = None
    cyc.reanchor(za)
    for _ in range(5):
        if fb == fa:
            break
        s = sa - fa * (sb - sa) / (fb - fa)
        z_pred = za + s * ta
        aa = omega * ta
        z, _ = _correct(cyc, z_pred, aa, float(aa @ z_pred), None)
        if z is None:
            break
        cyc.reanchor(z)
        out = cyc.jacobian(z)
        cyc.reanchor(za)
        if out is None:
            break
        t = _tangent(out[1], omega, ta)
        pt = cyc.point(z, out[2], t, kind=kind)
        best = _Raw(z, t, out[2], pt)
        f = phi(pt.multipliers)
        if abs(f) < 1e-6:
            break
        if np.sign(f) == np.sign(fa):
            sa, fa = s, f
        else:
            sb, fb = s, f
    return best


def _special(raw: _Raw, kind: str, index: int, refined: bool, msg: str = "") -> SpecialPoint:
    p = raw.pt
    return SpecialPoint(
        kind,
        p.speed,
        p.period_s,
        p.amplitude.copy(),
        p.floquet_max_abs,
        p.multipliers.copy(),
        p.x0.copy(),
        index,
        refined,
        msg,
    )


def _interp_raw(cyc: _CycleSystem, a: _Raw, b: _Raw, s: float, kind: str) -> _Raw:
    z = a.z + s * (b.z - a.z)
    pa, pb = a.pt, b.pt
    pt = BranchPoint(
        speed=float(z[cyc.nx + 1]),
        period_s=float(z[cyc.nx]),
        amplitude=pa.amplitude + s * (pb.amplitude - pa.amplitude),
        half_p2p=pa.half_p2p + s * (pb.half_p2p - pa.half_p2p),
        multipliers=pa.multipliers,
        floquet_max_abs=pa.floquet_max_abs + s * (pb.floquet_max_abs - pa.floquet_max_abs),
        stable=pa.stable,
        n_unstable=pa.n_unstable,
        x0=cyc.x0(z),
        dv_ds=0.0,
        kind=kind,
    )
    return _Raw(z, a.t, a.M, pt)


def _detect(cyc: _CycleSystem, raws: list[_Raw], omega: np.ndarray, refine: bool):
    """Insert refined special points between consecutive points; returns (raws, specials)."""
    iv = cyc.nx + 1
    out: list[_Raw] = [raws[0]]
    for a, b in zip(raws[:-1], raws[1:]):
        found: list[tuple[_Raw, str, bool, str]] = []
        if a.pt.kind == "HB" or b.pt.kind == "HB":
            out.append(b)
            continue
        lpc = np.sign(a.t[iv]) != np.sign(b.t[iv]) and a.t[iv] != 0
        if lpc:
            r = _refine_fold(cyc, a, b, omega) if refine else None
            if r is None:
                s = a.t[iv] / (a.t[iv] - b.t[iv])
                found.append((_interp_raw(cyc, a, b, s, "LPC"), "LPC", False, "interpolated"))
            else:
                found.append((r, "LPC", True, ""))
        for kind, phi in (("PD", _phi_pd), ("NS", _phi_ns)):
            fa, fb = phi(a.pt.multipliers), phi(b.pt.multipliers)
            if fa * fb < 0:
                r = _refine_crossing(cyc, a, b, phi, omega, kind) if refine else None
                if r is None:
                    s = fa / (fa - fb)
                    found.append((_interp_raw(cyc, a, b, s, kind), kind, False, "interpolated"))
                else:
                    found.append((r, kind, True, ""))
        if a.pt.n_unstable != b.pt.n_unstable and not found:
            s = 0.5
            found.append(
                (
                    _interp_raw(cyc, a, b, s, "BP"),
                    "BP",
                    False,
                    "real multiplier crossed +1 without a fold (branch point?)",
                )
            )
        sa = [float(np.sum(omega * a.t * (r.z - a.z))) for r, *_ in found]
        for k in np.argsort(sa):
            r, kind, refined, msg = found[k]
            r.pt.kind, r.refined, r.msg = kind, refined, msg
            out.append(r)
        out.append(b)
    specials = [_special(r, r.pt.kind, i, r.refined, r.msg) for i, r in enumerate(out) if r.pt.kind]
    return out, specials


def _start_raw(cyc: _CycleSystem, z: np.ndarray, omega: np.ndarray, orient: np.ndarray | None):
    cyc.reanchor(z)
    out = cyc.jacobian(z)
    if out is None:
        return None
    t = _tangent(out[1], omega, None)
    if t is None:
        return None
    if orient is not None and float(np.sum(omega * t * orient)) < 0:
        t = -t
    return _Raw(z, t, out[2], cyc.point(z, out[2], t))


def _assemble(
    cyc: _CycleSystem,
    back: list[_Raw],
    start: _Raw,
    fwd: list[_Raw],
    msgs: tuple[str, str],
    normal: tuple[bool, bool],
    closed: bool,
    omega: np.ndarray,
    refine: bool,
    model: Model,
) -> Branch:
    for r in back:  # orient the backward tangents along the branch
        r.t = -r.t
        r.pt.dv_ds = -r.pt.dv_ds
    raws = back[::-1] + [start] + fwd
    if closed:
        raws.append(start)
    raws, specials = _detect(cyc, raws, omega, refine)
    status = BRANCH_COMPLETE if all(normal) else BRANCH_INCOMPLETE
    msg = f"backward: {msgs[0]}; forward: {msgs[1]}" if not closed else msgs[1]
    if back and back[-1].pt.kind == "HB" and len(back) == 1:
        msg = f"from the Hopf point at {back[0].pt.speed_kmh:.2f} km/h: {msgs[1]}"
    return Branch(
        [r.pt for r in raws],
        specials,
        status,
        msg,
        msgs,
        cyc.scale.copy(),
        closed,
        tuple(model.output_names),
    )


def continue_cycles(
    model: Model,
    ps: ParamSet,
    orbit: PeriodicOrbit,
    v_min: float,
    v_max: float,
    ds: float = 0.1,
    ds_min: float = 1e-3,
    ds_max: float = 2.0,
    max_points: int = 300,
    shrink: float = 0.02,
    period_factor: float = 10.0,
    refine: bool = True,
    scale: np.ndarray | None = None,
    hopf: Sequence[tuple[float, float]] = (),
    ref_amplitude: float = 0.0,
) -> Branch:
    """Pseudo-arclength continuation in speed (m/s) of the branch through a converged orbit,
    both ways, until each end reaches [v_min, v_max], closes (isola), shrinks to an equilibrium
    (amplitude below ``shrink`` × the branch maximum), exceeds period_factor × the start period,
    or is lost. ds: initial step in the weighted arclength (speed part in m/s). hopf: Hopf
    points (speed m/s, ω rad/s) of x = 0, where a shrinking branch is closed; ref_amplitude (SI):
    amplitude scale of the shrink test besides the branch's own maximum."""
    if not orbit.converged:
        return Branch([], [], BRANCH_FAILED, f"start orbit not converged: {orbit.message}")
    sh = get_shooter(model)
    p = model.pvec(ps, orbit.speed)
    if scale is None:
        _, X, _ = sh.trajectory(orbit.x0, orbit.period_s, p, sh.segments_for(orbit.period_s))
        scale = orbit_scale(X)
    cyc = _CycleSystem(model, ps, scale, orbit.period_s)
    omega = _weights(cyc, cyc.nz)
    z0 = cyc.z_of(orbit.x0, orbit.period_s, orbit.speed)
    orient = np.zeros(cyc.nz)
    orient[cyc.nx + 1] = 1.0
    start = _start_raw(cyc, z0, omega, orient)
    if start is None:
        return Branch([], [], BRANCH_FAILED, "tangent at the start orbit failed")
    return _continue_from(
        cyc,
        start,
        model,
        v_min,
        v_max,
        ds,
        ds_min,
        ds_max,
        max_points,
        shrink,
        period_factor * orbit.period_s,
        omega,
        refine,
        ref_amplitude,
        hopf,
    )


def _continue_from(
    cyc,
    start,
    model,
    v_min,
    v_max,
    ds,
    ds_min,
    ds_max,
    max_points,
    shrink,
    period_max,
    omega,
    refine,
    ref_amp,
    hopf=(),
    both: bool = True,
    head: list[_Raw] | None = None,
) -> Branch:
    m0 = cyc.m
    fwd, msg_f, ok_f, closed = _run_direction(
        cyc,
        start,
        v_min,
        v_max,
        ds,
        ds_min,
        ds_max,
        max_points,
        shrink,
        period_max,
        omega,
        ref_amp,
        hopf,
    )
    back: list[_Raw] = []
    msg_b, ok_b = "Hopf point", True
    if not closed and both:
        cyc.m = m0
        rev = _Raw(start.z, -start.t, start.M, start.pt)
        back, msg_b, ok_b, _ = _run_direction(
            cyc,
            rev,
            v_min,
            v_max,
            ds,
            ds_min,
            ds_max,
            max_points,
            shrink,
            period_max,
            omega,
            ref_amp,
            hopf,
            allow_close=False,
        )
    if head:
        back = back + head
    return _assemble(
        cyc, back, start, fwd, (msg_b, msg_f), (ok_b, ok_f), closed, omega, refine, model
    )


def branch_from_hopf(
    model: Model,
    ps: ParamSet,
    speed: float,
    v_min: float,
    v_max: float,
    amplitude_rad: float = math.radians(0.05),
    ds: float = 0.1,
    ds_min: float = 1e-3,
    ds_max: float = 2.0,
    max_points: int = 300,
    shrink: float = 0.02,
    period_factor: float = 10.0,
    refine: bool = True,
    hopf: Sequence[tuple[float, float]] = (),
    ref_amplitude: float = 0.0,
) -> Branch:
    """Branch of cycles born at a Hopf point of x = 0 at ``speed`` (m/s).

    Two small cycles whose wheel amplitude is about amplitude_rad and 2·amplitude_rad (sized
    along the critical eigenvector, speed free) give the start point and the direction; the
    branch starts with the zero-amplitude "HB" point and is continued away from it.
    """
    p = model.pvec(ps, speed)
    lam, vec = np.linalg.eig(np.asarray(model.jac_x(np.zeros(model.nx), p)))
    cand = np.where(lam.imag > 1e-6, np.abs(lam.real), np.inf)
    k = int(np.argmin(cand))
    if not np.isfinite(cand[k]):
        return Branch([], [], BRANCH_FAILED, "no oscillatory critical eigenvalue at the Hopf point")
    om = float(lam[k].imag)
    q = vec[:, k]
    nw = max(1, len(model.wheels))
    yr = np.asarray(model.h(q.real, p)).ravel()[:nw]
    yi = np.asarray(model.h(q.imag, p)).ravel()[:nw]
    q = q / max(float(np.max(np.hypot(yr, yi))), 1e-300)
    T = 2 * math.pi / om
    ref = math.radians(1.0)  # state scales of a 1-degree cycle of that shape
    scale = np.maximum(ref * np.abs(q), 1e-3 * ref * np.max(np.abs(q)))
    cyc = _CycleSystem(model, ps, scale, T)
    omega = _weights(cyc, cyc.nz)
    pts = []
    xr = np.real(q)
    for eps in (amplitude_rad, 2 * amplitude_rad):
        z = cyc.z_of(eps * xr, T, speed)
        cyc.reanchor(z)
        a = np.zeros(cyc.nz)
        a[: cyc.nx] = cyc.W * xr / np.linalg.norm(cyc.W * xr)
        z_s, _ = _correct(cyc, z, a, float(a @ z), None, max_iter=20)
        if z_s is None:
            return Branch([], [], BRANCH_FAILED, f"no small cycle near the Hopf point (ε = {eps})")
        pts.append(z_s)
        T = z_s[cyc.nx]
    start = _start_raw(cyc, pts[1], omega, pts[1] - pts[0])
    if start is None:
        return Branch([], [], BRANCH_FAILED, "tangent at the Hopf start point failed")
    head = [_hopf_raw(cyc, speed, om, start)]
    return _continue_from(
        cyc,
        start,
        model,
        v_min,
        v_max,
        ds,
        ds_min,
        ds_max,
        max_points,
        shrink,
        period_factor * T,
        omega,
        refine,
        ref_amplitude,
        hopf,
        both=False,
        head=head,
    )


def cycles_at(model: Model, ps: ParamSet, branch: Branch, speed: float) -> list[PeriodicOrbit]:
    """All cycles of a branch at one speed (m/s), each polished by shooting."""
    out: list[PeriodicOrbit] = []
    pts = branch.points
    for a, b in zip(pts[:-1], pts[1:]):
        if (a.speed - speed) * (b.speed - speed) > 0 or a.speed == b.speed:
            continue
        s = (speed - a.speed) / (b.speed - a.speed)
        x0 = a.x0 + s * (b.x0 - a.x0)
        T = a.period_s + s * (b.period_s - a.period_s)
        orb = shoot(model, ps, speed, x0, T, scale=branch.scale if branch.scale.size else None)
        if orb.converged and not any(
            np.max(np.abs(o.amplitude - orb.amplitude))
            < 1e-6 * max(1e-12, orb.amplitude.max()) + 1e-9
            for o in out
        ):
            out.append(orb)
    return out


# =========================================================================== equilibrium
def equilibrium_stability(
    model: Model, ps: ParamSet, v_min: float, v_max: float, n: int = 120
) -> EquilibriumStability:
    """Eigenvalues of the Jacobian at x = 0 on a speed grid; Hopf points refined by Brent."""
    vs = np.linspace(v_min, v_max, max(n, 2))
    P = np.array([model.pvec(ps, v) for v in vs])
    x0 = np.zeros(model.nx)
    f0 = np.asarray(model.f.map(len(vs))(np.zeros((model.nx, len(vs))), P.T))
    is_eq = bool(np.max(np.abs(f0)) < 1e-9)
    Js = np.asarray(model.jac_x.map(len(vs))(np.zeros((model.nx, len(vs))), P.T))
    Js = Js.reshape(model.nx, len(vs), model.nx).transpose(1, 0, 2)

    def maxre(v):
        lam = np.linalg.eigvals(np.asarray(model.jac_x(x0, model.pvec(ps, v))))
        return float(np.max(lam.real))

    mr = np.array([np.max(np.linalg.eigvals(J).real) for J in Js])
    hopf = []
    for i in range(len(vs) - 1):
        if mr[i] * mr[i + 1] < 0:
            vh = brentq(maxre, vs[i], vs[i + 1], xtol=1e-8)
            lam = np.linalg.eigvals(np.asarray(model.jac_x(x0, model.pvec(ps, vh))))
            om = float(abs(lam[np.argmax(lam.real)].imag))
            hopf.append((float(vh), om))
    msg = "ok" if is_eq else "x = 0 is not an equilibrium of this model"
    return EquilibriumStability(vs, mr, hopf, is_eq, msg)


# =========================================================================== all branches
def _on_branches(
    branches: list[Branch], speed: float, amp: np.ndarray, period: float | None, rtol: float
) -> bool:
    """True if a branch has a cycle at this speed with amplitudes within rtol (and period within
    2 %, if given)."""
    for br in branches:
        pts = br.points
        for a, b in zip(pts[:-1], pts[1:]):
            if (a.speed - speed) * (b.speed - speed) > 0 or a.speed == b.speed:
                continue
            s = (speed - a.speed) / (b.speed - a.speed)
            ai = a.amplitude + s * (b.amplitude - a.amplitude)
            if np.max(np.abs(ai - amp)) > rtol * max(float(np.max(amp)), 1e-12):
                continue
            if period is not None:
                Ti = a.period_s + s * (b.period_s - a.period_s)
                if abs(Ti - period) > 0.02 * period:
                    continue
            return True
    return False


def find_branches(
    model: Model,
    ps: ParamSet,
    v_min: float,
    v_max: float,
    equilibrium: EquilibriumStability | None = None,
    n_probe: int = 12,
    excitations_rad: Sequence[float] = (math.radians(10.0),),
    t_probe: float = 30.0,
    hopf: bool = True,
    **kw,
) -> tuple[list[Branch], list[str]]:
    """All cycle branches found in [v_min, v_max] (m/s).

    Probes n_probe speeds with the ensemble simulator from each excitation; every run that ends
    on a cycle not on a known branch seeds a shooting solve and a two-way continuation. Then,
    if ``hopf``, every Hopf point of x = 0 without a branch ending near it starts a branch.
    Returns (branches, notes).
    """
    notes: list[str] = []
    branches: list[Branch] = []
    hopf_pts = equilibrium.hopf if equilibrium is not None else []
    lo, hi = v_min + 0.02 * (v_max - v_min), v_max - 0.02 * (v_max - v_min)
    speeds = np.linspace(lo, hi, n_probe)
    cases = [(v, a) for a in excitations_rad for v in speeds]
    x0 = np.array([model.excite(a, ps) for _, a in cases])
    P = np.array([model.pvec(ps, v) for v, _ in cases])
    res = simulate(model, x0, P, t_probe, window=min(3.0, t_probe / 2))
    nw = max(1, len(model.wheels))
    amp_last = np.maximum(np.abs(res.window_max[:, -1]), np.abs(res.window_min[:, -1]))
    amp_prev = np.maximum(np.abs(res.window_max[:, -2]), np.abs(res.window_min[:, -2]))
    scale_amp = float(np.max(np.where(res.ok[:, None], amp_last[:, :nw], 0.0)))
    order = np.argsort(-np.max(amp_last[:, :nw], axis=1))
    for i in order:
        v = cases[i][0]
        a_i = amp_last[i, :nw]
        if not res.ok[i]:
            notes.append(f"probe at {v / KMH:.1f} km/h: {res.message[i]}")
            continue
        if a_i.max() < 1e-3 * max(scale_amp, 1e-9) or a_i.max() < 0.5 * amp_prev[i, :nw].max():
            continue  # decayed or decaying
        if _on_branches(branches, v, amp_last[i], None, 0.05):
            continue
        t, X, msg = trajectory(model, res.xf[i], P[i], 5.0, record_every=1)
        seed = seed_from_trajectory(model, t, X, P[i]) if msg == "ok" else None
        if seed is None or not seed.ok:
            notes.append(f"probe at {v / KMH:.1f} km/h: no seed ({seed.message if seed else msg})")
            continue
        orb = shoot(model, ps, v, seed.x0, seed.period_s, max_iter=15)
        if not orb.converged:
            notes.append(f"probe at {v / KMH:.1f} km/h: shooting failed ({orb.message})")
            continue
        if _on_branches(branches, v, orb.amplitude, orb.period_s, 0.1):
            continue
        br = continue_cycles(
            model, ps, orb, v_min, v_max, hopf=hopf_pts, ref_amplitude=scale_amp, **kw
        )
        branches.append(br)
        notes.append(f"branch seeded at {v / KMH:.1f} km/h: {br.message}")
    if hopf and equilibrium is not None:
        for vh, _ in equilibrium.hopf:
            if any(
                p.kind == "HB" and abs(p.speed - vh) < 1e-3 for br in branches for p in br.points
            ):
                continue  # a known branch already ends at this Hopf point
            br = branch_from_hopf(model, ps, vh, v_min, v_max, hopf=hopf_pts, **kw)
            branches.append(br)
            notes.append(f"branch from Hopf point {vh / KMH:.2f} km/h: {br.message}")
    return branches, notes


def coexistence_kmh(
    branches: list[Branch], equilibrium: EquilibriumStability | None, v_min: float, v_max: float
) -> list[tuple[float, float]]:
    """Speed intervals (km/h) with more than one attractor: stable x = 0 and/or stable cycles.

    Counts, between consecutive breakpoints (all branch speeds and Hopf points), the stable
    equilibrium plus every stable branch segment covering the interval; edges fall on folds,
    stability changes of cycles or Hopf points. Independent of any excitation protocol.
    """
    segs = [s for br in branches for s in br.segments()]
    bps = {v_min, v_max}
    bps.update(v for a, b, _ in segs for v in (a, b) if v_min < v < v_max)
    if equilibrium is not None:
        bps.update(v for v, _ in equilibrium.hopf if v_min < v < v_max)
    bps = sorted(bps)
    eq_iv = equilibrium.stable_intervals() if equilibrium is not None else []
    flags = []
    for a, b in zip(bps[:-1], bps[1:]):
        mid = 0.5 * (a + b)
        n = sum(1 for lo, hi in eq_iv if lo <= mid <= hi)
        n += sum(1 for lo, hi, st in segs if st and lo < mid < hi)
        flags.append((a, b, n >= 2))
    out: list[tuple[float, float]] = []
    for a, b, f in flags:
        if not f:
            continue
        if out and abs(out[-1][1] - a / KMH) < 1e-12:
            out[-1] = (out[-1][0], b / KMH)
        else:
            out.append((a / KMH, b / KMH))
    return out


def trigger_threshold(
    branches: list[Branch], equilibrium: EquilibriumStability | None = None
) -> ThresholdCurve:
    """Saddle-cycle amplitude vs speed (the smallest disturbance that triggers shimmy).

    Runs of consecutive points with exactly one unstable multiplier (and the folds that end
    them), restricted to speeds where x = 0 is stable if ``equilibrium`` is given.
    """
    segs = []
    names: tuple[str, ...] = ()
    for br in branches:
        names = names or br.output_names
        run: list[BranchPoint] = []
        for p in br.points + [None]:
            keep = p is not None and (p.n_unstable == 1 or p.kind == "LPC")
            if keep and equilibrium is not None:
                keep = equilibrium.stable_at(p.speed)
            if keep:
                run.append(p)
                continue
            if sum(1 for q in run if q.n_unstable == 1 and not q.kind) >= 1 and len(run) >= 2:
                run.sort(key=lambda q: q.speed)
                segs.append(
                    (np.array([q.speed / KMH for q in run]), np.array([q.amplitude for q in run]))
                )
            run = [p] if p is not None and p.kind == "LPC" else []
    segs.sort(key=lambda s: s[0][0])
    return ThresholdCurve(segs, names)


def stability_report(
    model: Model,
    ps: ParamSet,
    v_min: float,
    v_max: float,
    n_probe: int = 12,
    excitations_rad: Sequence[float] = (math.radians(10.0),),
    t_probe: float = 30.0,
    hopf: bool = True,
    n_eq: int = 120,
    **kw,
) -> StabilityReport:
    """Straight-running stability, all cycle branches, folds, coexistence intervals and the
    trigger threshold in [v_min, v_max] (m/s). Extra keywords go to :func:`continue_cycles`."""
    if not (0 <= v_min < v_max):
        raise ParameterError("speed", f"need 0 <= v_min < v_max, got {v_min}, {v_max}")
    t0 = time.perf_counter()
    eq = equilibrium_stability(model, ps, v_min, v_max, n_eq)
    branches, notes = find_branches(
        model, ps, v_min, v_max, eq, n_probe, excitations_rad, t_probe, hopf, **kw
    )
    co = coexistence_kmh(branches, eq, v_min, v_max)
    thr = trigger_threshold(branches, eq)
    special = [s for br in branches for s in br.special]
    folds = sorted(s.speed_kmh for s in special if s.kind == "LPC")
    bad = [br for br in branches if br.status != BRANCH_COMPLETE]
    status = 1 if bad else 0
    msg = "; ".join(notes) if notes else "no cycles found"
    return StabilityReport(
        model.name,
        v_min,
        v_max,
        eq,
        branches,
        co,
        thr,
        folds,
        special,
        time.perf_counter() - t0,
        status,
        msg,
    )


# =========================================================================== two parameters
def continue_fold(
    model: Model,
    ps: ParamSet,
    fold: SpecialPoint,
    param: str | Sequence[str],
    v_min: float,
    v_max: float,
    q_min: float | None = None,
    q_max: float | None = None,
    ds: float = 0.3,
    ds_min: float = 1e-3,
    ds_max: float = 1.5,
    max_points: int = 200,
    scale: np.ndarray | None = None,
) -> FoldCurve:
    """Continue a fold of cycles (LPC) in (speed, param) with the minimally augmented system.

    param: SI parameter name, a list of names moved together, or "mu" (all adhesion
    coefficients). Ends at the speed range, the parameter range (default: the specs' range),
    a closed curve, or when lost.
    """
    label, idx = _param_indices(model, param)
    vals = {ps.values[model.params[i].name] for i in idx}
    if len(vals) != 1:
        raise ParameterError(label, "the grouped parameters must have one common value")
    q0 = vals.pop()
    lo = max(model.params[i].lo for i in idx) if q_min is None else q_min
    hi = min(model.params[i].hi for i in idx) if q_max is None else q_max
    sh = get_shooter(model)
    p = model.pvec(ps, fold.speed)
    if scale is None:
        _, X, _ = sh.trajectory(fold.x0, fold.period_s, p, sh.segments_for(fold.period_s))
        scale = orbit_scale(X)
    cyc = _CycleSystem(model, ps, scale, fold.period_s, idx)
    qs = (hi - lo) / 30.0
    omega = _weights(cyc, cyc.nz, qs)
    z = cyc.z_of(fold.x0, fold.period_s, fold.speed, q0)
    cyc.reanchor(z)
    try:
        fs = _FoldSystem(cyc, z)
    except RuntimeError as e:
        return FoldCurve(
            label,
            np.zeros(0),
            np.zeros(0),
            np.zeros(0),
            np.zeros((0, model.ny)),
            BRANCH_FAILED,
            str(e),
        )
    # polish the start on the fold with q fixed
    a = np.zeros(cyc.nz)
    a[-1] = 1.0
    z, _ = _correct(fs, z, a, q0, None, max_iter=15)
    if z is None:
        return FoldCurve(
            label,
            np.zeros(0),
            np.zeros(0),
            np.zeros(0),
            np.zeros((0, model.ny)),
            BRANCH_FAILED,
            "start point: Newton on the fold system failed",
        )
    iv, iq = cyc.nx + 1, cyc.nx + 2
    fs.reanchor(z)
    out = fs.jacobian(z)
    t0 = _tangent(out[1], omega, None) if out is not None else None
    if t0 is None:
        return FoldCurve(
            label,
            np.zeros(0),
            np.zeros(0),
            np.zeros(0),
            np.zeros((0, model.ny)),
            BRANCH_FAILED,
            "start point: tangent failed",
        )
    if t0[iq] < 0:
        t0 = -t0

    def run(t_start, allow_close):
        pts = []
        zc, tc, J = z.copy(), t_start.copy(), out[1]
        fs.reanchor(zc)
        step = ds
        v_start = zc[iv]
        while len(pts) < max_points:
            zp = zc + step * tc
            aa = omega * tc
            zn, its = _correct(fs, zp, aa, float(aa @ zp), J)
            okk = zn is not None and fs.reanchor(zn)
            outn = fs.jacobian(zn) if okk else None
            tn = _tangent(outn[1], omega, tc) if outn is not None else None
            if tn is None or (float(np.sum(omega * tn * tc)) < 0.8 and step > 4 * ds_min):
                fs.reanchor(zc)
                step *= 0.5
                if step < ds_min:
                    return (
                        pts,
                        f"lost at v = {zc[iv] / KMH:.2f} km/h, {label} = {zc[iq]:.4g}",
                        False,
                    )
                continue
            J = outn[1]
            if not sh.mesh_ok(zn[cyc.nx], cyc.m):
                cyc.m = sh.segments_for(zn[cyc.nx])
                fs._cache = None
                outn = fs.jacobian(zn)
                if outn is None:
                    return pts, "re-mesh failed", False
                J = outn[1]
            for k, (blo, bhi, what) in enumerate(((v_min, v_max, "speed"), (lo, hi, label))):
                j = iv if k == 0 else iq
                if blo <= zn[j] <= bhi:
                    continue
                bound = bhi if zn[j] > bhi else blo
                e = np.zeros(cyc.nz)
                e[j] = 1.0
                sfr = (bound - zc[j]) / (zn[j] - zc[j])
                fs.reanchor(zc)
                zb, _ = _correct(fs, zc + sfr * (zn - zc), e, bound, None)
                if zb is not None:
                    pts.append(zb)
                where = (
                    (
                        f"{label} = {pts[-1][iq]:.4g}"
                        if k == 0
                        else f"v = {pts[-1][iv] / KMH:.2f} km/h"
                    )
                    if pts
                    else ""
                )
                return pts, f"reached {what} boundary at {where}", True
            pts.append(zn.copy())
            if (
                allow_close
                and len(pts) > 5
                and abs(zn[iq] - q0) < 0.5 * step * qs
                and (abs(zn[iv] - v_start) < 0.05 * max(1.0, v_start))
            ):
                return pts, "closed curve", True
            step = _next_step(step, its, zn - zp, omega, ds_min, ds_max)
            zc, tc = zn, tn
        return pts, "maximum number of points reached", False

    m0 = cyc.m
    up, msg_u, ok_u = run(t0, True)
    cyc.m = m0
    closed = msg_u == "closed curve"
    down, msg_d, ok_d = ([], "", True) if closed else run(-t0, False)
    zs = down[::-1] + [z] + up
    per, amps = [], []
    for zz in zs:
        pp = cyc.p(zz)
        m_ = sh.segments_for(zz[cyc.nx])
        _, _, Y = sh.trajectory(cyc.x0(zz), zz[cyc.nx], pp, m_)
        amps.append(orbit_amplitude(Y)[0])
        per.append(zz[cyc.nx])
    zs_a = np.array(zs)
    msg = (
        msg_u
        if closed
        else (f"starting towards smaller {label}: {msg_d}; towards larger {label}: {msg_u}")
    )
    return FoldCurve(
        label,
        zs_a[:, iv],
        zs_a[:, iq],
        np.array(per),
        np.array(amps),
        BRANCH_COMPLETE if (ok_u and ok_d) else BRANCH_INCOMPLETE,
        msg,
    )


def _on_curve(c: FoldCurve, v: float, q: float, qs: float, tol: float = 0.1) -> bool:
    """True if (v, q) lies within tol (v in m/s, q in units of qs) of the curve's polyline."""
    if c.speed.size < 2:
        return False
    P = np.column_stack([c.speed / V_SCALE, c.value / qs])
    x = np.array([v / V_SCALE, q / qs])
    a, d = P[:-1], P[1:] - P[:-1]
    s = np.clip(
        np.einsum("ij,ij->i", x - a, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300), 0.0, 1.0
    )
    return bool(np.min(np.linalg.norm(a + s[:, None] * d - x, axis=1)) < tol)


def fold_curves(
    model: Model,
    ps: ParamSet,
    param: str | Sequence[str],
    v_min: float,
    v_max: float,
    report: StabilityReport | None = None,
    **kw,
) -> list[FoldCurve]:
    """Fold-of-cycles curves in (speed, param) through every fold of the report's branches
    (computed if not given); a fold already on a computed curve is not continued again."""
    if report is None:
        report = stability_report(model, ps, v_min, v_max)
    curves: list[FoldCurve] = []
    _, idx = _param_indices(model, param)
    q_now = float(ps.values[model.params[idx[0]].name])
    qs = (min(model.params[i].hi for i in idx) - max(model.params[i].lo for i in idx)) / 30.0
    for br in report.branches:
        for sp in br.folds:
            if not sp.refined:
                continue
            if any(_on_curve(c, sp.speed, q_now, qs) for c in curves):
                continue
            curves.append(continue_fold(model, ps, sp, param, v_min, v_max, scale=br.scale, **kw))
    return curves
