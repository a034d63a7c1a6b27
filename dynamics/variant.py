"""The vehicle variant in words: which parameters differ from the preset (or the reference
values), in edge names and units, for plot titles and the design-review report."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from .model import Model

__all__ = ["Change", "changes", "variant_label"]


@dataclass(frozen=True)
class Change:
    """One parameter that differs from its preset: edge name, unit ('' when dimensionless),
    the value used and the preset's (both in the edge unit)."""

    name: str
    unit: str
    value: float
    preset: float

    def text(self) -> str:
        u = "" if self.unit in ("", "-") else f" {self.unit}"
        return f"{self.name} = {self.value:.4g}{u}"


def changes(
    model: Model, parameters: Mapping[str, float], preset: str | None = None
) -> list[Change]:
    """Parameters (edge names and units, as in a report's ``parameters``) that differ from the
    preset's value (reference value when no preset), adhesion parameters excluded (μ is given
    apart)."""
    base = model.param_set({}, preset=preset) if preset else model.param_set({})
    ref = base.edge_dict()
    out = []
    for spec in model.params:
        if spec.name in model.adhesion_params or spec.edge_name not in parameters:
            continue
        v, r = float(parameters[spec.edge_name]), float(ref[spec.edge_name])
        if abs(v - r) > 1e-9 * max(1.0, abs(r)):
            out.append(Change(spec.edge_name, spec.edge_unit or spec.unit, v, r))
    return out


def variant_label(
    model: Model,
    mu: Sequence[float],
    parameters: Mapping[str, float],
    preset: str | None = None,
) -> str:
    """ "μ = 0.6; caster_deg = 1.5 deg, k_t1 = 8e+05 N/m" (preset named when given)."""
    vals = sorted({float(m) for m in mu})
    parts = [f"μ = {', '.join(f'{m:g}' for m in vals)}"]
    if preset:
        parts.append(f"preset {preset}")
    ch = changes(model, parameters, preset)
    parts.append(", ".join(c.text() for c in ch) if ch else "reference values")
    return "; ".join(parts)
