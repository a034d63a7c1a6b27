"""Parameter definitions: the single source of truth for name, SI unit, default and range.

Every model declares its parameters as a tuple of :class:`ParamSpec`. The service, the CLI,
the optimizer and the web form all read these specs; nothing else lists parameter names.
Values are SI inside (rad, m, kg, N, s). A spec may declare an *edge unit* ("deg") so that the
edges of the product show ``caster_deg`` while the model works in radians.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

from .errors import ParameterError
from .units import EDGE_UNITS

__all__ = ["ParamSpec", "ParamSet", "EDGE_UNITS", "param_table"]


@dataclass(frozen=True)
class ParamSpec:
    """One model parameter.

    name: identifier used everywhere (SI value). unit: SI unit string. default: SI value of the
    reference vehicle. lo/hi: closed valid range (SI). edge_unit: optional display unit ("deg"),
    giving the edge name ``f"{name}_{edge_unit}"``. group: engineering group for forms.
    """

    name: str
    unit: str
    default: float
    lo: float
    hi: float
    description: str
    group: str = "other"
    symbol: str = ""
    edge_unit: str | None = None

    def __post_init__(self) -> None:
        if not (self.lo <= self.default <= self.hi):
            raise ValueError(f"default of {self.name} outside its range")

    @property
    def edge_name(self) -> str:
        return f"{self.name}_{self.edge_unit}" if self.edge_unit else self.name

    @property
    def edge_factor(self) -> float:
        return EDGE_UNITS[self.edge_unit][1] if self.edge_unit else 1.0

    def to_edge(self, value_si: float) -> float:
        return value_si / self.edge_factor

    def from_edge(self, value_edge: float) -> float:
        return value_edge * self.edge_factor

    def check(self, value: float, field: str | None = None) -> float:
        """Return ``value`` (SI) as float or raise :class:`ParameterError` naming ``field``
        (default: the edge name)."""
        field = field or self.edge_name
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ParameterError(field, f"not a number: {value!r}") from None
        if not math.isfinite(value):
            raise ParameterError(field, f"must be finite, got {value}")
        if not (self.lo <= value <= self.hi):
            lo, hi = self.to_edge(self.lo), self.to_edge(self.hi)
            unit = self.edge_unit or self.unit
            u = "" if unit == "-" else f" {unit}"
            raise ParameterError(
                field, f"{self.to_edge(value):g}{u} outside valid range [{lo:g}, {hi:g}]{u}"
            )
        return value


def param_table(text: str) -> tuple[ParamSpec, ...]:
    """Parameter specs from a text table (the layout of the models' parameter tables).

    ``[group]`` lines open a group; each other line is ``name unit default lo hi symbol
    description`` separated by whitespace, the description taking the rest of the line and any
    following lines that start with whitespace. symbol "-" means the name itself. A unit that is
    an edge unit (a key of :data:`EDGE_UNITS`, e.g. "deg") declares that edge unit: the SI unit
    is its base ("rad") and default, lo and hi are given in the edge unit (``caster deg 2.5``
    is 2.5° = 2.5·DEG rad). Lines starting with "#" are comments.
    """
    rows: list[list[str]] = []
    group = "other"
    for raw in textwrap.dedent(text).splitlines():
        line = raw.rstrip()
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        if line[0].isspace():
            if not rows:
                raise ValueError(f"continuation line before the first row: {line.strip()!r}")
            rows[-1][-1] += " " + line.strip()
        elif line.startswith("[") and line.endswith("]"):
            group = line[1:-1].strip()
        else:
            cells = line.split(None, 6)
            if len(cells) != 7:
                raise ValueError(f"parameter row needs 7 columns, got {len(cells)}: {line!r}")
            rows.append([group, *cells])
    specs = []
    for group, name, unit, default, lo, hi, symbol, desc in rows:
        edge = unit if unit in EDGE_UNITS else None
        si_unit, factor = EDGE_UNITS[edge] if edge else (unit, 1.0)
        values = [float(v) * factor if edge else float(v) for v in (default, lo, hi)]
        sym = name if symbol == "-" else symbol
        specs.append(ParamSpec(name, si_unit, *values, desc, group, sym, edge))
    return tuple(specs)


@dataclass
class ParamSet:
    """An ordered, validated set of parameter values (SI) for one model.

    ``values`` is keyed by SI name. ``vector()`` gives the model's parameter vector, shape (n,).
    """

    specs: tuple[ParamSpec, ...]
    values: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        given = dict(self.values)
        self.values = {}
        for s in self.specs:
            self.values[s.name] = s.default
        self.update(given)

    @property
    def by_name(self) -> dict[str, ParamSpec]:
        return {s.name: s for s in self.specs}

    def resolve(self, name: str) -> tuple[ParamSpec, float]:
        """Map an SI or edge name to (spec, factor to SI)."""
        for s in self.specs:
            if name == s.name:
                return s, 1.0
            if s.edge_unit and name == s.edge_name:
                return s, s.edge_factor
        raise ParameterError(name, "unknown parameter for this model")

    def update(self, overrides: Mapping[str, float] | Iterable[tuple[str, float]]) -> ParamSet:
        items = overrides.items() if isinstance(overrides, Mapping) else overrides
        for name, value in items:
            spec, factor = self.resolve(name)
            try:
                v = float(value)
            except (TypeError, ValueError):
                raise ParameterError(name, f"not a number: {value!r}") from None
            self.values[spec.name] = spec.check(v * factor, field=name)
        return self

    def copy(self, **overrides: float) -> ParamSet:
        return ParamSet(self.specs, dict(self.values)).update(overrides)

    def vector(self) -> list[float]:
        return [self.values[s.name] for s in self.specs]

    def __getitem__(self, name: str) -> float:
        spec, factor = self.resolve(name)
        return self.values[spec.name] / factor

    def edge_dict(self) -> dict[str, float]:
        """Values keyed by edge name in edge units (``caster_deg`` in degrees)."""
        return {s.edge_name: s.to_edge(self.values[s.name]) for s in self.specs}
