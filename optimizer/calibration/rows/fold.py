"""Fold rows: speeds where shimmy appears or disappears, the folds of cycles (LPC).

Per condition: the folds are found once by the branch search of the stability report
(:func:`dynamics.continuation.stability_report`, over the data's speeds × [0.5, 1.5]); for new
parameters each known fold is tracked by Newton on the fold system at fixed parameters
(:func:`dynamics.continuation.track.track_fold`, from the fold of the nearest earlier θ); the
branch search runs again only when tracking fails or two folds merge. Each measured fold is
matched to the nearest model fold (a row with ``edge`` lo / hi: the lowest / highest one); no
fold → the penalty and the reason. Derivatives: exact,
dv_fold/dp = −(ψᵀ ∂F/∂p)/(ψᵀ ∂F/∂v) (:func:`~dynamics.continuation.track.fold_speed_sensitivity`).
"""

from __future__ import annotations

import numpy as np

from dynamics.continuation import stability_report
from dynamics.continuation.track import TrackedFold, fold_speed_sensitivity, track_fold
from dynamics.units import KMH

from ..data import Row
from .base import Condition, Context, FamilyHost, RangeCase, RowValue

__all__ = ["FoldRows", "find_folds", "folds_at"]

#: Two tracked folds closer than this (m/s) have merged (an isola about to vanish).
_MERGED = 0.01


def find_folds(model, ps, v_lo: float, v_hi: float, report=None) -> list[TrackedFold]:
    """Every refined fold of cycles in [v_lo, v_hi] (m/s) from the branch search (``report``,
    a :class:`dynamics.continuation.StabilityReport`, if already made)."""
    rep = report if report is not None else stability_report(model, ps, v_lo, v_hi)
    out = []
    for br in rep.branches:
        for sp in br.folds:
            if sp.refined:
                out.append(
                    TrackedFold(sp.speed, sp.period_s, sp.x0.copy(), br.scale.copy(), True, "found")
                )
    return sorted(out, key=lambda f: f.speed)


def folds_at(
    model, ps, known: list[TrackedFold] | None, v_lo, v_hi, max_shift, search=None
) -> list[TrackedFold]:
    """Folds for ps: the known ones tracked, or a new branch search when tracking fails
    (``search()``, if given, makes it and returns the report)."""
    if known:
        tracked = [
            track_fold(model, ps, f.x0, f.period_s, f.speed, f.scale, max_shift=max_shift)
            for f in known
        ]
        speeds = sorted(f.speed for f in tracked)
        merged = any(b - a < _MERGED for a, b in zip(speeds[:-1], speeds[1:]))
        if all(f.ok for f in tracked) and not merged:
            return sorted(tracked, key=lambda f: f.speed)
    return find_folds(model, ps, v_lo, v_hi, search() if search is not None else None)


class FoldRows:
    """The fold_kmh rows (module docstring)."""

    QUANTITIES = ("fold_kmh",)
    EXACT_JACOBIAN = True

    def __init__(self, problem: FamilyHost, positions: list[int]) -> None:
        self.model, self.problem = problem.model, problem
        self.positions = positions
        s = problem.settings
        by: dict[tuple, list[tuple[int, Row]]] = {}
        conds: dict[tuple, Condition] = {}
        for pos in positions:
            row = problem.data.rows[pos]
            cond = problem.condition(row)
            by.setdefault(cond.key, []).append((pos, row))
            conds[cond.key] = cond
        self.cases = []
        for key, rows in by.items():
            vals = [r.value for _, r in rows]
            lo = max(1.0, s.fold_search_lo_factor * min(vals)) * KMH
            hi = min(400.0, s.fold_search_hi_factor * max(vals)) * KMH
            case = RangeCase(conds[key], lo, hi, rows, problem.warm_cache("fold", (key, lo, hi)))
            self.cases.append(case)
        self.order = {pos: (c, r) for c in self.cases for pos, r in c.rows}
        self._last: tuple[np.ndarray, dict] | None = None

    def _solve(self, ctx: Context) -> dict[int, list[TrackedFold]]:
        if self._last is not None and np.array_equal(self._last[0], ctx.theta):
            return self._last[1]
        out = {}
        shift = ctx.settings.fold_max_shift_kmh * KMH
        for case in self.cases:
            ps = ctx.ps_of(case.cond)
            _, known = case.warm.nearest(ctx.theta)
            folds = folds_at(
                self.model,
                ps,
                known,
                case.v_lo,
                case.v_hi,
                shift,
                lambda c=case, p=ps: self.problem.branch_report(
                    c.cond, p, c.v_lo, c.v_hi, ctx.theta
                ),
            )
            case.warm.add(ctx.theta, folds)
            out[id(case)] = folds
        self._last = (ctx.theta.copy(), out)
        return out

    def _match(self, folds: list[TrackedFold], row: Row) -> TrackedFold | None:
        if not folds:
            return None
        if row.edge is not None:
            return min(folds, key=lambda f: f.speed if row.edge == "lo" else -f.speed)
        return min(folds, key=lambda f: abs(f.speed / KMH - row.value))

    def evaluate(self, ctx: Context) -> list[RowValue]:
        sol = self._solve(ctx)
        out = []
        for pos in self.positions:
            case, row = self.order[pos]
            f = self._match(sol[id(case)], row)
            if f is None:
                out.append(
                    RowValue(
                        None,
                        f"no fold of cycles in {case.v_lo / KMH:.1f}–{case.v_hi / KMH:.1f} km/h "
                        f"({case.cond.label(self.model)})",
                        True,
                    )
                )
            else:
                out.append(RowValue(f.speed / KMH))
        return out

    def jacobian(self, ctx: Context) -> np.ndarray:
        sol = self._solve(ctx)
        D = ctx.directions()
        J = np.zeros((len(self.positions), ctx.space.dim))
        done: dict[int, np.ndarray] = {}
        for n, pos in enumerate(self.positions):
            case, row = self.order[pos]
            f = self._match(sol[id(case)], row)
            if f is None:
                continue
            if id(f) not in done:
                ps = ctx.ps_of(case.cond)
                try:
                    done[id(f)] = fold_speed_sensitivity(self.model, ps, f, D) / KMH
                except np.linalg.LinAlgError:
                    done[id(f)] = np.zeros(ctx.space.dim)
            J[n] = done[id(f)]
        return J
