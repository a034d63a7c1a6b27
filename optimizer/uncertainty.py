"""The uncertain box of robust design: an adhesion range and parameter intervals.

Each uncertain parameter α_j (SI) has an interval [lo_j, hi_j]; the box centre c (the nominal
point) and half-widths h give the scaled coordinates s_j = (α_j − c_j) / h_j
(:class:`~optimizer.box.ScaledBox`, centred coordinates), in which the box is [−1, 1]^dim and its
circumscribing sphere has radius √dim (the distance a robust design needs).
Sources: ``mu_range`` (one range for every wheel, or one per axle), ``uncertain`` ({edge name:
(lo, hi)} in edge units) and a calibration result (the JSON of ``shimmy calibrate --json``,
read by :func:`optimizer.calibration.uncertainty_box`: ``parameters.NAME.ci95_profile``, ends
it lacks from ``ci95``, a flat side from the fit's ``bounds``). Validation raises
:class:`~optimizer.errors.BoundsError` naming the field.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dynamics.errors import ParameterError
from dynamics.model import Model
from dynamics.params import ParamSet

from .box import ScaledBox
from .calibration import uncertainty_box
from .errors import BoundsError

__all__ = [
    "UncertainParam",
    "UncertainBox",
    "build_box",
    "parse_uncertain_text",
    "parse_interval",
    "calibration_intervals",
    "read_calibration",
    "MAX_UNCERTAIN",
]

#: Most uncertain parameters of one box (2^n corners are audited).
MAX_UNCERTAIN = 4


@dataclass(frozen=True)
class UncertainParam:
    """One uncertain parameter: label (edge name: "mu", "mu_<axle>" or the parameter's edge
    name), the SI parameter names it moves together, its edge unit and factor (edge -> SI), the
    interval [lo, hi] (SI) and where it came from ("mu_range", "uncertain", "calibration")."""

    label: str
    names: tuple[str, ...]
    unit: str
    factor: float
    lo: float
    hi: float
    source: str

    @property
    def centre(self) -> float:
        return 0.5 * (self.lo + self.hi)

    @property
    def half(self) -> float:
        return 0.5 * (self.hi - self.lo)

    def to_edge(self, value_si: float) -> float:
        return float(value_si) / self.factor

    @property
    def group(self) -> str | tuple[str, ...]:
        """The parameter as the continuation names it: one SI name or a group of names."""
        return self.names[0] if len(self.names) == 1 else self.names


@dataclass(frozen=True)
class UncertainBox(ScaledBox):
    """The uncertain box (dim parameters), in centred coordinates s. Arrays are SI, shape
    (dim,)."""

    COORDINATES = "centred"
    params: tuple[UncertainParam, ...]

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(p.label for p in self.params)

    @property
    def lo(self) -> np.ndarray:
        return np.array([p.lo for p in self.params])

    @property
    def hi(self) -> np.ndarray:
        return np.array([p.hi for p in self.params])

    @property
    def required_distance(self) -> float:
        """√dim: the radius of the sphere that circumscribes the scaled box."""
        return math.sqrt(self.dim)

    def apply(self, ps: ParamSet, alpha: Sequence[float]) -> ParamSet:
        """Copy of ps with the uncertain parameters at alpha (dim,) SI."""
        return ps.copy(**{n: float(a) for p, a in zip(self.params, alpha) for n in p.names})

    def corners(self) -> np.ndarray:
        """The 2^dim corners of the box (2^dim, dim), SI."""
        return np.array(list(itertools.product(*[(p.lo, p.hi) for p in self.params])))

    def edge(self, alpha: Sequence[float]) -> dict[str, float]:
        """{label: value in edge units} of alpha (dim,) SI."""
        return {p.label: p.to_edge(a) for p, a in zip(self.params, alpha)}

    def to_dict(self) -> dict[str, Any]:
        """{label: {lo, hi, centre, half_width, unit, source}} in edge units."""
        return {
            p.label: {
                "lo": p.to_edge(p.lo),
                "hi": p.to_edge(p.hi),
                "centre": p.to_edge(p.centre),
                "half_width": p.to_edge(p.half),
                "unit": p.unit,
                "source": p.source,
            }
            for p in self.params
        }


def parse_interval(text: str, field: str) -> tuple[float, float]:
    """ "LO:HI" -> (lo, hi); BoundsError naming ``field`` if it is not two numbers."""
    parts = text.split(":")
    try:
        lo, hi = (float(v) for v in parts)
    except ValueError:
        raise BoundsError(field, f"use LO:HI (e.g. 40:65), got {text!r}") from None
    return lo, hi


def parse_uncertain_text(items: Sequence[str] | None) -> dict[str, tuple[float, float]]:
    """CLI form "NAME=LO:HI" (repeatable or comma-separated) -> {name: (lo, hi)} edge units."""
    out: dict[str, tuple[float, float]] = {}
    for item in items or []:
        for part in item.split(","):
            part = part.strip()
            if not part:
                continue
            if "=" not in part:
                raise BoundsError("uncertain", f"use NAME=LO:HI (e.g. M=40:65), got {part!r}")
            name, rng = (t.strip() for t in part.split("=", 1))
            out[name] = parse_interval(rng, f"uncertain.{name}")
    return out


def _check_interval(field: str, lo: float, hi: float) -> None:
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise BoundsError(field, f"interval must be finite, got [{lo}, {hi}]")
    if not lo < hi:
        raise BoundsError(field, f"empty or inverted interval [{lo:g}, {hi:g}]: need lo < hi")


def _mu_params(model: Model, mu_range: Any) -> list[UncertainParam]:
    """Adhesion range: (lo, hi) for every wheel, or ((lo, hi), ...) one per axle."""
    rng = np.asarray(mu_range, dtype=float) if mu_range is not None else None
    if rng is None:
        return []
    specs = {s.name: s for s in model.params}
    if rng.shape == (2,):
        ranges = [("mu", tuple(model.adhesion_params), rng, "mu_range")]
    elif rng.ndim == 2 and rng.shape[1] == 2 and rng.shape[0] == len(model.axles):
        if len(model.adhesion_params) != len(model.wheels):
            raise BoundsError("mu_range", f"model {model.name} has no per-wheel adhesion")
        ranges = []
        for k, (axle, wheels) in enumerate(model.axles.items()):
            names = tuple(model.adhesion_params[model.wheels.index(w)] for w in wheels)
            ranges.append((f"mu_{axle}", names, rng[k], f"mu_range.{k}"))
    else:
        raise BoundsError(
            "mu_range", f"give [lo, hi] or one [lo, hi] per axle ({len(model.axles)})"
        )
    out = []
    for label, names, (lo, hi), field in ranges:
        _check_interval(field, float(lo), float(hi))
        for n in names:
            for v in (lo, hi):
                try:
                    specs[n].check(float(v), field=field)
                except ParameterError as exc:
                    raise BoundsError(field, exc.reason) from None
        out.append(UncertainParam(label, names, "-", 1.0, float(lo), float(hi), "mu_range"))
    return out


def _param(
    model: Model, ps: ParamSet, name: str, lo: float, hi: float, source: str, field: str
) -> UncertainParam:
    try:
        spec, factor = ps.resolve(name)
    except ParameterError:
        raise BoundsError(field, f"unknown parameter {name!r} of model {model.name}") from None
    if spec.name in model.adhesion_params:
        raise BoundsError(field, "road adhesion is uncertain through mu_range, not here")
    if spec.name in model.design_variables:
        raise BoundsError(field, "a design variable cannot also be uncertain")
    _check_interval(field, lo, hi)
    for v in (lo, hi):
        try:
            spec.check(v * factor, field=field)
        except ParameterError as exc:
            raise BoundsError(field, exc.reason) from None
    unit = spec.edge_unit or spec.unit
    return UncertainParam(
        spec.edge_name, (spec.name,), unit, factor, lo * factor, hi * factor, source
    )


def calibration_intervals(
    calibration: Mapping[str, Any], field: str = "calibration"
) -> dict[str, tuple[float, float]]:
    """{name: (lo, hi)} (edge units) from a calibration result, the JSON ``shimmy calibrate
    --json`` writes (:meth:`optimizer.calibration.CalibrationResult.to_dict`), read by the
    calibration's own :func:`optimizer.calibration.uncertainty_box`: per fitted parameter the
    profile-likelihood 95 % interval ``ci95_profile``, an end it lacks from the Wald ``ci95``,
    and an end that is not defined (a flat side) from the fit's ``bounds``. BoundsError naming
    ``FIELD.parameters.NAME`` when a parameter has no end on a side."""
    params = calibration.get("parameters") if isinstance(calibration, Mapping) else None
    if not isinstance(params, Mapping) or not params:
        raise BoundsError(f"{field}.parameters", "a calibration result with fitted parameters")
    out = {}
    for name, entry in params.items():
        where = f"{field}.parameters.{name}"
        if not isinstance(entry, Mapping):
            raise BoundsError(where, f"a fitted parameter object, got {entry!r}")
        try:
            ((lo, hi),) = uncertainty_box({"parameters": {name: entry}}).values()
        except (TypeError, ValueError, IndexError, KeyError):
            raise BoundsError(
                where,
                "no 95 % interval end (ci95_profile, ci95) nor fit bound on a side, "
                "e.g. not identifiable",
            ) from None
        out[name] = (lo, hi)
    return out


def read_calibration(path: str | Path) -> dict[str, Any]:
    """The JSON of a calibration result file (BoundsError("calibration") if unreadable)."""
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise BoundsError("calibration", f"cannot read {str(path)!r}: {exc}") from None


def build_box(
    model: Model,
    ps: ParamSet,
    mu_range: Any = None,
    uncertain: Mapping[str, Sequence[float]] | None = None,
    calibration: Mapping[str, Any] | None = None,
    intervals: Mapping[str, Sequence[float]] | None = None,
) -> UncertainBox:
    """Validated uncertain box: the adhesion range first, then a calibration's intervals (a
    calibration result, or ``intervals`` {edge name: (lo, hi)} already read from one, as the
    service stores them in ``calibration_intervals``), then ``uncertain`` (an explicit interval
    replaces a calibration's). Raises BoundsError naming the field: ``mu_range`` (or
    ``mu_range.K``), ``uncertain.NAME``, ``calibration...``, ``calibration_intervals.NAME``."""
    out = _mu_params(model, mu_range)
    given: dict[str, UncertainParam] = {}
    for name, (lo, hi) in (calibration_intervals(calibration) if calibration else {}).items():
        p = _param(model, ps, name, lo, hi, "calibration", f"calibration.parameters.{name}")
        given[p.names[0]] = p
    for items, source, prefix in (
        (intervals, "calibration", "calibration_intervals"),
        (uncertain, "uncertain", "uncertain"),
    ):
        for name, pair in (items or {}).items():
            field = f"{prefix}.{name}"
            try:
                lo, hi = (float(x) for x in pair)
            except (TypeError, ValueError):
                raise BoundsError(field, f"give [lo, hi], got {pair!r}") from None
            p = _param(model, ps, name, lo, hi, source, field)
            given[p.names[0]] = p
    out += list(given.values())
    if not out:
        raise BoundsError("uncertain", "give mu_range, an uncertain parameter or a calibration")
    if len(out) > MAX_UNCERTAIN:
        raise BoundsError("uncertain", f"at most {MAX_UNCERTAIN} uncertain parameters")
    return UncertainBox(tuple(out))
