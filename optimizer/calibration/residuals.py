"""The residual vector of a calibration and its Jacobian in the solver's coordinates θ.

r_i = (model_i − value_i) / σ_i (standardised); a row the candidate parameters cannot produce
gets the finite penalty ``settings.penalty`` and a reason, never NaN and never an exception.
The rows are grouped by quantity family into evaluators (:mod:`.orbit_rows` for amplitude,
period and frequency rows, :mod:`.fold_rows` for fold speeds, :mod:`.protocol_rows` for the
protocol-level quantities, :mod:`.decay_rows` for the censored decays; with ``smooth_swing``
the max-swing rows go to :mod:`.swing_rows`, the peak of the stable branch); each computes its
model values at θ and, on request, their exact derivatives dmodel/dθ (edge units per unit θ).
Evaluations are cached by θ, and so is the branch search of a condition at θ (shared by the
fold and swing rows).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from dynamics.model import Model
from dynamics.params import ParamSet

from .data import CalibrationData, Row
from .settings import DEFAULT_SETTINGS, CalibrationSettings
from .space import FitSetupError, FitSpace

__all__ = [
    "Condition",
    "Context",
    "Evaluation",
    "Evaluator",
    "Problem",
    "RangeCase",
    "RowValue",
    "WarmCache",
    "condition_of",
]


@dataclass(frozen=True)
class Condition:
    """The operating condition of a group of rows: adhesion per adhesion parameter (None:
    the call's) and caster (deg, None: the parameter set's). ``ps``: the parameter set with
    them applied (before the fitted values)."""

    mu: tuple[float, ...] | None
    caster_deg: float | None
    ps: ParamSet = field(compare=False, hash=False)

    @property
    def key(self) -> tuple:
        return (self.mu, self.caster_deg)

    def label(self, model: Model) -> str:
        mus = self.ps.values
        mu = [mus[n] for n in model.adhesion_params]
        txt = f"μ {mu[0]:g}" if len(set(mu)) == 1 else "μ " + "/".join(f"{m:g}" for m in mu)
        return txt + ("" if self.caster_deg is None else f", caster {self.caster_deg:g}°")


def condition_of(model: Model, ps: ParamSet, row: Row) -> Condition:
    """The condition of a row: its μ (or ps's) and caster applied to ps."""
    c = ps.copy()
    if row.mu is not None:
        c = c.copy(**dict(zip(model.adhesion_params, row.mu)))
    if row.caster_deg is not None and model.caster_param is not None:
        spec = c.by_name[model.caster_param]
        c = c.copy(**{spec.name: spec.from_edge(row.caster_deg)})
    return Condition(row.mu, row.caster_deg, c)


@dataclass
class Context:
    """One point θ of the solver: the fit space's SI values and their parameter sets."""

    model: Model
    space: FitSpace
    theta: np.ndarray
    settings: CalibrationSettings

    @property
    def values(self) -> dict[str, float]:
        return self.space.values(self.theta)

    def ps_of(self, cond: Condition) -> ParamSet:
        """The condition's parameter set with the fitted values at θ."""
        return cond.ps.copy(**self.values)

    def directions(self) -> np.ndarray:
        """Parameter directions (np_full, k) of the θ coordinates at θ."""
        return self.space.directions(self.model, self.theta)


@dataclass
class RowValue:
    """A row's model value (edge units; None where the model cannot produce it), why, and
    whether the penalty replaces the residual."""

    model: float | None
    reason: str = ""
    penalized: bool = False


class Evaluator(Protocol):
    """A family of rows. ``positions``: their indices in the data."""

    positions: list[int]

    def evaluate(self, ctx: Context) -> list[RowValue]: ...

    def jacobian(self, ctx: Context) -> np.ndarray: ...


class WarmCache:
    """Solutions of one case at earlier θ, for warm starts: the nearest one in θ (∞-norm)."""

    def __init__(self, size: int) -> None:
        self.size = size
        self.entries: list[tuple[np.ndarray, Any]] = []

    def add(self, theta: np.ndarray, item: Any) -> None:
        self.entries.append((np.array(theta, dtype=float), item))
        if len(self.entries) > self.size:
            self.entries.pop(0)

    def nearest(self, theta: np.ndarray) -> tuple[float, Any]:
        """(distance, item) of the nearest entry, (inf, None) when empty."""
        best: tuple[float, Any] = (math.inf, None)
        for t, item in self.entries:
            d = float(np.max(np.abs(t - theta))) if t.size else 0.0
            if d < best[0]:
                best = (d, item)
        return best

    def at(self, theta: np.ndarray) -> Any:
        """The entry stored at exactly θ, or None."""
        for t, item in reversed(self.entries):
            if np.array_equal(t, theta):
                return item
        return None


@dataclass
class RangeCase:
    """One condition and speed range v_lo..v_hi (m/s) with the rows that read it
    (position, row) and its warm-start cache (the fold and the max-swing rows)."""

    cond: Condition
    v_lo: float
    v_hi: float
    rows: list[tuple[int, Row]] = field(default_factory=list)
    warm: WarmCache = field(default_factory=lambda: WarmCache(48))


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
        self.evaluators = self._evaluators()
        self._cache: list[Evaluation] = []
        self._jac: list[tuple[np.ndarray, np.ndarray]] = []
        self.n_evaluations = 0

    def _evaluators(self) -> list[Evaluator]:
        from .decay_rows import DECAY_QUANTITIES, DecayRows
        from .fold_rows import FoldRows
        from .orbit_rows import ORBIT_QUANTITIES, OrbitRows
        from .protocol_rows import PROTOCOL_QUANTITIES, ProtocolRows
        from .swing_rows import SwingRows

        kinds_ = ("orbit", "fold", "swing", "protocol", "decay")
        groups: dict[str, list[int]] = {k: [] for k in kinds_}
        for i, r in enumerate(self.data.rows):
            if r.quantity in DECAY_QUANTITIES:
                groups["decay"].append(i)
            elif r.quantity in ORBIT_QUANTITIES:
                groups["orbit"].append(i)
            elif r.quantity == "max_swing_deg" and self.smooth_swing:
                groups["swing"].append(i)
            elif r.quantity in PROTOCOL_QUANTITIES:
                groups["protocol"].append(i)
            else:
                groups["fold"].append(i)
        out: list[Evaluator] = []
        kinds = (
            ("orbit", OrbitRows),
            ("fold", FoldRows),
            ("swing", SwingRows),
            ("protocol", ProtocolRows),
            ("decay", DecayRows),
        )
        for kind, cls in kinds:
            if groups[kind]:
                out.append(cls(self, groups[kind]))
        return out

    def branch_report(self, cond: Condition, ps: ParamSet, v_lo: float, v_hi: float, theta):
        """The branch search (:func:`dynamics.continuation.stability_report`) of a condition
        at θ: the one already made at this θ for this condition (whatever its range), else a
        new one over [v_lo, v_hi] (m/s). The last few are kept."""
        from dynamics.continuation import stability_report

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
        from .protocol_rows import PROTOCOL_QUANTITIES

        return any(
            r.quantity in PROTOCOL_QUANTITIES
            and not (self.smooth_swing and r.quantity == "max_swing_deg")
            for r in self.data.rows
        )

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
        for e in self.evaluators:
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
        (:meth:`.protocol_rows.ProtocolRows.summary`); [] without protocol rows."""
        from .protocol_rows import ProtocolRows

        ctx = self.context(theta)
        return [s for e in self.evaluators if isinstance(e, ProtocolRows) for s in e.summary(ctx)]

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
        J = np.zeros((self.n, self.space.k))
        for e in self.evaluators:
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
