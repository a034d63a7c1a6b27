"""The types every row family shares: a row's condition, the point θ, a row's model value, the
warm-start caches, and what a family is and reads from its problem.

A row family computes the model values of the data rows of its quantities at θ and, on request,
their exact derivatives dmodel/dθ (edge units per unit θ; zeros for a family without them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol

import numpy as np

from dynamics.model import Model
from dynamics.params import ParamSet

from ..data import CalibrationData, Row
from ..settings import CalibrationSettings
from ..space import FitSpace

__all__ = [
    "Condition",
    "Context",
    "FamilyHost",
    "RangeCase",
    "RowFamily",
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


class FamilyHost(Protocol):
    """What a row family reads from the problem it belongs to
    (:class:`optimizer.calibration.residuals.Problem`)."""

    model: Model
    settings: CalibrationSettings
    data: CalibrationData

    def condition(self, row: Row) -> Condition: ...

    def warm_cache(self, kind: str, key: tuple) -> WarmCache: ...

    def branch_report(
        self, cond: Condition, ps: ParamSet, v_lo: float, v_hi: float, theta: np.ndarray
    ) -> Any: ...


class RowFamily(Protocol):
    """The rows of some quantities. QUANTITIES: the quantities it takes; EXACT_JACOBIAN: False
    when its model values are piecewise constant in θ (no derivative: the fit is then
    derivative-free). ``positions``: its rows' indices in the data."""

    QUANTITIES: ClassVar[tuple[str, ...]]
    EXACT_JACOBIAN: ClassVar[bool]
    positions: list[int]

    def __init__(self, problem: FamilyHost, positions: list[int]) -> None: ...

    def evaluate(self, ctx: Context) -> list[RowValue]: ...

    def jacobian(self, ctx: Context) -> np.ndarray: ...
