"""Design space: which parameters are designed, their bounds, the nominal design and the
weighted distance from it. The default design variables, their default box and the caster
parameter are the model's declarations (``Model.design_variables``, ``design_bounds``,
``caster_param``).

Values are SI inside (``caster`` in rad); bounds given by the user use the parameter's edge name
and unit (``caster_deg`` in degrees). Designs are arrays of shape (n, dim) in SI, dim = number of
design variables; ``u`` is the same design in the box's scaled coordinates, u = (d − lo) / (hi − lo)
(:class:`~optimizer.box.ScaledBox`, unit coordinates).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from dynamics.errors import ParameterError
from dynamics.model import Model
from dynamics.params import ParamSet, ParamSpec

from .box import ScaledBox
from .errors import BoundsError, OptionError

__all__ = [
    "DesignSpace",
    "build_space",
    "mu_case",
    "parse_bounds_text",
]

#: Box of a design variable without a bound (one chosen through ``design_variables`` that the
#: model does not design by default): nominal × [1 − f, 1 + f].
GENERIC_BOUND_FRACTION = 0.5


@dataclass(frozen=True)
class DesignSpace(ScaledBox):
    """Design variables of one problem, a box in unit coordinates u.

    names: SI parameter names (dim,). lo, hi: box (SI, (dim,)). floor: lower bound after the
    minimum caster (SI, (dim,)); the admissible set is floor <= d <= hi. nominal: the nominal
    design (SI, (dim,)), possibly outside the box. weights (dim,) and scale (dim,, SI): the change
    from nominal is sum_i weights_i |d_i − nominal_i| / scale_i (scale = |nominal|, or the box
    width where the nominal is 0), i.e. a weighted sum of relative changes.
    """

    COORDINATES = "unit"

    names: tuple[str, ...]
    specs: tuple[ParamSpec, ...]
    lo: np.ndarray
    hi: np.ndarray
    floor: np.ndarray
    nominal: np.ndarray
    weights: np.ndarray
    scale: np.ndarray

    @property
    def edge_names(self) -> tuple[str, ...]:
        return tuple(s.edge_name for s in self.specs)

    @property
    def scaled_nominal(self) -> np.ndarray:
        return self.to_scaled(self.nominal)

    @property
    def scaled_floor(self) -> np.ndarray:
        return self.to_scaled(self.floor)

    @property
    def scaled_cost(self) -> np.ndarray:
        """Change-from-nominal cost per unit of u, (dim,): distance = sum scaled_cost |u − u0|."""
        return self.weights * self.width / self.scale

    def clip(self, d: np.ndarray) -> np.ndarray:
        """Project SI designs (..., dim) onto the admissible box [floor, hi]."""
        return np.clip(np.asarray(d, dtype=float), self.floor, self.hi)

    def admissible(self, d: np.ndarray, tol: float = 1e-12) -> np.ndarray:
        """(n,) bool: inside [floor, hi] (relative tolerance of the box width)."""
        d = np.atleast_2d(d)
        t = tol * self.width
        return np.all((d >= self.floor - t) & (d <= self.hi + t), axis=1)

    def distance(self, d: np.ndarray) -> np.ndarray:
        """Weighted relative change from nominal, (n,) for designs (n, dim) (SI)."""
        d = np.atleast_2d(np.asarray(d, dtype=float))
        return np.sum(self.weights * np.abs(d - self.nominal) / self.scale, axis=1)

    def edge(self, d: np.ndarray) -> dict[str, float]:
        """One SI design (dim,) as {edge name: value in edge units}."""
        return {s.edge_name: float(s.to_edge(v)) for s, v in zip(self.specs, np.ravel(d))}

    def from_edge(self, values: Mapping[str, float]) -> np.ndarray:
        """{edge name: value} -> SI design (dim,); missing names take the nominal value."""
        out = self.nominal.copy()
        for i, s in enumerate(self.specs):
            if s.edge_name in values:
                out[i] = s.from_edge(float(values[s.edge_name]))
        return out

    def apply(self, ps: ParamSet, d: np.ndarray) -> ParamSet:
        """Copy of ``ps`` with the design (dim,) (SI) set."""
        return ps.copy(**{n: float(v) for n, v in zip(self.names, np.ravel(d))})

    def bounds_edge(self) -> dict[str, list[float]]:
        return {
            s.edge_name: [s.to_edge(a), s.to_edge(b)]
            for s, a, b in zip(self.specs, self.lo, self.hi)
        }


def _resolve(ps: ParamSet, name: str) -> tuple[ParamSpec, float]:
    try:
        return ps.resolve(name)
    except ParameterError as exc:
        raise BoundsError(name, "unknown parameter for this model") from exc


def parse_bounds_text(items: Sequence[str] | None) -> dict[str, tuple[float, float]]:
    """CLI form "name=lo:hi" (repeatable or comma-separated) -> {name: (lo, hi)} (edge units)."""
    out: dict[str, tuple[float, float]] = {}
    for item in items or []:
        for part in item.split(","):
            part = part.strip()
            if not part:
                continue
            if "=" not in part or ":" not in part:
                raise BoundsError(part, "use NAME=LO:HI (e.g. caster_deg=0.5:4)")
            name, rng = part.split("=", 1)
            lo_s, hi_s = rng.split(":", 1)
            try:
                out[name.strip()] = (float(lo_s), float(hi_s))
            except ValueError:
                raise BoundsError(name.strip(), f"not a number range: {rng!r}") from None
    return out


def build_space(
    model: Model,
    ps: ParamSet,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    weights: Mapping[str, float] | None = None,
    min_caster_deg: float | None = None,
    design_variables: Sequence[str] | None = None,
) -> DesignSpace:
    """Validated design space.

    bounds: {edge or SI name: (lo, hi)} in that name's unit; a name that is not a default design
    variable adds it. Variables without a bound use the model's declared default box
    (``model.design_bounds``, edge units) or nominal ±50 % (within the valid range).
    min_caster_deg raises the lower bound of the model's ``caster_param`` (if it has one).
    Raises :class:`BoundsError` naming the parameter for an unknown name, an adhesion parameter,
    an empty interval (lo >= hi) or a bound outside the parameter's valid range.
    """
    bounds = dict(bounds or {})
    chosen: list[ParamSpec] = []
    for name in list(design_variables or model.design_variables) + list(bounds):
        spec, _ = _resolve(ps, name)
        if spec not in chosen:
            chosen.append(spec)
    if not chosen:
        raise BoundsError("design_variables", f"model {model.name} declares no design variables")
    for spec in chosen:
        if spec.name in model.adhesion_params:
            raise BoundsError(spec.edge_name, "road adhesion is the load case, not a design")
    given: dict[str, tuple[float, float, str]] = {}
    for name, pair in bounds.items():
        spec, factor = _resolve(ps, name)
        try:
            lo, hi = (float(x) for x in pair)
        except (TypeError, ValueError):
            raise BoundsError(name, f"give (lo, hi), got {pair!r}") from None
        given[spec.name] = (lo * factor, hi * factor, name)
    lo_l, hi_l = [], []
    for spec in chosen:
        if spec.name in given:
            lo, hi, label = given[spec.name]
        elif spec.edge_name in model.design_bounds:
            lo, hi = (spec.from_edge(x) for x in model.design_bounds[spec.edge_name])
            label = spec.edge_name
        else:
            d0 = ps.values[spec.name]
            if d0 == 0.0:
                raise BoundsError(spec.edge_name, "nominal value is 0: give explicit bounds")
            a, b = sorted((d0 * (1 - GENERIC_BOUND_FRACTION), d0 * (1 + GENERIC_BOUND_FRACTION)))
            lo, hi, label = max(a, spec.lo), min(b, spec.hi), spec.edge_name
        unit = spec.edge_unit or spec.unit
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise BoundsError(label, f"bounds must be finite, got [{lo}, {hi}]")
        if lo >= hi:
            raise BoundsError(
                label,
                f"empty interval [{spec.to_edge(lo):g}, {spec.to_edge(hi):g}] {unit}: need lo < hi",
            )
        for v in (lo, hi):
            try:
                spec.check(v)
            except ParameterError as exc:
                raise BoundsError(exc.field, f"bound {exc.reason}") from None
        lo_l.append(lo)
        hi_l.append(hi)
    lo_a, hi_a = np.array(lo_l), np.array(hi_l)
    nominal = np.array([ps.values[s.name] for s in chosen])
    floor = lo_a.copy()
    if min_caster_deg is not None:
        if not math.isfinite(min_caster_deg):
            raise OptionError("min_caster_deg", f"must be finite, got {min_caster_deg}")
        for i, s in enumerate(chosen):
            if s.name == model.caster_param:
                floor[i] = max(lo_a[i], math.radians(min_caster_deg))
                if floor[i] >= hi_a[i]:
                    raise BoundsError(
                        s.edge_name,
                        f"minimum caster {min_caster_deg:g} deg is not "
                        f"below the upper bound {s.to_edge(hi_a[i]):g} deg",
                    )
    w = np.ones(len(chosen))
    for name, val in (weights or {}).items():
        try:
            spec, _ = ps.resolve(name)
        except ParameterError:
            raise OptionError(f"weights.{name}", "unknown parameter") from None
        if spec not in chosen:
            raise OptionError(f"weights.{name}", "not a design variable of this problem")
        if not (math.isfinite(float(val)) and float(val) >= 0.0):
            raise OptionError(f"weights.{name}", f"must be finite and >= 0, got {val}")
        w[chosen.index(spec)] = float(val)
    scale = np.where(np.abs(nominal) > 0, np.abs(nominal), hi_a - lo_a)
    return DesignSpace(
        tuple(s.name for s in chosen), tuple(chosen), lo_a, hi_a, floor, nominal, w, scale
    )


def mu_case(model: Model, case: float | Sequence[float]) -> list[float]:
    """Adhesion values per adhesion parameter for one case.

    case: one value for every wheel; a sequence with one value per adhesion parameter; or (if the
    model has one adhesion parameter per wheel) one value per axle. Raises ParameterError("mu").
    """
    vals = [float(case)] if isinstance(case, (int, float)) else [float(c) for c in case]
    n = len(model.adhesion_params)
    if len(vals) == 1:
        vals = vals * n
    elif len(vals) != n:
        axles = list(model.axles.values())
        if len(vals) == len(axles) and n == len(model.wheels):
            per = {w: vals[k] for k, ws in enumerate(axles) for w in ws}
            vals = [per[w] for w in model.wheels]
        else:
            raise ParameterError(
                "mu", f"give 1, {len(axles)} (per axle) or {n} adhesion values, got {len(vals)}"
            )
    specs = {s.name: s for s in model.params}
    for name, v in zip(model.adhesion_params, vals):
        specs[name].check(v)
    return vals
