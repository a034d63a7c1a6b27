"""One-parameter runs: branches of cycles in speed, from a converged orbit or a Hopf point.

Pseudo-arclength continuation (:mod:`.pac`) of z = (W·x0, T, v) on the cycle system, both
ways from the start, with the end rules of a cycle branch (:class:`_CycleRun`): the speed range,
a closed loop (isola), the cycle shrinking to an equilibrium or to a Hopf point of x = 0 (the
branch then ends with a zero-amplitude "HB" point), the period limit, or lost. Special points
(LPC, PD, NS, BP) are then inserted by :func:`.events.detect`. :func:`cycles_at` polishes the
cycles of a branch at one speed. Speeds are m/s inside; names ending ``_kmh`` are km/h.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..model import Model
from ..orbits import PeriodicOrbit, get_shooter, orbit_scale, shoot
from ..params import ParamSet
from ..units import KMH
from .events import detect, hopf_end, near_hopf
from .pac import (
    Bound,
    LoopClosure,
    PacPoint,
    RunEnd,
    Strategy,
    correct,
    run_both_ways,
    solve_point,
)
from .results import BRANCH_COMPLETE, BRANCH_FAILED, BRANCH_INCOMPLETE, Branch, BranchPoint
from .settings import AMPLITUDE_FLOOR, DEFAULT, TINY, ContinuationSettings
from .special import HOPF
from .systems import CycleSystem

__all__ = ["continue_cycles", "branch_from_hopf", "cycles_at"]


class _CycleRun(Strategy):
    """End rules and acceptance tests of one direction of a cycle branch.

    A cycle that shrinks (amplitude below shrink·max(branch maximum, ref_amp)) ends the run;
    if a Hopf point of x = 0 is near, the branch is closed there with a zero-amplitude "HB"
    point. Steps whose secant leaves the tangent or whose cycle size jumps are rejected before
    their Jacobian (the corrector can fall onto x = 0, which solves the shooting equations for
    any period).
    """

    boundary_chord = True
    boundary_tangent = True

    def __init__(
        self,
        cyc: CycleSystem,
        start: PacPoint,
        v_min: float,
        v_max: float,
        settings: ContinuationSettings,
        period_max: float,
        omega: np.ndarray,
        ref_amp: float,
        hopf: Sequence[tuple[float, float]],
        allow_close: bool,
    ) -> None:
        self.cyc, self.s, self.omega = cyc, settings, omega
        self.nx, self.iv = cyc.nx, cyc.nx + 1
        self.bounds = (Bound(self.iv, v_min, v_max, "speed"),)
        self.period_max, self.hopf = period_max, hopf
        self.amp_max = max(ref_amp, float(np.max(start.pt.amplitude)))
        self.closure = LoopClosure(start, self.iv, self.nx, settings) if allow_close else None
        self.n_folds = 0

    def _kmh(self, z: np.ndarray) -> str:
        return f"v = {z[self.iv] / KMH:.2f} km/h"

    def precheck(self, cur: PacPoint, z_new: np.ndarray) -> bool:
        s, omega, nx = self.s, self.omega, self.nx
        d = z_new - cur.z
        cos = float(np.sum(omega * d * cur.t)) / max(math.sqrt(float(np.sum(omega * d * d))), TINY)
        ratio = np.linalg.norm(z_new[:nx]) / max(np.linalg.norm(cur.z[:nx]), TINY)
        return cos > s.min_secant_cos and 1.0 / s.max_size_ratio < ratio < s.max_size_ratio

    def payload(self, z: np.ndarray, M: np.ndarray, t: np.ndarray) -> BranchPoint:
        return self.cyc.point(z, M, t)

    def stop(
        self, cur: PacPoint, new: PacPoint, pts: list[PacPoint], ds: float
    ) -> tuple[str, bool, bool] | None:
        s, iv = self.s, self.iv
        amp_now = float(np.max(new.pt.amplitude))
        folded = np.sign(new.t[iv]) != np.sign(cur.t[iv])
        if folded and amp_now >= s.small_fold_fraction * self.amp_max:
            self.n_folds += 1
        if self.closure is not None and self.closure.closed(cur, new, self.n_folds):
            return "closed loop (isola)", True, True
        self.amp_max = max(self.amp_max, amp_now)
        small = amp_now < s.shrink * self.amp_max or (
            folded and amp_now < s.small_fold_fraction * self.amp_max
        )
        h = near_hopf(self.hopf, new.z[iv], s.hopf_match_speed) if small else None
        if small and folded and amp_now >= s.shrink * self.amp_max and h is None:
            small = False  # a genuine fold of small cycles
        if small:
            if folded:
                pts.pop()  # passed through the Hopf point: drop the reflected point
            if h is not None:
                pts.append(hopf_end(self.cyc, h[0], h[1], pts[-1] if pts else cur))
                return f"cycle shrank to the Hopf point at v = {h[0] / KMH:.2f} km/h", True, False
            return f"cycle shrank to equilibrium at {self._kmh(new.z)}", True, False
        if new.z[self.nx] > self.period_max:
            return f"period exceeds {self.period_max:.2f} s at {self._kmh(new.z)}", True, False
        return None

    def lost(self, z: np.ndarray) -> str:
        return f"branch lost: corrector failed at {self._kmh(z)}"

    def start_failed(self, z: np.ndarray) -> str:
        return f"branch lost: Jacobian failed at {self._kmh(z)}"

    def reached(self, k: int, value: float, pts: list[PacPoint]) -> str:
        return f"reached boundary v = {value / KMH:.2f} km/h"

    def exhausted(self, z: np.ndarray, max_points: int) -> str:
        return f"maximum of {max_points} points reached at {self._kmh(z)}"


def _start_point(
    cyc: CycleSystem, z: np.ndarray, omega: np.ndarray, orient: np.ndarray
) -> PacPoint | None:
    """Start point with its tangent oriented along ``orient`` (arclength inner product)."""
    start = solve_point(cyc, z, omega, None, cyc.point)
    if start is not None and float(np.sum(omega * start.t * orient)) < 0:
        start.t = -start.t
        start.pt.dv_ds = -start.pt.dv_ds
    return start


def _assemble(
    cyc: CycleSystem,
    back: list[PacPoint],
    start: PacPoint,
    fwd: RunEnd,
    bwd: RunEnd,
    omega: np.ndarray,
    settings: ContinuationSettings,
) -> Branch:
    """The branch from both runs, special points inserted, with status and message."""
    for r in back:  # orient the backward tangents along the branch
        r.t = -r.t
        r.pt.dv_ds = -r.pt.dv_ds
    raws = back[::-1] + [start] + fwd.points
    if fwd.closed:
        raws.append(start)
    raws, specials = detect(cyc, raws, omega, settings)
    status = BRANCH_COMPLETE if (bwd.normal and fwd.normal) else BRANCH_INCOMPLETE
    msg = f"backward: {bwd.message}; forward: {fwd.message}" if not fwd.closed else fwd.message
    if back and back[-1].pt.kind == HOPF and len(back) == 1:
        msg = f"from the Hopf point at {back[0].pt.speed_kmh:.2f} km/h: {fwd.message}"
    return Branch(
        [r.pt for r in raws],
        specials,
        status,
        msg,
        (bwd.message, fwd.message),
        cyc.scale.copy(),
        fwd.closed,
        tuple(cyc.model.output_names),
    )


def _continue_from(
    cyc: CycleSystem,
    start: PacPoint,
    v_min: float,
    v_max: float,
    s: ContinuationSettings,
    period_max: float,
    ref_amp: float,
    hopf: Sequence[tuple[float, float]],
    head: PacPoint | None = None,
) -> Branch:
    """Both directions from start, or forward only after a ``head`` point (a Hopf end)."""
    omega = cyc.weights(s)

    def strategy_for(forward: bool) -> _CycleRun:
        return _CycleRun(cyc, start, v_min, v_max, s, period_max, omega, ref_amp, hopf, forward)

    both = head is None
    fwd, bwd = run_both_ways(cyc, start, omega, strategy_for, s.branch_steps, s, both=both)
    bwd = bwd if bwd is not None else RunEnd([], "Hopf point", True)
    back = bwd.points + ([] if head is None else [head])
    return _assemble(cyc, back, start, fwd, bwd, omega, s)


def continue_cycles(
    model: Model,
    ps: ParamSet,
    orbit: PeriodicOrbit,
    v_min: float,
    v_max: float,
    *,
    scale: np.ndarray | None = None,
    hopf: Sequence[tuple[float, float]] = (),
    ref_amplitude: float = 0.0,
    settings: ContinuationSettings = DEFAULT,
    **tuning: Any,
) -> Branch:
    """Pseudo-arclength continuation in speed (m/s) of the branch through a converged orbit,
    both ways, until each end reaches [v_min, v_max], closes (isola), shrinks to an equilibrium
    (amplitude below ``shrink`` × the branch maximum), exceeds period_factor × the start period,
    or is lost. scale (nx,): state scales (default: from the orbit). hopf: Hopf points (speed
    m/s, ω rad/s) of x = 0, where a shrinking branch is closed; ref_amplitude (SI): amplitude
    scale of the shrink test besides the branch's own maximum. tuning: fields of ``settings``
    to override (ds, ds_min, ds_max, max_points, shrink, period_factor, refine, ...)."""
    s = settings.with_(**tuning)
    if not orbit.converged:
        return Branch([], [], BRANCH_FAILED, f"start orbit not converged: {orbit.message}")
    sh = get_shooter(model)
    p = model.pvec(ps, orbit.speed)
    if scale is None:
        _, X, _ = sh.trajectory(orbit.x0, orbit.period_s, p, sh.segments_for(orbit.period_s))
        scale = orbit_scale(X)
    cyc = CycleSystem(model, ps, scale, orbit.period_s)
    z0 = cyc.z_of(orbit.x0, orbit.period_s, orbit.speed)
    orient = np.zeros(cyc.nz)
    orient[cyc.nx + 1] = 1.0
    start = _start_point(cyc, z0, cyc.weights(s), orient)
    if start is None:
        return Branch([], [], BRANCH_FAILED, "tangent at the start orbit failed")
    period_max = s.period_factor * orbit.period_s
    return _continue_from(cyc, start, v_min, v_max, s, period_max, ref_amplitude, hopf)


def branch_from_hopf(
    model: Model,
    ps: ParamSet,
    speed: float,
    v_min: float,
    v_max: float,
    *,
    hopf: Sequence[tuple[float, float]] = (),
    ref_amplitude: float = 0.0,
    settings: ContinuationSettings = DEFAULT,
    **tuning: Any,
) -> Branch:
    """Branch of cycles born at a Hopf point of x = 0 at ``speed`` (m/s).

    Two small cycles whose wheel amplitude is about ε = hopf_amplitude_rad and 2ε (sized
    along the critical eigenvector, speed free) give the start point and the direction; the
    branch starts with the zero-amplitude "HB" point and is continued away from it. Keywords
    as in :func:`continue_cycles` (legacy ``amplitude_rad`` sets hopf_amplitude_rad).
    """
    s = settings.with_(**tuning)
    p = model.pvec(ps, speed)
    lam, vec = np.linalg.eig(np.asarray(model.jac_x(np.zeros(model.nx), p)))
    cand = np.where(lam.imag > s.hopf_min_frequency, np.abs(lam.real), np.inf)
    k = int(np.argmin(cand))
    if not np.isfinite(cand[k]):
        return Branch([], [], BRANCH_FAILED, "no oscillatory critical eigenvalue at the Hopf point")
    om = float(lam[k].imag)
    q = vec[:, k]
    nw = max(1, len(model.wheels))
    yr = np.asarray(model.h(q.real, p)).ravel()[:nw]
    yi = np.asarray(model.h(q.imag, p)).ravel()[:nw]
    q = q / max(float(np.max(np.hypot(yr, yi))), TINY)
    T = 2 * math.pi / om
    ref = s.hopf_scale_amplitude_rad  # state scales of a cycle of that size and shape
    scale = np.maximum(ref * np.abs(q), s.hopf_scale_floor * ref * np.max(np.abs(q)))
    cyc = CycleSystem(model, ps, scale, T)
    pts = []
    xr = np.real(q)
    for eps in (s.hopf_amplitude_rad, 2 * s.hopf_amplitude_rad):
        z = cyc.z_of(eps * xr, T, speed)
        cyc.reanchor(z)
        a = np.zeros(cyc.nz)
        a[: cyc.nx] = cyc.W * xr / np.linalg.norm(cyc.W * xr)
        z_s, _ = correct(cyc, z, a, float(a @ z), None, s, max_iter=s.hopf_start_max_iter)
        if z_s is None:
            return Branch(
                [],
                [],
                BRANCH_FAILED,
                f"no small cycle near the Hopf point (amplitude {math.degrees(eps):.3g} deg)",
            )
        pts.append(z_s)
        T = z_s[cyc.nx]
    start = _start_point(cyc, pts[1], cyc.weights(s), pts[1] - pts[0])
    if start is None:
        return Branch([], [], BRANCH_FAILED, "tangent at the Hopf start point failed")
    head = hopf_end(cyc, speed, om, start)
    period_max = s.period_factor * T
    return _continue_from(cyc, start, v_min, v_max, s, period_max, ref_amplitude, hopf, head)


def cycles_at(
    model: Model,
    ps: ParamSet,
    branch: Branch,
    speed: float,
    *,
    settings: ContinuationSettings = DEFAULT,
) -> list[PeriodicOrbit]:
    """All cycles of a branch at one speed (m/s), each polished by shooting."""
    s = settings
    out: list[PeriodicOrbit] = []
    for a, b, f in branch.crossings(speed):
        x0 = a.x0 + f * (b.x0 - a.x0)
        T = a.period_s + f * (b.period_s - a.period_s)
        orb = shoot(model, ps, speed, x0, T, scale=branch.scale if branch.scale.size else None)
        if orb.converged and not any(
            np.max(np.abs(o.amplitude - orb.amplitude))
            < s.same_cycle_rtol * max(AMPLITUDE_FLOOR, orb.amplitude.max()) + s.same_cycle_atol
            for o in out
        ):
            out.append(orb)
    return out
