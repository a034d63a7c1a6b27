"""Amplitude, period and frequency rows: the attractor the excitation reaches, as a periodic orbit.

One *case* per (condition, speed, excitation); its rows share one orbit. At θ:

1. **Warm start.** If an earlier evaluation of the case within ``trust_radius`` (θ ∞-norm) of
   a point checked by simulation exists, Newton shooting starts from its orbit; the result is
   accepted when it converges to a stable cycle whose amplitudes moved by less than
   ``match_rtol``.
2. **Protocol check.** Otherwise the sweep protocol runs from the excitation (compiled
   ensemble, all such cases at once: 30 s, extended until two 3 s windows agree, at most
   120 s). If the excitation decays, amplitude rows get the model value 0 and the reason
   ("2° excitation decays to straight running at 30 km/h"); period rows the penalty. Else the
   orbit is shot from the nearest earlier orbit or from a Poincaré seed of the run, and must be
   stable with amplitudes within ``match_rtol`` of the run's settled amplitudes (so it is the
   cycle the excitation reaches).

Model values: amplitude max |θ_wheel| (deg, the protocol's measure), period T (s), frequency
1/T (Hz). Derivatives: exact, :func:`dynamics.orbits.sensitivity.orbit_sensitivity` (IFT on the
shooting system; envelope theorem at the peak).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from dynamics.orbits import PeriodicOrbit, get_shooter, orbit_scale, seed_from_simulation, shoot
from dynamics.orbits.sensitivity import orbit_sensitivity
from dynamics.simulate import steady_state
from dynamics.units import KMH

from ..data import Row
from .base import Condition, Context, FamilyHost, RowValue, WarmCache

__all__ = ["OrbitRows", "OrbitCase", "solve_cases"]


@dataclass
class _Warm:
    """A solved case at some θ: the orbit (None: decayed) and the θ last checked by
    simulation that this solution descends from."""

    orbit: PeriodicOrbit | None
    p: np.ndarray
    checked_at: np.ndarray
    reason: str = ""
    scale: np.ndarray | None = None


@dataclass
class OrbitCase:
    """One (condition, speed km/h, excitation deg) and the rows that read its orbit."""

    cond: Condition
    speed_kmh: float
    excitation_deg: float
    rows: list[tuple[int, Row]] = field(default_factory=list)
    warm: WarmCache = field(default_factory=lambda: WarmCache(48))

    def label(self) -> str:
        return f"{self.excitation_deg:g}° excitation at {self.speed_kmh:g} km/h"


def _amp_close(a: np.ndarray, b: np.ndarray, rtol: float) -> bool:
    top = max(float(np.max(np.abs(b))), 1e-12)
    return float(np.max(np.abs(a - b))) <= rtol * top


def _wheel_amps(model, orbit: PeriodicOrbit) -> np.ndarray:
    return orbit.amplitude[: max(1, len(model.wheels))]


def solve_cases(model, cases: list[OrbitCase], ctx: Context) -> list[_Warm]:
    """The attractor of every case at θ (module docstring, steps 1–2)."""
    s = ctx.settings
    out: list[_Warm | None] = [None] * len(cases)
    todo: list[int] = []
    for i, case in enumerate(cases):
        ps = ctx.ps_of(case.cond)
        v = case.speed_kmh * KMH
        p = model.pvec(ps, v)
        d, near = case.warm.nearest(ctx.theta)
        if near is not None:
            trust = float(np.max(np.abs(near.checked_at - ctx.theta))) <= s.trust_radius
            if trust and near.orbit is not None:
                orb = shoot(
                    model,
                    ps,
                    v,
                    near.orbit.x0,
                    near.orbit.period_s,
                    tol=s.shoot_tol,
                    max_iter=s.shoot_max_iter,
                    scale=near.scale,
                    allow_cover_fix=False,
                )
                ok = orb.converged and orb.stable
                if ok and _amp_close(
                    _wheel_amps(model, orb), _wheel_amps(model, near.orbit), s.match_rtol
                ):
                    out[i] = _Warm(orb, p, near.checked_at, scale=near.scale)
                    continue
            elif trust and near.orbit is None and d == 0.0:
                out[i] = near
                continue
        todo.append(i)
    if todo:
        x0 = np.array(
            [
                model.excite(math.radians(cases[i].excitation_deg), ctx.ps_of(cases[i].cond))
                for i in todo
            ]
        )
        P = np.array([model.pvec(ctx.ps_of(cases[i].cond), cases[i].speed_kmh * KMH) for i in todo])
        ss = steady_state(
            model, x0, P, t_min=s.settle_min_s, t_extend=s.settle_extend_s, t_max=s.settle_max_s
        )
        nw = max(1, len(model.wheels))
        for k, i in enumerate(todo):
            case = cases[i]
            out[i] = _from_simulation(
                model, case, ctx, P[k], ss.amplitude[k, :nw], ss.failed[k], ss.message[k], ss.xf[k]
            )
    for case, w in zip(cases, out):
        case.warm.add(ctx.theta, w)
    return out  # type: ignore[return-value]


def _from_simulation(model, case: OrbitCase, ctx: Context, p, amp, failed, message, xf) -> _Warm:
    s = ctx.settings
    theta = ctx.theta.copy()
    exc = f"{case.excitation_deg:g}° excitation"
    where = f"at {case.speed_kmh:g} km/h"
    if failed:
        return _Warm(None, p, theta, f"{exc} {where}: simulation {message}")
    if float(np.max(amp)) < math.radians(s.decayed_deg):
        return _Warm(None, p, theta, f"{exc} decays to straight running {where}")
    ps = ctx.ps_of(case.cond)
    v = case.speed_kmh * KMH
    _, near = case.warm.nearest(ctx.theta)

    def seeds():
        """The nearest earlier orbit if the run settles near it, then the run's own seed."""
        if (
            near is not None
            and near.orbit is not None
            and _amp_close(_wheel_amps(model, near.orbit), amp, s.match_rtol)
        ):
            yield near.orbit.x0, near.orbit.period_s
        seed = seed_from_simulation(model, ps, v, t_settle=0.0, t_record=s.record_s, x_start=xf)
        if seed.ok:
            yield seed.x0, seed.period_s
        else:
            nonlocal why
            why = f"no seed from the simulation ({seed.message})"

    why = "no seed"
    for x0, T in seeds():
        orb = shoot(model, ps, v, x0, T, tol=s.shoot_tol, max_iter=s.shoot_max_iter)
        if not orb.converged:
            why = f"shooting failed ({orb.message})"
            continue
        if not orb.stable:
            why = f"the cycle found is unstable (|multiplier| {orb.floquet_max_abs:.3g})"
            continue
        if not _amp_close(_wheel_amps(model, orb), amp, s.match_rtol):
            why = (
                f"the cycle found ({math.degrees(float(np.max(_wheel_amps(model, orb)))):.3g}°)"
                f" is not the one the run settles on ({math.degrees(float(np.max(amp))):.3g}°)"
            )
            continue
        _, X, _ = get_shooter(model).trajectory(
            orb.x0, orb.period_s, p, orb.n_steps // get_shooter(model).K
        )
        return _Warm(orb, p, theta, scale=orbit_scale(X))
    return _Warm(None, p, theta, f"{exc} {where}: no stable cycle: {why}")


class OrbitRows:
    """The amplitude, period and frequency rows (module docstring)."""

    QUANTITIES = ("amplitude_deg", "period_s", "frequency_hz")
    EXACT_JACOBIAN = True

    def __init__(self, problem: FamilyHost, positions: list[int]) -> None:
        self.model = problem.model
        self.positions = positions
        cases: dict[tuple, OrbitCase] = {}
        self.where: list[tuple[OrbitCase, Row]] = []
        for pos in positions:
            row = problem.data.rows[pos]
            cond = problem.condition(row)
            exc = row.excitation_deg
            key = (cond.key, row.speed_kmh, exc)
            if key not in cases:
                cases[key] = OrbitCase(cond, float(row.speed_kmh), float(exc))
                cases[key].warm = problem.warm_cache("orbit", key)
            cases[key].rows.append((pos, row))
            self.where.append((cases[key], row))
        self.cases = list(cases.values())
        self._last: tuple[np.ndarray, list[_Warm]] | None = None

    def _solve(self, ctx: Context) -> list[_Warm]:
        if self._last is not None and np.array_equal(self._last[0], ctx.theta):
            return self._last[1]
        sol = solve_cases(self.model, self.cases, ctx)
        self._last = (ctx.theta.copy(), sol)
        return sol

    def evaluate(self, ctx: Context) -> list[RowValue]:
        sol = dict(zip(map(id, self.cases), self._solve(ctx)))
        out = []
        for case, row in self.where:
            w = sol[id(case)]
            if w.orbit is None:
                if row.quantity == "amplitude_deg" and "decays" in w.reason:
                    out.append(RowValue(0.0, w.reason))
                else:
                    out.append(RowValue(None, w.reason or "no cycle", True))
                continue
            out.append(RowValue(_value(self.model, w.orbit, row)))
        return out

    def jacobian(self, ctx: Context) -> np.ndarray:
        sol = dict(zip(map(id, self.cases), self._solve(ctx)))
        D = ctx.directions()
        sens = {}
        J = np.zeros((len(self.where), ctx.space.dim))
        for n, (case, row) in enumerate(self.where):
            w = sol[id(case)]
            if w.orbit is None:
                continue
            if id(case) not in sens:
                sens[id(case)] = orbit_sensitivity(self.model, w.orbit, w.p, D)
            se = sens[id(case)]
            if row.quantity == "amplitude_deg":
                J[n] = np.degrees(se.amplitude[self.model.wheels.index(row.wheel)])
            elif row.quantity == "period_s":
                J[n] = se.period
            else:
                J[n] = -se.period / w.orbit.period_s**2
        return J


def _value(model, orbit: PeriodicOrbit, row: Row) -> float:
    if row.quantity == "amplitude_deg":
        return math.degrees(float(orbit.amplitude[model.wheels.index(row.wheel)]))
    if row.quantity == "period_s":
        return float(orbit.period_s)
    return 1.0 / float(orbit.period_s)
