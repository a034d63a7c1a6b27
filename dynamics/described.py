"""A result field that carries its own documentation: :func:`described` is
``dataclasses.field`` with ``metadata={"description": ..., "unit": ..., "example": ...}``.

Each field of a result dataclass is described once, here on the field: what it is (prose without
its unit or an example), its edge unit when it has one ("km/h", "deg", "s", "1/s", ...) and an
example value. The service publishes them as the property's ``description``, ``x-unit`` and
``examples`` in its OpenAPI document; the numerics ignore them.
"""

from __future__ import annotations

import dataclasses
from typing import Any

__all__ = ["described", "DESCRIPTION", "UNIT", "EXAMPLE"]

#: Metadata keys of a described field.
DESCRIPTION, UNIT, EXAMPLE = "description", "unit", "example"

_MISSING: Any = dataclasses.MISSING


def described(
    description: str,
    *,
    unit: str | None = None,
    example: Any = _MISSING,
    default: Any = _MISSING,
    default_factory: Any = _MISSING,
) -> Any:
    """A dataclass field documented by ``description`` (no unit, no example in the text), its
    edge ``unit`` (None: dimensionless, a count, text or mixed units) and an ``example``
    value; ``default`` / ``default_factory`` as for :func:`dataclasses.field`."""
    meta: dict[str, Any] = {DESCRIPTION: description}
    if unit:
        meta[UNIT] = unit
    if example is not _MISSING:
        meta[EXAMPLE] = example
    return dataclasses.field(default=default, default_factory=default_factory, metadata=meta)
