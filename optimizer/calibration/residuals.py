"""The residual vector of a calibration and its Jacobian in the solver's coordinates θ.

r_i = (model_i − value_i) / σ_i (standardised); a row the candidate parameters cannot produce
gets the finite penalty ``settings.penalty`` and a reason, never NaN and never an exception.
Each row goes to the row family that takes its quantity (:func:`.rows.family_table`; with
``smooth_swing`` the max-swing rows are the peak of the stable branch; decay rows are
censored, one-sided terms), which computes its model
values at θ and, on request, their exact derivatives. Evaluations are cached by θ, and so is
the branch search of a condition at θ (shared by the fold and swing rows).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from dynamics.continuation import stability_report
from dynamics.model import Model
from dynamics.params import ParamSet

from .data import CalibrationData, Row
from .rows import FAMILIES, ProtocolRows, family_table
from .rows.base import Condition, Context, RowFamily, RowValue, WarmCache, condition_of
from .settings import DEFAULT_SETTINGS, CalibrationSettings
from .space import FitSetupError, FitSpace

__all__ = ["Evaluation", "Problem"]


@dataclass
class Evaluation:
    """Residuals at θ: model values and reasons per row, standardised residuals r (n,), χ²."""

    theta: np.ndarray
    values: list[RowValue]
    r: np.ndarray

    @property
    def chi2(self) -> float:
        return float(self.r @ self.r)


class Problem:
    """Residuals and Jacobian of one calibration (model, parameter set, data, fit space)."""

    def __init__(
        self,
        model: Model,
        ps: ParamSet,
        data: CalibrationData,
        space: FitSpace,
        settings: CalibrationSettings = DEFAULT_SETTINGS,
        tick: Callable[[], None] | None = None,
        warm_store: dict | None = None,
        smooth_swing: bool = False,
    ) -> None:
        self.model, self.ps, self.data, self.space, self.settings = model, ps, data, space, settings
        self.smooth_swing = smooth_swing
        self._reports: list[tuple[tuple, Any]] = []
        self.tick = tick or (lambda: None)
        self.warm_store = {} if warm_store is None else warm_store
        if model.caster_param in space.names and any(r.caster_deg is not None for r in data.rows):
            raise FitSetupError("fit.caster_deg", "caster is fitted and also set by data rows")
        self.values = np.array([r.value for r in data.rows])
        self.sigma = np.array([r.sigma for r in data.rows])
        self.families = self._families()
        self._cache: list[Evaluation] = []
        self._jac: list[tuple[np.ndarray, np.ndarray]] = []
        self.n_evaluations = 0

    def _families(self) -> list[RowFamily]:
        """One family per kind of row present, in :data:`.rows.FAMILIES` order."""
        table = family_table(self.smooth_swing)
        positions: dict[type[RowFamily], list[int]] = {fam: [] for fam in FAMILIES}
        for i, r in enumerate(self.data.rows):
            positions[table[r.quantity]].append(i)
        return [fam(self, pos) for fam, pos in positions.items() if pos]

    def branch_report(self, cond: Condition, ps: ParamSet, v_lo: float, v_hi: float, theta):
        """The branch search (:func:`dynamics.continuation.stability_report`) of a condition
        at θ: the one already made at this θ for this condition (whatever its range), else a
        new one over [v_lo, v_hi] (m/s). The last few are kept."""
        key = (cond.key, np.asarray(theta, dtype=float).tobytes())
        for k, rep in self._reports:
            if k == key:
                return rep
        rep = stability_report(self.model, ps, v_lo, v_hi)
        self._reports.append((key, rep))
        if len(self._reports) > 16:
            self._reports.pop(0)
        return rep

    def warm_cache(self, kind: str, key: tuple) -> WarmCache:
        """The warm-start cache of one case. Shared through ``warm_store`` between problems
        of the same model, base parameters and fit space (replicates of one data design)."""
        full = (
            kind,
            self.model.name,
            tuple(sorted(self.ps.values.items())),
            self.space.names,
            tuple(self.space.log),
            key,
        )
        if full not in self.warm_store:
            self.warm_store[full] = WarmCache(self.settings.cache_size)
        return self.warm_store[full]

    @property
    def derivative_free(self) -> bool:
        """True if some rows are piecewise constant (protocol rows): no Jacobian."""
        return any(not fam.EXACT_JACOBIAN for fam in self.families)

    @property
    def n(self) -> int:
        return len(self.data.rows)

    def condition(self, row: Row) -> Condition:
        return condition_of(self.model, self.ps, row)

    def context(self, theta: np.ndarray) -> Context:
        return Context(self.model, self.space, np.asarray(theta, dtype=float), self.settings)

    def evaluate(self, theta: Sequence[float]) -> Evaluation:
        """Model values and standardised residuals at θ (cached)."""
        theta = np.asarray(theta, dtype=float)
        for ev in self._cache:
            if np.array_equal(ev.theta, theta):
                return ev
        self.tick()
        ctx = self.context(theta)
        values: list[RowValue | None] = [None] * self.n
        for e in self.families:
            for pos, val in zip(e.positions, e.evaluate(ctx)):
                values[pos] = val
        r = np.zeros(self.n)
        pen = self.settings.penalty
        for i, v in enumerate(values):
            assert v is not None
            if v.penalized or v.model is None or not math.isfinite(v.model):
                v.penalized = True
                r[i] = pen
            else:
                r[i] = (v.model - self.values[i]) / self.sigma[i]
        ev = Evaluation(theta.copy(), values, r)  # type: ignore[arg-type]
        self.n_evaluations += 1
        self._cache.append(ev)
        if len(self._cache) > 8:
            self._cache.pop(0)
        return ev

    def protocol_summary(self, theta: Sequence[float]) -> list[dict[str, Any]]:
        """The protocol's intervals and max swings per condition of the protocol rows at θ
        (:meth:`.rows.ProtocolRows.summary`); [] without protocol rows."""
        ctx = self.context(theta)
        return [s for e in self.families if isinstance(e, ProtocolRows) for s in e.summary(ctx)]

    def residuals(self, theta: Sequence[float]) -> np.ndarray:
        return self.evaluate(theta).r

    def jacobian(self, theta: Sequence[float]) -> np.ndarray:
        """dr/dθ (n, k) at θ; rows with a penalty or a model value that does not exist are 0."""
        theta = np.asarray(theta, dtype=float)
        for t, J in self._jac:
            if np.array_equal(t, theta):
                return J
        ev = self.evaluate(theta)
        ctx = self.context(theta)
        J = np.zeros((self.n, self.space.dim))
        for e in self.families:
            Je = e.jacobian(ctx)
            for row, pos in enumerate(e.positions):
                J[pos] = Je[row]
        for i, v in enumerate(ev.values):
            J[i] = 0.0 if v.penalized else J[i] / self.sigma[i]
        J = np.where(np.isfinite(J), J, 0.0)
        self._jac.append((theta.copy(), J))
        if len(self._jac) > 4:
            self._jac.pop(0)
        return J
