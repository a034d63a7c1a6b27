"""Measurement rows of a calibration: the CSV / JSON format, parsed and checked per row and column.

Columns (CSV header or JSON keys): ``quantity,speed_kmh,mu,excitation_deg,wheel,value,sigma`` and,
for the protocol-level quantities, ``axle,caster_deg,edge,speed_lo_kmh,speed_hi_kmh``. Edge units:
speeds km/h, angles degrees, periods s, frequencies Hz. Lines starting with ``#`` are comments
(a data file can state its source there). Every bad row raises :class:`DataError` naming the row
(1-based data row; the header is row 0) and the column.

Quantities (:data:`QUANTITIES`):

* ``amplitude_deg``: settled amplitude of ``wheel`` (max |θ| over a window, the sweep protocol's
  measure) at ``speed_kmh`` after the initial excitation ``excitation_deg`` on every wheel;
* ``period_s`` / ``frequency_hz``: the shimmy period / frequency at ``speed_kmh`` (of the cycle
  the excitation reaches, 10° when ``excitation_deg`` is empty);
* ``fold_kmh``: a speed where shimmy appears or disappears (a fold of cycles); ``value`` is it;
  with ``edge`` lo / hi it is the lowest / highest fold of its condition (the outer edges of
  the speed range with shimmy), else the model fold nearest to ``value``;
* ``decay_kmh``: a censored observation: the excitation ``excitation_deg`` ended on straight
  running at the speed ``value`` (the settled swing was below the noise floor); ``sigma`` is
  the speed scale (km/h) of its one-sided term (:mod:`.rows.decay`);
* ``max_swing_deg``: the largest settled swing of ``axle`` over [speed_lo_kmh, speed_hi_kmh]
  under the 2° and 10° excitations;
* ``protocol_edge_kmh``: an edge (``edge`` lo or hi) of a speed interval where the 2° and 10°
  excitations settle on different amplitudes;
* ``caster_edge_deg``: the same in caster at the fixed ``speed_kmh``;
* ``no_coexistence``: the total length (km/h) of such speed intervals, which must be 0
  (``value`` 0 or empty).

``mu`` is empty (the call's μ applies), one value, one per axle or one per wheel separated by
``/`` ("0.6/0.6/0.8/0.8"). ``caster_deg`` is empty or the row's caster. ``sigma`` > 0 is the
standard deviation of ``value`` in its unit.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

from dynamics.errors import ParameterError
from dynamics.model import Model
from dynamics.sweep import EXCITATION_MAX_DEG, SPEED_MAX_KMH

from ..space import mu_case

__all__ = [
    "COLUMNS",
    "QUANTITIES",
    "CalibrationData",
    "DataError",
    "QuantitySpec",
    "Row",
    "parse_csv",
    "parse_rows",
]

#: Excitation (deg) of period / frequency rows without one, and of the protocol's large kick.
DEFAULT_EXCITATION_DEG = 10.0
#: The sweep protocol's two excitations (deg): small and large kick.
PROTOCOL_EXCITATIONS_DEG = (2.0, 10.0)
#: Default speed range (km/h) of the protocol-level quantities (the sweep's default range).
PROTOCOL_SPEEDS_KMH = (5.0, 100.0)


class DataError(ParameterError):
    """A bad calibration row: ``row`` (1-based data row, 0 = header), ``column``; ``field``
    is ``"<where>.<row index>.<column>"`` (``rows.2.sigma`` for the third JSON row)."""

    def __init__(self, where: str, row: int, column: str, message: str, line: int | None = None):
        at = f"row {row}" + (f" (line {line})" if line is not None else "")
        index = row - 1 if where == "rows" else row
        super().__init__(f"{where}.{index}.{column}", f"{at}, column {column}: {message}")
        self.row, self.column = row, column


@dataclass(frozen=True)
class QuantitySpec:
    """Row rules of one quantity: value unit; columns required / allowed besides
    quantity, value, sigma, mu and caster_deg; the value's lower bound (inclusive or not);
    whether the value is a speed (checked against the speed range) and may be empty."""

    unit: str
    required: tuple[str, ...] = ()
    allowed: tuple[str, ...] = ()
    value_min: float = 0.0
    value_min_inclusive: bool = True
    value_is_speed: bool = False
    value_optional: bool = False
    label: str = ""


QUANTITIES: dict[str, QuantitySpec] = {
    "amplitude_deg": QuantitySpec(
        "deg", ("speed_kmh", "excitation_deg", "wheel"), label="amplitude"
    ),
    "period_s": QuantitySpec(
        "s", ("speed_kmh",), ("excitation_deg",), value_min_inclusive=False, label="period"
    ),
    "frequency_hz": QuantitySpec(
        "Hz", ("speed_kmh",), ("excitation_deg",), value_min_inclusive=False, label="frequency"
    ),
    "fold_kmh": QuantitySpec("km/h", (), ("edge",), value_is_speed=True, label="fold speed"),
    "decay_kmh": QuantitySpec(
        "km/h", ("excitation_deg",), value_is_speed=True, label="decay (censored)"
    ),
    "max_swing_deg": QuantitySpec(
        "deg", ("axle",), ("speed_lo_kmh", "speed_hi_kmh"), label="max swing"
    ),
    "protocol_edge_kmh": QuantitySpec(
        "km/h",
        ("edge",),
        ("axle", "speed_lo_kmh", "speed_hi_kmh"),
        value_is_speed=True,
        label="protocol edge",
    ),
    "caster_edge_deg": QuantitySpec("deg", ("edge", "speed_kmh"), ("axle",), label="caster edge"),
    "no_coexistence": QuantitySpec(
        "km/h",
        (),
        ("axle", "speed_lo_kmh", "speed_hi_kmh"),
        value_optional=True,
        label="coexistence length",
    ),
}

#: Every column a row may have.
COLUMNS = (
    "quantity",
    "speed_kmh",
    "mu",
    "excitation_deg",
    "wheel",
    "value",
    "sigma",
    "axle",
    "caster_deg",
    "edge",
    "speed_lo_kmh",
    "speed_hi_kmh",
)
#: Columns every row may carry whatever its quantity.
_ALWAYS = ("quantity", "value", "sigma", "mu", "caster_deg")
#: Columns a CSV header must have.
REQUIRED_HEADER = ("quantity", "value", "sigma")


@dataclass(frozen=True)
class Row:
    """One checked measurement (edge units). row: 1-based data row; mu: per adhesion
    parameter, or None for the call's μ; the other fields are None where they do not apply."""

    row: int
    quantity: str
    value: float
    sigma: float
    speed_kmh: float | None = None
    mu: tuple[float, ...] | None = None
    excitation_deg: float | None = None
    wheel: str | None = None
    axle: str | None = None
    caster_deg: float | None = None
    edge: str | None = None
    speed_lo_kmh: float | None = None
    speed_hi_kmh: float | None = None

    @property
    def unit(self) -> str:
        return QUANTITIES[self.quantity].unit

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["mu"] = list(self.mu) if self.mu is not None else None
        return d


@dataclass(frozen=True)
class CalibrationData:
    """The checked rows of one data set and where they came from."""

    rows: tuple[Row, ...]
    source: str = ""
    notes: tuple[str, ...] = field(default_factory=tuple)

    def __len__(self) -> int:
        return len(self.rows)

    def quantities(self) -> set[str]:
        return {r.quantity for r in self.rows}


def _blank(v: Any) -> bool:
    return v is None or (isinstance(v, str) and not v.strip())


class _Checker:
    """Checks of one row; ``fail(column, message)`` raises the DataError."""

    def __init__(self, model: Model, where: str, row: int, line: int | None) -> None:
        self.model, self.where, self.row, self.line = model, where, row, line

    def fail(self, column: str, message: str) -> DataError:
        return DataError(self.where, self.row, column, message, self.line)

    def number(self, raw: Mapping[str, Any], col: str) -> float | None:
        v = raw.get(col)
        if _blank(v):
            return None
        if isinstance(v, bool):
            raise self.fail(col, f"not a number: {v!r}")
        try:
            x = float(v)
        except (TypeError, ValueError):
            raise self.fail(col, f"not a number: {v!r}") from None
        if not math.isfinite(x):
            raise self.fail(col, f"must be finite, got {v!r}")
        return x

    def speed(self, raw: Mapping[str, Any], col: str, value: float | None = None):
        v = self.number(raw, col) if value is None else value
        if v is not None and not 0.0 < v <= SPEED_MAX_KMH:
            raise self.fail(
                col, f"{v:g} km/h outside the model's speed range (0, {SPEED_MAX_KMH:g}]"
            )
        return v

    def mu(self, raw: Mapping[str, Any]) -> tuple[float, ...] | None:
        v = raw.get("mu")
        if _blank(v):
            return None
        if isinstance(v, (list, tuple)):
            parts: Sequence[Any] = v
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            parts = [v]
        else:
            parts = str(v).split("/")
        try:
            vals = [float(p) for p in parts]
        except (TypeError, ValueError):
            raise self.fail("mu", f"not a number or a '/' list: {v!r}") from None
        try:
            return tuple(mu_case(self.model, vals))
        except ParameterError as exc:
            raise self.fail("mu", exc.reason) from None

    def choice(self, raw: Mapping[str, Any], col: str, options: Sequence[str]) -> str | None:
        v = raw.get(col)
        if _blank(v):
            return None
        s = str(v).strip()
        if s not in options:
            raise self.fail(col, f"unknown {col} {s!r}: use one of {', '.join(options)}")
        return s


def _axles(model: Model) -> dict[str, str]:
    """Accepted axle names -> the model's axle key: the key, its 1-based number, or 'both'."""
    out = {k: k for k in model.axles}
    out.update({str(i + 1): k for i, k in enumerate(model.axles)})
    out["both"] = "both"
    return out


def _check_row(raw: Mapping[str, Any], model: Model, where: str, row: int, line: int | None) -> Row:
    c = _Checker(model, where, row, line)
    for col in raw:
        if col not in COLUMNS:
            raise c.fail(str(col), f"unknown column: use {', '.join(COLUMNS)}")
    q = raw.get("quantity")
    if _blank(q):
        raise c.fail("quantity", "missing quantity")
    q = str(q).strip()
    if q not in QUANTITIES:
        raise c.fail("quantity", f"unknown quantity {q!r}: use one of {', '.join(QUANTITIES)}")
    spec = QUANTITIES[q]
    for col in COLUMNS:
        if col in _ALWAYS or _blank(raw.get(col)):
            continue
        if col not in spec.required and col not in spec.allowed:
            raise c.fail(col, f"does not apply to {q} rows: leave it empty")
    for col in spec.required:
        if _blank(raw.get(col)):
            raise c.fail(col, f"missing {col} (required for {q} rows)")
    value = c.number(raw, "value")
    if value is None:
        if not spec.value_optional:
            raise c.fail("value", "missing value")
        value = 0.0
    if spec.value_is_speed:
        c.speed(raw, "value", value)
    elif value < spec.value_min or (value == spec.value_min and not spec.value_min_inclusive):
        op = ">=" if spec.value_min_inclusive else ">"
        raise c.fail("value", f"must be {op} {spec.value_min:g} {spec.unit}, got {value:g}")
    sigma = c.number(raw, "sigma")
    if sigma is None:
        raise c.fail("sigma", "missing sigma")
    if not sigma > 0:
        raise c.fail("sigma", f"must be > 0 (a standard deviation), got {sigma:g}")
    exc = c.number(raw, "excitation_deg")
    if exc is not None and not 0 < exc <= EXCITATION_MAX_DEG:
        raise c.fail("excitation_deg", f"{exc:g} deg outside (0, {EXCITATION_MAX_DEG:g}]")
    if exc is None and q in ("period_s", "frequency_hz"):
        exc = DEFAULT_EXCITATION_DEG
    caster = c.number(raw, "caster_deg")
    if caster is not None:
        spec_c = next((s for s in model.params if s.name == model.caster_param), None)
        if spec_c is None:
            raise c.fail("caster_deg", f"model {model.name} has no caster angle")
        lo, hi = spec_c.to_edge(spec_c.lo), spec_c.to_edge(spec_c.hi)
        if not lo <= caster <= hi:
            raise c.fail("caster_deg", f"{caster:g} deg outside [{lo:g}, {hi:g}] deg")
    axle = None
    if not _blank(raw.get("axle")):
        names = _axles(model)
        axle = names.get(str(raw["axle"]).strip())
        if axle is None:
            raise c.fail("axle", f"unknown axle {raw['axle']!r}: use one of {', '.join(names)}")
        if axle == "both" and q == "max_swing_deg":
            raise c.fail("axle", "max_swing_deg rows name one axle")
    lo_s, hi_s = c.speed(raw, "speed_lo_kmh"), c.speed(raw, "speed_hi_kmh")
    if spec.allowed and "speed_lo_kmh" in spec.allowed:
        lo_s = PROTOCOL_SPEEDS_KMH[0] if lo_s is None else lo_s
        hi_s = PROTOCOL_SPEEDS_KMH[1] if hi_s is None else hi_s
        if not lo_s < hi_s:
            raise c.fail("speed_hi_kmh", f"must be above speed_lo_kmh ({lo_s:g} km/h)")
        if spec.value_is_speed and not lo_s <= value <= hi_s:
            raise c.fail("value", f"{value:g} km/h outside the row's range [{lo_s:g}, {hi_s:g}]")
    return Row(
        row=row,
        quantity=q,
        value=value,
        sigma=sigma,
        speed_kmh=c.speed(raw, "speed_kmh"),
        mu=c.mu(raw),
        excitation_deg=exc,
        wheel=c.choice(raw, "wheel", model.wheels),
        axle=axle,
        caster_deg=caster,
        edge=c.choice(raw, "edge", ("lo", "hi")),
        speed_lo_kmh=lo_s,
        speed_hi_kmh=hi_s,
    )


def parse_rows(
    rows: Sequence[Mapping[str, Any]], model: Model, source: str = "rows"
) -> CalibrationData:
    """Checked data from JSON-like rows (one mapping per row); errors name ``rows.<i>.<col>``."""
    if not rows:
        raise ParameterError("rows", "no data rows")
    out = []
    for i, raw in enumerate(rows, start=1):
        if not isinstance(raw, Mapping):
            raise DataError("rows", i, "quantity", f"a row is an object, got {type(raw).__name__}")
        out.append(_check_row(raw, model, "rows", i, None))
    return CalibrationData(tuple(out), source)


def parse_csv(text: str, model: Model, source: str = "csv") -> CalibrationData:
    """Checked data from CSV text (header line first; ``#`` lines are comments, kept as notes).
    Errors name ``csv.<row>.<column>`` and give the row and line numbers."""
    lines = text.splitlines()
    notes = tuple(ln.lstrip("#").strip() for ln in lines if ln.lstrip().startswith("#"))
    numbered = [(k, ln) for k, ln in enumerate(lines, start=1) if ln.strip()]
    numbered = [(k, ln) for k, ln in numbered if not ln.lstrip().startswith("#")]
    if not numbered:
        raise ParameterError("csv", "empty file: no header line")
    reader = csv.reader(io.StringIO("\n".join(ln for _, ln in numbered)))
    records = list(reader)
    header = [h.strip() for h in records[0]]
    for col in header:
        if col not in COLUMNS:
            raise DataError(
                "csv", 0, col or "?", f"unknown column: use {', '.join(COLUMNS)}", numbered[0][0]
            )
    for col in REQUIRED_HEADER:
        if col not in header:
            raise DataError("csv", 0, col, "missing column in the header", numbered[0][0])
    if len(records) < 2:
        raise ParameterError("csv", "no data rows after the header")
    out = []
    for n, (rec, (line, _)) in enumerate(zip(records[1:], numbered[1:]), start=1):
        if len(rec) != len(header):
            col = header[min(len(rec), len(header) - 1)]
            raise DataError("csv", n, col, f"{len(rec)} cells, the header has {len(header)}", line)
        out.append(_check_row(dict(zip(header, rec)), model, "csv", n, line))
    return CalibrationData(tuple(out), source, notes)
