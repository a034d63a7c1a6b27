"""The fitted parameters: names, bounds, start values and the solver's coordinates θ.

A parameter whose valid range is non-negative and whose start and bounds are > 0 is fitted in
log space (θ = ln p); any other (a magic-formula coefficient that may be 0 or negative) in
linear space (θ = p): the natural coordinates of a :class:`~optimizer.box.ScaledBox`. Values
are SI inside; names and bounds given by the user use the edge name and unit (``caster_deg`` in
degrees). Default bounds: start / 2 to 2 · start (log parameters), start ± 1 (linear ones),
clipped to the valid range.
Everything here is checked before any computation (:func:`build_fit_space` raises
:class:`FitSetupError` naming the parameter).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from dynamics.errors import ParameterError
from dynamics.model import Model
from dynamics.params import ParamSet, ParamSpec

from ..box import ScaledBox

__all__ = ["FitSetupError", "FitSpace", "build_fit_space", "DEFAULT_BOUND_FACTOR"]

#: Default box of a log-space parameter: [start / f, start · f].
DEFAULT_BOUND_FACTOR = 2.0
#: Default half-width of a linear-space parameter's box (its unit).
DEFAULT_LINEAR_HALF_WIDTH = 1.0


class FitSetupError(ParameterError):
    """The fit cannot start: unknown or repeated parameter, adhesion parameter, bounds that
    are empty, outside the valid range or exclude the start value. ``field`` names it."""


@dataclass(frozen=True)
class FitSpace(ScaledBox):
    """Fitted parameters (dim of them), a box in natural coordinates θ. names: SI names; specs;
    log (dim,) bool; lo, hi, start (dim,) SI values; θ: ln p where log, else p."""

    COORDINATES = "natural"

    names: tuple[str, ...]
    specs: tuple[ParamSpec, ...]
    log: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    start: np.ndarray

    @property
    def edge_names(self) -> tuple[str, ...]:
        return tuple(s.edge_name for s in self.specs)

    @property
    def scaled_start(self) -> np.ndarray:
        return self.to_scaled(self.start)

    def directions(self, model: Model, theta: np.ndarray) -> np.ndarray:
        """Parameter directions (np_full, dim) of the θ coordinates: column i moves parameter i
        by dp/dθ_i (SI)."""
        D = np.zeros((model.np_full, self.dim))
        for i, (name, g) in enumerate(zip(self.names, self.derivative(theta))):
            D[model.index(name), i] = g
        return D

    def values(self, theta: np.ndarray) -> dict[str, float]:
        """{SI name: SI value} of θ."""
        return {n: float(v) for n, v in zip(self.names, self.from_scaled(theta))}

    def edge(self, p: np.ndarray) -> dict[str, float]:
        """{edge name: edge value} of SI values (dim,)."""
        return {s.edge_name: float(s.to_edge(v)) for s, v in zip(self.specs, np.ravel(p))}

    def at_bound(self, theta: np.ndarray, rtol: float = 1e-6) -> np.ndarray:
        """(dim,) bool: θ within rtol of the box width of a bound."""
        w = self.scaled_hi - self.scaled_lo
        t = np.asarray(theta, dtype=float)
        return (t - self.scaled_lo <= rtol * w) | (self.scaled_hi - t <= rtol * w)


def _default_box(spec: ParamSpec, start: float, log: bool) -> tuple[float, float]:
    if log:
        lo, hi = start / DEFAULT_BOUND_FACTOR, start * DEFAULT_BOUND_FACTOR
    else:
        lo, hi = start - DEFAULT_LINEAR_HALF_WIDTH, start + DEFAULT_LINEAR_HALF_WIDTH
    return max(lo, spec.lo), min(hi, spec.hi)


def build_fit_space(
    model: Model,
    ps: ParamSet,
    fit: Sequence[str],
    bounds: Mapping[str, tuple[float, float]] | None = None,
) -> FitSpace:
    """Checked fit space: fit names (edge or SI), bounds {name: (lo, hi)} in that name's edge
    unit; the start is each parameter's value in ``ps``. Raises :class:`FitSetupError`."""
    if not fit:
        raise FitSetupError("fit", "name at least one parameter to fit")
    specs: list[ParamSpec] = []
    for name in fit:
        try:
            spec, _ = ps.resolve(name)
        except ParameterError:
            raise FitSetupError(f"fit.{name}", "unknown parameter of this model") from None
        if spec in specs:
            raise FitSetupError(f"fit.{name}", "named twice")
        if spec.name in model.adhesion_params:
            raise FitSetupError(f"fit.{name}", "road adhesion is a condition of a row, not fitted")
        specs.append(spec)
    given: dict[str, tuple[float, float, str]] = {}
    for name, pair in (bounds or {}).items():
        try:
            spec, factor = ps.resolve(name)
        except ParameterError:
            raise FitSetupError(f"bounds.{name}", "unknown parameter of this model") from None
        if spec not in specs:
            raise FitSetupError(f"bounds.{name}", "bounds of a parameter that is not fitted")
        try:
            lo, hi = (float(x) * factor for x in pair)
        except (TypeError, ValueError):
            raise FitSetupError(f"bounds.{name}", f"give LO:HI, got {pair!r}") from None
        given[spec.name] = (lo, hi, name)
    log, lo_l, hi_l, start = [], [], [], []
    for spec in specs:
        p0 = float(ps.values[spec.name])
        is_log = spec.lo >= 0.0 and p0 > 0.0
        lo, hi, label = given.get(spec.name, (*_default_box(spec, p0, is_log), spec.edge_name))
        unit = spec.edge_unit or spec.unit
        where = f"bounds.{label}"
        if not (math.isfinite(lo) and math.isfinite(hi)) or not lo < hi:
            raise FitSetupError(
                where, f"empty interval [{spec.to_edge(lo):g}, {spec.to_edge(hi):g}] {unit}"
            )
        if lo < spec.lo or hi > spec.hi:
            raise FitSetupError(
                where,
                f"[{spec.to_edge(lo):g}, {spec.to_edge(hi):g}] {unit} leaves the valid range "
                f"[{spec.to_edge(spec.lo):g}, {spec.to_edge(spec.hi):g}] {unit}",
            )
        if is_log and lo <= 0.0:
            raise FitSetupError(
                where,
                f"a positive parameter is fitted in log space: lo > 0, got {spec.to_edge(lo):g}",
            )
        if not lo <= p0 <= hi:
            raise FitSetupError(
                where,
                f"[{spec.to_edge(lo):g}, {spec.to_edge(hi):g}] {unit} excludes the start value "
                f"{spec.to_edge(p0):g} {unit} (set it with --set or move the bounds)",
            )
        log.append(is_log)
        lo_l.append(lo)
        hi_l.append(hi)
        start.append(p0)
    return FitSpace(
        tuple(s.name for s in specs),
        tuple(specs),
        np.array(log, dtype=bool),
        np.array(lo_l),
        np.array(hi_l),
        np.array(start),
    )
