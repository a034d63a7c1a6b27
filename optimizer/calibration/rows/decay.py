"""Decay rows: a censored observation, "the excitation ended on straight running at this speed".

A ``decay_kmh`` row (``value`` the hold's speed v, ``excitation_deg`` the kick A, ``sigma`` a
speed scale in km/h) says only that the settled swing at v was below the noise floor. Its model
value is *the speed nearest to v at which the model's excitation A decays* (the sweep protocol
run from A): v itself when the model decays there (residual 0: the observation is met, whatever
the amplitude of cycles elsewhere), else the nearest speed on a scan of v ± ``_SCAN_KMH`` (steps
of ``_COARSE_KMH``, refined to ``_FINE_KMH`` between the last reaching and the first decaying
speed). So the residual (model − v)/σ is one-sided and grows continuously with the distance the
parameters would have to move a fold or a threshold edge past the hold's speed: no jump of
A/σ where an amplitude-0 row would put one. No decaying speed in the scan gives the penalty.

Degrees of freedom: a decay row that is met contributes exactly 0 to χ² (not a χ²₁ term), so
it is not counted in the goodness of fit's dof (:func:`censored_met`); a violated one is.

Derivatives: the model value is piecewise constant in θ on the refined grid; its derivative is
taken as 0 (the row is flat where it is met, and the solver's other rows carry the gradient).
"""

from __future__ import annotations

import math

import numpy as np

from dynamics.simulate import steady_state
from dynamics.units import AMPLITUDE_RESOLUTION_DEG, KMH

from ..data import Row
from .base import Condition, Context, FamilyHost, RowValue

__all__ = ["DecayRows", "censored_met"]

#: Half width (km/h) of the speed scan, its coarse and its fine step.
_SCAN_KMH = 40.0
_COARSE_KMH = 0.5
_FINE_KMH = 0.05


class DecayRows:
    """The decay_kmh rows (module docstring)."""

    QUANTITIES = ("decay_kmh",)
    EXACT_JACOBIAN = True  # piecewise constant: the derivative 0 is exact where defined

    def __init__(self, problem: FamilyHost, positions: list[int]) -> None:
        self.model, self.problem = problem.model, problem
        self.positions = positions
        self.rows: list[tuple[Condition, Row]] = []
        for pos in positions:
            row = problem.data.rows[pos]
            self.rows.append((problem.condition(row), row))
        self._last: tuple[np.ndarray, list[RowValue]] | None = None

    def _decays(self, ctx: Context, cond: Condition, speeds_kmh, exc_deg: float) -> np.ndarray:
        """Whether the protocol's run from exc_deg decays at each speed (bool array)."""
        s = ctx.settings
        ps = ctx.ps_of(cond)
        x0 = np.repeat(self.model.excite(math.radians(exc_deg), ps)[None, :], len(speeds_kmh), 0)
        P = np.array([self.model.pvec(ps, float(v) * KMH) for v in speeds_kmh])
        ss = steady_state(
            self.model,
            x0,
            P,
            t_min=s.settle_min_s,
            t_extend=s.settle_extend_s,
            t_max=s.settle_max_s,
        )
        nw = len(self.model.wheels)
        amp = np.degrees(ss.amplitude[:, :nw]).max(axis=1)
        return (~ss.failed) & (amp < AMPLITUDE_RESOLUTION_DEG)

    def _nearest_decay(self, ctx: Context, cond: Condition, row: Row) -> float | None:
        v, a = row.value, float(row.excitation_deg or 0.0)
        steps = np.arange(_COARSE_KMH, _SCAN_KMH + 1e-9, _COARSE_KMH)
        cand = np.concatenate([v - steps, v + steps])
        cand = cand[(cand > 0.5) & (cand <= 400.0)]
        ok = self._decays(ctx, cond, cand, a)
        if not ok.any():
            return None
        dist = np.where(ok, np.abs(cand - v), np.inf)
        u = float(cand[int(np.argmin(dist))])
        side = math.copysign(1.0, u - v)
        fine = u - side * np.arange(_FINE_KMH, _COARSE_KMH - 1e-9, _FINE_KMH)
        okf = self._decays(ctx, cond, fine, a)
        for x, good in zip(fine, okf):  # from u back towards v: the last decaying one
            if not good:
                break
            u = float(x)
        return u

    def evaluate(self, ctx: Context) -> list[RowValue]:
        if self._last is not None and np.array_equal(self._last[0], ctx.theta):
            return self._last[1]
        out: list[RowValue | None] = [None] * len(self.rows)
        by: dict[tuple, list[int]] = {}
        for k, (cond, row) in enumerate(self.rows):
            by.setdefault((cond.key, row.excitation_deg), []).append(k)
        for (_, exc), ks in by.items():
            cond = self.rows[ks[0]][0]
            ok = self._decays(ctx, cond, [self.rows[k][1].value for k in ks], float(exc or 0.0))
            for k, good in zip(ks, ok):
                row = self.rows[k][1]
                if good:
                    out[k] = RowValue(row.value)
                    continue
                u = self._nearest_decay(ctx, cond, row)
                if u is None:
                    out[k] = RowValue(
                        None,
                        f"{exc:g}° excitation reaches shimmy at every speed within "
                        f"±{_SCAN_KMH:g} km/h of {row.value:g} km/h",
                        True,
                    )
                else:
                    out[k] = RowValue(
                        u,
                        f"{exc:g}° excitation reaches shimmy at {row.value:g} km/h; "
                        f"the nearest speed where it decays is {u:.2f} km/h",
                    )
        vals: list[RowValue] = out  # type: ignore[assignment]
        self._last = (ctx.theta.copy(), vals)
        return vals

    def jacobian(self, ctx: Context) -> np.ndarray:
        return np.zeros((len(self.positions), ctx.space.dim))


def censored_met(problem, ev) -> int:
    """How many decay rows of the problem are met at the evaluation ``ev`` (residual 0)."""
    return sum(
        1
        for r, v in zip(problem.data.rows, ev.values)
        if r.quantity in DecayRows.QUANTITIES and not v.penalized and v.model == r.value
    )
