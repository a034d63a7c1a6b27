"""Form fields with the API's constraints: numeric inputs and choices, and number texts.

A :class:`NumberField` carries what the API enforces for one number (min, max, exclusive bounds,
integer), its unit and default; the page renders it with Jinja2 and the browser script validates
against the same data-* attributes before anything is sent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["NumberField", "ChoiceField", "num", "hint_num"]


def num(x: float | int | None) -> str:
    """Exact, round-tripping text of a number for an input value or data attribute."""
    if x is None:
        return ""
    if isinstance(x, bool):
        return str(int(x))
    if isinstance(x, int):
        return str(x)
    if math.isfinite(x) and x == int(x) and abs(x) < 1e15:
        return str(int(x))
    return repr(float(x))


def hint_num(x: float | int | None) -> str:
    """Short text of a number for people (6 significant digits)."""
    if x is None:
        return ""
    if isinstance(x, int) and not isinstance(x, bool):
        return str(x)
    return f"{float(x):.6g}"


@dataclass
class NumberField:
    """One numeric input with the API's constraints (edge unit)."""

    id: str
    name: str
    data_field: str  # the API's dotted field name (FieldError.field), e.g. parameters.caster_deg
    label: str
    unit: str = ""
    default: float | int | None = None
    min: float | None = None
    max: float | None = None
    exclusive_min: bool = False
    exclusive_max: bool = False
    integer: bool = False
    required: bool = True
    code: str = ""
    description: str = ""
    placeholder: str = ""

    @property
    def value(self) -> str:
        return num(self.default)

    @property
    def inputmode(self) -> str:
        """Phone keyboards: 'decimal' has no minus sign, so only for non-negative fields."""
        return "decimal" if self.min is not None and self.min >= 0 else "text"

    @property
    def hint(self) -> str:
        u = f" {self.unit}" if self.unit else ""
        parts = []
        h = (lambda x: str(int(x))) if self.integer else hint_num
        if self.default is not None:
            parts.append(f"default {h(self.default)}{u}")
        lo = h(self.min) if self.min is not None else "−∞"
        hi = h(self.max) if self.max is not None else "∞"
        if self.min is not None or self.max is not None:
            left = "(" if self.exclusive_min or self.min is None else "["
            right = ")" if self.exclusive_max or self.max is None else "]"
            parts.append(f"range {left}{lo}, {hi}{right}{u}")
        if self.integer:
            parts.append("whole number")
        if not self.required:
            parts.append("optional")
        text = " · ".join(parts)
        return text[:1].upper() + text[1:]

    def attrs(self) -> dict[str, str]:
        """data-* attributes the browser validates with."""
        a = {"data-field": self.data_field, "data-unit": self.unit, "data-label": self.label}
        if self.min is not None:
            a["data-min"] = num(self.min)
        if self.max is not None:
            a["data-max"] = num(self.max)
        if self.exclusive_min:
            a["data-exclusive-min"] = "1"
        if self.exclusive_max:
            a["data-exclusive-max"] = "1"
        if self.integer:
            a["data-integer"] = "1"
        if self.required:
            a["data-required"] = "1"
        if self.default is not None:
            a["data-default"] = num(self.default)
        return a


@dataclass
class ChoiceField:
    id: str
    name: str
    data_field: str
    label: str
    options: list[tuple[str, str]]  # (value, text)
    default: str
    description: str = ""
