"""Protocol-level rows: max swing, protocol edges in speed and caster, no coexistence.

They are read off the sweep protocol itself, exactly as the paper and ``shimmy sweep`` do: per
condition (adhesion per wheel, caster) one :func:`dynamics.sweep.run_sweep` over the rows'
speed range on a grid of ``protocol_speed_step_kmh`` with the 2° and 10° excitations; per
(condition, speed) of caster rows one protocol scan in caster on a grid of
``protocol_caster_step_deg`` over the model's caster design box. Model values:

* ``max_swing_deg``: the sweep's max swing of the axle (largest settled amplitude of its wheels);
* ``protocol_edge_kmh``: the nearest edge of the same side (lo: first, hi: last grid speed of a
  run where the two excitations settle on different amplitudes) of the axle's intervals
  ("both": the first axle's); none → the penalty and the reason;
* ``caster_edge_deg``: the same in caster at the row's speed;
* ``no_coexistence``: the total length of the intervals (km/h, a run of n grid points counts
  n · step), which must be 0.

These values are piecewise constant in the parameters (they move by grid steps), so they have
no derivative: the Jacobian rows are 0 and a data set with such rows is fitted by the
derivative-free path of :mod:`..solver` (a scan of the starts, then a bounded Brent search in
one parameter, Nelder–Mead in several). Edges are resolved to the grid step, which is the
paper's own resolution at 0.5 km/h.
"""

from __future__ import annotations

import math

import numpy as np

from dynamics.metrics import intervals_from_mask, protocol_coexistence
from dynamics.simulate import case_grid, steady_state
from dynamics.sweep import run_sweep
from dynamics.units import KMH

from ..data import PROTOCOL_EXCITATIONS_DEG, Row
from .base import Context, FamilyHost, RowValue

__all__ = ["ProtocolRows", "caster_scan"]


def _grid(lo: float, hi: float, step: float) -> list[float]:
    n = int(math.floor((hi - lo) / step + 1e-9)) + 1
    return [round(lo + k * step, 10) for k in range(n)]


def caster_scan(model, ps, speed_kmh: float, casters_deg: list[float], settings) -> dict:
    """Protocol in caster at one speed: {axle: [[lo, hi], ...] caster intervals (deg)}."""
    spec = ps.by_name[model.caster_param]
    variants = [ps.copy(**{spec.name: spec.from_edge(c)}) for c in casters_deg]
    excs = [math.radians(a) for a in PROTOCOL_EXCITATIONS_DEG]
    g = case_grid(model, variants, [speed_kmh * KMH], excs)
    ss = steady_state(model, g.x0, g.p, t_min=settings.settle_min_s, t_max=settings.settle_max_s)
    nw = len(model.wheels)
    amp = np.degrees(ss.amplitude[:, :nw]).reshape(len(casters_deg), len(excs), nw)
    valid = (~ss.failed).reshape(len(casters_deg), len(excs))
    out = {}
    for axle, wheels in model.axles.items():
        idx = [model.wheels.index(w) for w in wheels]
        out[axle] = intervals_from_mask(casters_deg, protocol_coexistence(amp[:, :, idx], valid))
    return out


class ProtocolRows:
    """The protocol-level rows (module docstring)."""

    QUANTITIES = ("max_swing_deg", "protocol_edge_kmh", "caster_edge_deg", "no_coexistence")
    EXACT_JACOBIAN = False

    def __init__(self, problem: FamilyHost, positions: list[int]) -> None:
        self.model = problem.model
        self.positions = positions
        self.problem = problem
        self.rows = [problem.data.rows[p] for p in positions]
        self._solved: list[tuple[np.ndarray, dict]] = []

    def _key(self, row: Row) -> tuple:
        cond = self.problem.condition(row).key
        if row.quantity == "caster_edge_deg":
            return ("caster", cond, row.speed_kmh)
        return ("speed", cond, row.speed_lo_kmh, row.speed_hi_kmh)

    def _solve(self, ctx: Context) -> dict:
        for th, sol in self._solved:
            if np.array_equal(th, ctx.theta):
                return sol
        s = ctx.settings
        out: dict = {}
        for row in self.rows:
            key = self._key(row)
            if key in out:
                continue
            ps = ctx.ps_of(self.problem.condition(row))
            if key[0] == "speed":
                speeds = _grid(row.speed_lo_kmh, row.speed_hi_kmh, s.protocol_speed_step_kmh)
                rep = run_sweep(
                    self.model,
                    ps,
                    speeds,
                    PROTOCOL_EXCITATIONS_DEG,
                    t_min=s.settle_min_s,
                    t_max=s.settle_max_s,
                )
                out[key] = (
                    rep.protocol_coexistence_kmh,
                    rep.max_swing_deg,
                    s.protocol_speed_step_kmh,
                )
            else:
                lo, hi = self.model.design_bounds.get(f"{self.model.caster_param}_deg", (0.5, 4.0))
                cas = _grid(lo, hi, s.protocol_caster_step_deg)
                out[key] = (
                    caster_scan(self.model, ps, row.speed_kmh, cas, s),
                    {},
                    s.protocol_caster_step_deg,
                )
        self._solved.append((ctx.theta.copy(), out))
        if len(self._solved) > 4:
            self._solved.pop(0)
        return out

    def summary(self, ctx: Context) -> list[dict]:
        """Per condition at θ: its label, μ, caster (deg or None), kind ("speed": intervals in
        km/h over the rows' range, with the max swing per axle; "caster": intervals in deg at
        ``speed_kmh``) and the grid step."""
        sol = self._solve(ctx)
        out, seen = [], set()
        for row in self.rows:
            key = self._key(row)
            if key in seen:
                continue
            seen.add(key)
            intervals, swing, step = sol[key]
            cond = self.problem.condition(row)
            d = {
                "condition": cond.label(self.model),
                "mu": [cond.ps.values[n] for n in self.model.adhesion_params],
                "caster_deg": row.caster_deg,
                "kind": key[0],
                "step": step,
                "intervals": intervals,
            }
            if key[0] == "speed":
                d.update(speed_range_kmh=[row.speed_lo_kmh, row.speed_hi_kmh], max_swing_deg=swing)
            else:
                d["speed_kmh"] = row.speed_kmh
            out.append(d)
        return out

    def _value(self, row: Row, sol: tuple) -> RowValue:
        intervals, swing, step = sol
        axles = list(self.model.axles)
        axle = axles[0] if row.axle in (None, "both") else row.axle
        ivs = intervals.get(axle, [])
        if row.quantity == "max_swing_deg":
            return RowValue(float(swing[axle]))
        if row.quantity == "no_coexistence":
            return RowValue(float(sum(hi - lo + step for lo, hi in ivs)))
        edges = [iv[0] if row.edge == "lo" else iv[1] for iv in ivs]
        what = "speed" if row.quantity == "protocol_edge_kmh" else "caster"
        if not edges:
            return RowValue(
                None, f"no {what} interval where 2° and 10° settle apart ({axle})", True
            )
        return RowValue(float(min(edges, key=lambda e: abs(e - row.value))))

    def evaluate(self, ctx: Context) -> list[RowValue]:
        sol = self._solve(ctx)
        return [self._value(r, sol[self._key(r)]) for r in self.rows]

    def jacobian(self, ctx: Context) -> np.ndarray:
        return np.zeros((len(self.rows), ctx.space.dim))
