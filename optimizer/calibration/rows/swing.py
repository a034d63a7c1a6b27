"""Max-swing rows as a smooth quantity: the peak of the stable cycle branch, with exact derivatives.

The sweep protocol's ``max_swing_deg`` (:mod:`.protocol`) is the largest settled amplitude
of an axle over a speed grid. Where the excitations reach the stable (large) cycle at its peak,
that is the maximum over speed of the axle's amplitude along the stable branch,
A*(p) = max_v A(v, p), which is smooth in the parameters: by the envelope theorem
dA*/dp = ∂A/∂p at the argmax speed v*, the amplitude derivative of the orbit there
(:func:`dynamics.orbits.sensitivity.orbit_sensitivity`). The first stage of the two-stage fit
(:mod:`..staged`) fits these rows with least squares.

Per condition and axle, at θ:

1. **Start.** The peak found at the nearest earlier θ (its speed and orbit); else the branch
   search (:func:`dynamics.continuation.stability_report`: the one of the fold rows of the same
   condition at this θ if there is one, else its own over the row's speed range) and its stable
   point of largest axle amplitude in the range.
2. **Peak.** Newton shooting at v and at v ± ``swing_step_kmh``; while a neighbour is higher the
   centre moves there; then the vertex of the parabola through the three amplitudes, where the
   orbit is shot once more. The axle's amplitude is the larger of its wheels' (max |θ|).

No stable cycle at the start, or shooting that fails → the penalty and the reason. A peak at
the end of the stable branch (a neighbour unstable or not converged) keeps the centre orbit;
its derivative is then the fixed-speed one, and the reason says so. Units: km/h, deg at the
edges; m/s, rad inside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dynamics.orbits import PeriodicOrbit, get_shooter, orbit_scale, shoot
from dynamics.orbits.sensitivity import orbit_sensitivity
from dynamics.units import KMH

from ..data import Row
from .base import Context, FamilyHost, RangeCase, RowValue

__all__ = ["SwingRows", "Peak", "find_peak"]


@dataclass
class Peak:
    """The peak of one axle's amplitude along the stable branch: speed (m/s), the orbit there,
    the wheel index (into ``model.wheels``) carrying the axle's amplitude, the state scales,
    the full parameter vector p at that speed, and a note ("" or why the derivative is only
    the fixed-speed one)."""

    speed: float
    orbit: PeriodicOrbit
    wheel: int
    scale: np.ndarray
    p: np.ndarray
    note: str = ""

    @property
    def value_deg(self) -> float:
        return math.degrees(float(self.orbit.amplitude[self.wheel]))


def _axle_amp(orbit: PeriodicOrbit, idx: list[int]) -> tuple[float, int]:
    """(amplitude rad, wheel index) of the axle's larger wheel."""
    j = max(idx, key=lambda i: float(orbit.amplitude[i]))
    return float(orbit.amplitude[j]), j


def find_peak(
    model, ps, idx: list[int], v: float, x0, period_s: float, scale, settings, v_lo, v_hi
) -> tuple[Peak | None, str]:
    """The peak of the axle (wheel indices idx) along the stable branch from a cycle near
    (x0, period_s) at speed v (m/s), within [v_lo, v_hi]; (None, reason) when it fails."""
    s = settings
    h = s.swing_step_kmh * KMH

    def at(speed: float, start: PeriodicOrbit | None) -> PeriodicOrbit | None:
        xs, Ts = (x0, period_s) if start is None else (start.x0, start.period_s)
        orb = shoot(
            model,
            ps,
            speed,
            xs,
            Ts,
            tol=s.shoot_tol,
            max_iter=s.shoot_max_iter,
            scale=scale,
            allow_cover_fix=False,
        )
        return orb if orb.converged and orb.stable else None

    centre = at(v, None)
    if centre is None:
        return None, f"no stable cycle at {v / KMH:.1f} km/h near the earlier peak"
    note = ""
    for _ in range(s.swing_max_moves):
        a0, _ = _axle_amp(centre, idx)
        left = at(v - h, centre) if v - h >= v_lo else None
        right = at(v + h, centre) if v + h <= v_hi else None
        if left is None or right is None:
            note = "peak at the end of the stable branch or range: fixed-speed derivative"
            break
        aL, _ = _axle_amp(left, idx)
        aR, _ = _axle_amp(right, idx)
        if aL > a0 or aR > a0:
            v, centre = (v - h, left) if aL > aR else (v + h, right)
            continue
        den = aL - 2.0 * a0 + aR
        off = 0.0 if den >= 0 else 0.5 * h * (aL - aR) / den
        if off:
            top = at(v + off, centre)
            if top is not None and _axle_amp(top, idx)[0] >= a0:
                v, centre = v + off, top
        break
    else:
        note = f"peak not bracketed after {s.swing_max_moves} moves: fixed-speed derivative"
    _, X, _ = get_shooter(model).trajectory(
        centre.x0, centre.period_s, model.pvec(ps, v), centre.n_steps // get_shooter(model).K
    )
    _, j = _axle_amp(centre, idx)
    return Peak(v, centre, j, orbit_scale(X), model.pvec(ps, v), note), ""


class SwingRows:
    """The max_swing_deg rows as the branch peak (module docstring)."""

    QUANTITIES = ("max_swing_deg",)
    EXACT_JACOBIAN = True

    def __init__(self, problem: FamilyHost, positions: list[int]) -> None:
        self.model, self.problem, self.positions = problem.model, problem, positions
        by: dict[tuple, RangeCase] = {}
        self.where: list[tuple[RangeCase, Row]] = []
        for pos in positions:
            row = problem.data.rows[pos]
            cond = problem.condition(row)
            key = (cond.key, row.speed_lo_kmh, row.speed_hi_kmh)
            if key not in by:
                lo, hi = row.speed_lo_kmh * KMH, row.speed_hi_kmh * KMH
                by[key] = RangeCase(cond, lo, hi, warm=problem.warm_cache("swing", key))
            by[key].rows.append((pos, row))
            self.where.append((by[key], row))
        self.cases = list(by.values())
        self._last: tuple[np.ndarray, dict] | None = None

    def _axles(self, case: RangeCase) -> list[str]:
        return sorted({r.axle for _, r in case.rows})

    def _idx(self, axle: str) -> list[int]:
        return [self.model.wheels.index(w) for w in self.model.axles[axle]]

    def _from_report(self, case: RangeCase, ctx: Context, ps, axle: str):
        rep = self.problem.branch_report(case.cond, ps, case.v_lo, case.v_hi, ctx.theta)
        idx = self._idx(axle)
        best = None
        for br in rep.branches:
            for pt in br.points:
                if pt.stable and case.v_lo <= pt.speed <= case.v_hi and pt.converged:
                    a = max(float(pt.amplitude[i]) for i in idx)
                    if best is None or a > best[0]:
                        best = (a, pt, br.scale)
        if best is None:
            return None, (
                f"no stable cycle in {case.v_lo / KMH:g}–{case.v_hi / KMH:g} km/h "
                f"({case.cond.label(self.model)})"
            )
        _, pt, scale = best
        return find_peak(
            self.model,
            ps,
            idx,
            pt.speed,
            pt.x0,
            pt.period_s,
            scale,
            ctx.settings,
            case.v_lo,
            case.v_hi,
        )

    def _solve(self, ctx: Context) -> dict[int, dict[str, tuple[Peak | None, str]]]:
        if self._last is not None and np.array_equal(self._last[0], ctx.theta):
            return self._last[1]
        out = {}
        for case in self.cases:
            ps = ctx.ps_of(case.cond)
            _, near = case.warm.nearest(ctx.theta)
            res: dict[str, tuple[Peak | None, str]] = {}
            for axle in self._axles(case):
                got: tuple[Peak | None, str] = (None, "")
                old = (near or {}).get(axle, (None, ""))[0]
                if old is not None:
                    got = find_peak(
                        self.model,
                        ps,
                        self._idx(axle),
                        old.speed,
                        old.orbit.x0,
                        old.orbit.period_s,
                        old.scale,
                        ctx.settings,
                        case.v_lo,
                        case.v_hi,
                    )
                if got[0] is None:
                    got = self._from_report(case, ctx, ps, axle)
                res[axle] = got
            case.warm.add(ctx.theta, res)
            out[id(case)] = res
        self._last = (ctx.theta.copy(), out)
        return out

    def evaluate(self, ctx: Context) -> list[RowValue]:
        sol = self._solve(ctx)
        out = []
        for case, row in self.where:
            peak, why = sol[id(case)][row.axle]
            if peak is None:
                out.append(RowValue(None, why, True))
            else:
                at = f"branch peak at {peak.speed / KMH:.2f} km/h"
                out.append(RowValue(peak.value_deg, at + (f" ({peak.note})" if peak.note else "")))
        return out

    def jacobian(self, ctx: Context) -> np.ndarray:
        sol = self._solve(ctx)
        D = ctx.directions()
        J = np.zeros((len(self.where), ctx.space.dim))
        done: dict[int, np.ndarray] = {}
        for n, (case, row) in enumerate(self.where):
            peak, _ = sol[id(case)][row.axle]
            if peak is None:
                continue
            if id(peak) not in done:
                se = orbit_sensitivity(self.model, peak.orbit, peak.p, D)
                done[id(peak)] = np.degrees(se.amplitude[peak.wheel])
            J[n] = done[id(peak)]
        return J
