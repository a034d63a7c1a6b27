"""The one pseudo-arclength engine: predictor, corrector, step control and stop rules.

A run follows the solution curve of n equations in n+1 unknowns z from a start point along its
unit tangent (weighted norm ||z||² = Σ ω z²): predictor z + ds·t, corrector on [F(z); ωt·z = b]
(chord steps with Broyden updates, then Newton), acceptance tests (the tangent may not turn
sharply), step control from the predictor error, and the stop rules: the boundaries of the box
(the last point is put on the boundary), a closed loop (:class:`LoopClosure` for cycle branches,
:class:`CurveClosure` for fold curves), the point limit, or the step falling below ds_min
(lost). Cycle branches in speed and fold curves in (speed, parameter) both run through
:func:`run`; what differs (extra acceptance tests, what a point carries, the problem's own end
rules and messages) is a :class:`Strategy`. The system is any object with ``nz``, ``shooting``,
``reanchor(z)``, ``remesh(z)``, ``residual(z)`` and ``jacobian(z)`` (:mod:`.systems`), and
optionally ``refresh_jacobian(z, J)``: it writes into the chord matrix the block its last
residual evaluated exactly (the fold system's shooting Jacobian), so that a chord step there
is nearly a Newton step; and ``residual_final(z)``: the residual at an iterate that the
contraction so far predicts to be the last, where a system may also evaluate what the point
after convergence needs (the fold system: the Jacobian's parameter columns, which
``reanchor`` then reuses). The corrector starts from the Euler predictor plus the parabola
through the previous point (:func:`quadratic_term`); the step control measures the Euler
predictor's error, as before.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from ..orbits import ShootingSystem
from .settings import DEFAULT, ContinuationSettings, StepLimits

__all__ = [
    "PacSystem",
    "PacPoint",
    "Bound",
    "RunEnd",
    "Strategy",
    "LoopClosure",
    "CurveClosure",
    "tangent",
    "quadratic_term",
    "correct",
    "next_step",
    "solve_point",
    "run",
    "run_both_ways",
]


class PacSystem(Protocol):
    """What the engine needs of a system: unknowns nz, the shooting system (its mesh
    ``shooting.m`` is saved and restored between directions), phase anchoring, evaluation."""

    nz: int
    shooting: ShootingSystem

    def reanchor(self, z: np.ndarray) -> bool: ...

    def remesh(self, z: np.ndarray) -> bool: ...

    def residual(self, z: np.ndarray) -> np.ndarray | None: ...

    def jacobian(self, z: np.ndarray) -> tuple | None: ...


@dataclass
class PacPoint:
    """A converged point: z (nz,), unit tangent t (nz,) (None where not computed), monodromy M
    (nx, nx) (or None), pt: what the strategy attaches (a BranchPoint on cycle branches);
    refined/msg: bookkeeping of special points inserted by the event detection."""

    z: np.ndarray
    t: np.ndarray | None
    M: np.ndarray | None
    pt: Any = None
    refined: bool = True
    msg: str = ""

    def reversed(self) -> PacPoint:
        """The same point with the tangent reversed (start of the other direction)."""
        return PacPoint(self.z, -self.t, self.M, self.pt)


@dataclass(frozen=True)
class Bound:
    """Box constraint lo <= z[index] <= hi of a run; name is used in messages."""

    index: int
    lo: float
    hi: float
    name: str


@dataclass
class RunEnd:
    """One direction of a run: points without the start, why it ended, whether normally
    (boundary, closed loop, a problem's end rule) and whether it closed on itself."""

    points: list[PacPoint]
    message: str
    normal: bool
    closed: bool = False


class Strategy:
    """The problem-specific part of a run; the defaults add nothing.

    bounds: box of the run; boundary_chord: land on a boundary with the chord matrix (else a
    fresh Newton); boundary_tangent: compute tangent and payload at the landing point;
    fresh_jacobian_after_remesh: recompute the chord matrix when the mesh changes.
    """

    bounds: Sequence[Bound] = ()
    boundary_chord: bool = False
    boundary_tangent: bool = False
    fresh_jacobian_after_remesh: bool = False

    def precheck(self, cur: PacPoint, z_new: np.ndarray) -> bool:
        """Cheap test of a corrected point before its Jacobian (long steps only)."""
        return True

    def payload(self, z: np.ndarray, M: np.ndarray | None, t: np.ndarray | None) -> Any:
        """What an accepted point carries."""
        return None

    def stop(
        self, cur: PacPoint, new: PacPoint, pts: list[PacPoint], ds: float
    ) -> tuple[str, bool, bool] | None:
        """End rule after an accepted point (pts ends with new and may be edited):
        (message, normal, closed) to stop, None to go on."""
        return None

    def lost(self, z: np.ndarray) -> str:
        return "lost: the step fell below ds_min"

    def start_failed(self, z: np.ndarray) -> str:
        return "Jacobian failed at the start point"

    def reached(self, k: int, value: float, pts: list[PacPoint]) -> str:
        return f"reached the {self.bounds[k].name} boundary"

    def exhausted(self, z: np.ndarray, max_points: int) -> str:
        return "maximum number of points reached"


# =========================================================================== building blocks
def tangent(J: np.ndarray, omega: np.ndarray, prev: np.ndarray | None) -> np.ndarray | None:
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


def quadratic_term(
    cur: PacPoint,
    prev: PacPoint | None,
    ds: float,
    omega: np.ndarray,
    settings: ContinuationSettings = DEFAULT,
) -> np.ndarray:
    """Second-order term ds²·c (nz,) of the predictor from the previous point: the parabola
    z(σ) = z + σt + σ²c through prev, σ the arclength projection on cur's tangent t (so the
    corrector starts on its constraint, ωt·c = 0). Zero without a usable previous point or
    where the term exceeds ``quadratic_predictor_max`` × ds (a sharp turn: Euler is safer)."""
    zero = np.zeros_like(cur.z)
    if prev is None or cur.t is None or settings.quadratic_predictor_max <= 0:
        return zero
    d = prev.z - cur.z
    sig = float(np.sum(omega * cur.t * d))
    if not sig < 0:
        return zero
    c = (d - sig * cur.t) / sig**2
    q = ds * ds * c
    size = math.sqrt(float(np.sum(omega * q * q)))
    if not (np.isfinite(size) and size <= settings.quadratic_predictor_max * ds):
        return zero
    return q


def correct(
    sys_: PacSystem,
    z_pred: np.ndarray,
    a: np.ndarray,
    b: float,
    J0: np.ndarray | None,
    settings: ContinuationSettings = DEFAULT,
    max_iter: int | None = None,
):
    """Solve [F(z); a·z − b] = 0 from z_pred; chord steps with J0 (Broyden-updated), a fresh
    Jacobian when they slow down, Newton without J0. Returns (z, iterations) or (None, its)."""
    s = settings
    max_iter = s.corrector_max_iter if max_iter is None else max_iter
    z = z_pred.copy()
    J = None if J0 is None else J0.copy()
    rn_prev = rn_prev2 = math.inf
    r_prev = dz = None
    fresh = 0  # Jacobians evaluated here
    refresh = getattr(sys_, "refresh_jacobian", None)
    final = getattr(sys_, "residual_final", None)
    for it in range(1, max_iter + 1):
        if J is None:
            out = sys_.jacobian(z)
            if out is None:
                return None, it
            r, J, _ = out
            fresh += 1
        else:
            # the residual here is likely the last (the contraction of the last two residuals
            # predicts it below the tolerance): a system may evaluate more there for the point
            # that follows
            last = (
                final is not None
                and math.isfinite(rn_prev2)
                and rn_prev * (rn_prev / rn_prev2) < s.corrector_tol
            )
            r = final(z) if last else sys_.residual(z)
            if r is None:
                return None, it
            if dz is not None:  # rank-one (good Broyden) update of the chord matrix
                J += np.outer(r - r_prev - J @ dz, dz) / float(dz @ dz)
            if refresh is not None:  # the blocks the residual evaluated exactly at z
                refresh(z, J)
        rn = float(np.max(np.abs(r)))
        c = float(a @ z - b)
        if rn < s.corrector_tol and abs(c) < s.constraint_tol * max(1.0, float(np.max(np.abs(a)))):
            return z, it
        if rn > s.chord_slow_ratio * rn_prev and dz is not None:
            if rn > s.chord_fail_ratio * rn_prev or fresh >= s.corrector_max_jacobians:
                return None, it
            J, dz = None, None  # slow convergence: fresh Jacobian at the current iterate
            continue
        try:
            dz = np.linalg.solve(np.vstack([J, a]), -np.concatenate([r, [c]]))
        except np.linalg.LinAlgError:
            return None, it
        z = z + dz
        rn_prev2, rn_prev, r_prev = rn_prev, rn, r
    return None, max_iter


def next_step(
    ds: float,
    its: int,
    err: np.ndarray,
    omega: np.ndarray,
    steps: StepLimits,
    settings: ContinuationSettings = DEFAULT,
) -> float:
    """Step-size control from the predictor error (second order: ds ∝ sqrt(target/err))."""
    s = settings
    e = math.sqrt(float(np.sum(omega * err * err)))
    fac = math.sqrt(s.predictor_error / e) if e > 0 else s.step_factor_max
    if its >= s.slow_corrector_iterations:
        fac = min(fac, s.slow_step_factor)
    fac = min(max(fac, s.step_factor_min), s.step_factor_max)
    return float(min(max(ds * fac, steps.ds_min), steps.ds_max))


def solve_point(
    sys_: PacSystem,
    z: np.ndarray,
    omega: np.ndarray,
    prev: np.ndarray | None,
    payload: Callable[[np.ndarray, np.ndarray, np.ndarray], Any],
) -> PacPoint | None:
    """Point at a converged z: phase section, Jacobian, tangent (along prev, or the null
    vector if prev is None) and payload; None if any of them fails."""
    if not sys_.reanchor(z):
        return None
    out = sys_.jacobian(z)
    if out is None:
        return None
    t = tangent(out[1], omega, prev)
    if t is None:
        return None
    return PacPoint(z, t, out[2], payload(z, out[2], t))


# =========================================================================== closed-loop rules
class LoopClosure:
    """Closed-loop rule of a cycle branch (an isola): after ``loop_min_folds`` folds, the
    branch passes its start speed again in the start direction with the start's amplitude
    (within loop_amplitude_rtol) and period (within loop_period_rtol), interpolated linearly.
    Needs points carrying ``pt.amplitude``; iv, iT: indices of speed and period in z."""

    def __init__(
        self, start: PacPoint, iv: int, iT: int, settings: ContinuationSettings = DEFAULT
    ) -> None:
        self.iv, self.iT, self.s = iv, iT, settings
        self.v0, self.T0, self.amp0 = start.z[iv], start.z[iT], start.pt.amplitude
        self.dir0 = math.copysign(1.0, start.t[iv]) if start.t[iv] != 0 else 0.0

    def closed(self, cur: PacPoint, new: PacPoint, n_folds: int) -> bool:
        iv, iT, s = self.iv, self.iT, self.s
        if n_folds < s.loop_min_folds or self.dir0 == 0:
            return False
        dv_prev, dv_new = cur.z[iv] - self.v0, new.z[iv] - self.v0
        if not (dv_prev * dv_new <= 0 and math.copysign(1.0, new.z[iv] - cur.z[iv]) == self.dir0):
            return False
        f = dv_prev / (dv_prev - dv_new) if dv_prev != dv_new else 0.0
        amp_i = cur.pt.amplitude + f * (new.pt.amplitude - cur.pt.amplitude)
        T_i = cur.z[iT] + f * (new.z[iT] - cur.z[iT])
        return bool(
            np.max(np.abs(amp_i - self.amp0)) < s.loop_amplitude_rtol * np.max(self.amp0)
            and abs(T_i - self.T0) < s.loop_period_rtol * self.T0
        )


class CurveClosure:
    """Closed-curve rule in a plane (z[iv], z[iq]): more than ``curve_close_min_points``
    points and back at the start (parameter within curve_close_param_steps × ds × q_scale of
    q0, speed within curve_close_speed_rtol × max(start speed, floor))."""

    def __init__(
        self,
        z0: np.ndarray,
        iv: int,
        iq: int,
        q0: float,
        q_scale: float,
        settings: ContinuationSettings = DEFAULT,
    ) -> None:
        self.iv, self.iq, self.q0, self.qs, self.s = iv, iq, q0, q_scale, settings
        self.v0 = z0[iv]

    def closed(self, z: np.ndarray, n_points: int, ds: float) -> bool:
        s = self.s
        return bool(
            n_points > s.curve_close_min_points
            and abs(z[self.iq] - self.q0) < s.curve_close_param_steps * ds * self.qs
            and abs(z[self.iv] - self.v0)
            < s.curve_close_speed_rtol * max(s.curve_close_speed_floor, self.v0)
        )


# =========================================================================== the engine
def run(
    sys_: PacSystem,
    start: PacPoint,
    omega: np.ndarray,
    strategy: Strategy,
    steps: StepLimits,
    settings: ContinuationSettings = DEFAULT,
    J0: np.ndarray | None = None,
) -> RunEnd:
    """Continue from start along start.t until a stop rule fires (see the module docstring).
    J0: chord matrix at the start (default: the Jacobian there)."""
    s = settings
    pts: list[PacPoint] = []
    cur = start
    sys_.reanchor(cur.z)
    if J0 is None:
        out = sys_.jacobian(cur.z)
        if out is None:
            return RunEnd(pts, strategy.start_failed(cur.z), False)
        J0 = out[1]
    J = J0
    ds = steps.ds
    prev: PacPoint | None = None
    while len(pts) < steps.max_points:
        z_pred = cur.z + ds * cur.t  # Euler predictor: the step control measures its error
        a = omega * cur.t
        z_start = z_pred + quadratic_term(cur, prev, ds, omega, s)
        z_new, its = correct(sys_, z_start, a, float(a @ z_pred), J, s)
        long_step = ds > s.guard_step_factor * steps.ds_min
        ok = z_new is not None
        if ok and long_step:
            ok = strategy.precheck(cur, z_new)
        ok = ok and sys_.reanchor(z_new)
        out_new = sys_.jacobian(z_new) if ok else None
        t_new = tangent(out_new[1], omega, cur.t) if out_new is not None else None
        if t_new is None or (
            float(np.sum(omega * t_new * cur.t)) < s.min_tangent_cos and long_step
        ):
            sys_.reanchor(cur.z)
            ds *= s.step_cut
            if ds < steps.ds_min:
                return RunEnd(pts, strategy.lost(cur.z), False)
            continue
        _, J, M = out_new
        new = PacPoint(z_new, t_new, M, strategy.payload(z_new, M, t_new))
        if sys_.remesh(z_new) and strategy.fresh_jacobian_after_remesh:
            out_r = sys_.jacobian(z_new)
            if out_r is None:
                return RunEnd(pts, "re-mesh failed", False)
            J = out_r[1]
        for k, bd in enumerate(strategy.bounds):
            j = bd.index
            if bd.lo <= z_new[j] <= bd.hi:
                continue
            value = bd.hi if z_new[j] > bd.hi else bd.lo
            e = np.zeros(sys_.nz)
            e[j] = 1.0
            f = (value - cur.z[j]) / (z_new[j] - cur.z[j])
            sys_.reanchor(cur.z)
            guess = cur.z + f * (z_new - cur.z)
            z_b, _ = correct(sys_, guess, e, value, J if strategy.boundary_chord else None, s)
            if z_b is not None:
                landed = (
                    solve_point(sys_, z_b, omega, cur.t, strategy.payload)
                    if strategy.boundary_tangent
                    else PacPoint(z_b, None, None)
                )
                if landed is not None:
                    pts.append(landed)
            return RunEnd(pts, strategy.reached(k, value, pts), True)
        pts.append(new)
        end = strategy.stop(cur, new, pts, ds)
        if end is not None:
            return RunEnd(pts, *end)
        ds = next_step(ds, its, z_new - z_pred, omega, steps, s)
        prev, cur = cur, new
    return RunEnd(pts, strategy.exhausted(cur.z, steps.max_points), False)


def run_both_ways(
    sys_: PacSystem,
    start: PacPoint,
    omega: np.ndarray,
    strategy_for: Callable[[bool], Strategy],
    steps: StepLimits,
    settings: ContinuationSettings = DEFAULT,
    J0: np.ndarray | None = None,
    both: bool = True,
) -> tuple[RunEnd, RunEnd | None]:
    """Forward run along start.t, then (unless it closed, or ``both`` is False) the backward
    run from the same start and mesh. strategy_for(forward) gives each direction's strategy."""
    m0 = sys_.shooting.m
    fwd = run(sys_, start, omega, strategy_for(True), steps, settings, J0)
    if fwd.closed or not both:
        return fwd, None
    sys_.shooting.m = m0
    back = run(sys_, start.reversed(), omega, strategy_for(False), steps, settings, J0)
    return fwd, back
