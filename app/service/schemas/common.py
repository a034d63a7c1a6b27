"""What every schema module of the HTTP edge shares: model configs, component names, units as
schema data, and the error bodies.

Units and examples are data, written once: a numeric field with a unit carries ``"x-unit":
"km/h"`` in its JSON schema (:func:`unit_extra`) and its example in ``examples``; neither is
repeated in the description. Dimensionless numbers and counts carry no unit.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, WithJsonSchema

__all__ = [
    "STRICT",
    "OUT",
    "X_UNIT",
    "KMH_UNIT",
    "DEG_UNIT",
    "camel",
    "unit_extra",
    "edge_unit",
    "name_choice",
    "ErrorResponse",
    "FieldError",
    "ValidationErrorResponse",
]

#: Requests: unknown names, strings for numbers, NaN and inf are rejected.
STRICT = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)
#: Responses: the documented fields only.
OUT = ConfigDict(extra="forbid")
#: JSON-schema key of a field's unit (OpenAPI specification extension).
X_UNIT = "x-unit"
#: Edge units of speeds and angles (the names' suffixes _kmh and _deg).
KMH_UNIT = "km/h"
DEG_UNIT = "deg"


def camel(name: str) -> str:
    """``dual_axle_9dof`` -> ``DualAxle9dof`` (schema component names)."""
    return "".join(p[:1].upper() + p[1:] for p in re.split(r"[^0-9A-Za-z]+", name) if p)


def edge_unit(unit: str | None) -> str:
    """The unit as published: '' for dimensionless ('-', '', None), else the unit."""
    return "" if unit in (None, "", "-") else str(unit)


def unit_extra(unit: str | None) -> dict[str, str] | None:
    """``json_schema_extra`` of a field in ``unit`` (None when dimensionless)."""
    u = edge_unit(unit)
    return {X_UNIT: u} if u else None


def name_choice(names: Mapping[str, str]) -> Any:
    """A string field that takes one of ``names`` (name -> what it is, with its unit).

    Validated as a ``Literal``; published as ``oneOf`` string constants, each with its
    description, instead of an ``enum``: parameter names such as ``I_k`` and ``i_k`` (or ``m``
    and ``M``) differ only in case, and code generators that turn enum values into upper-case
    member names (openapi-python-client's defaults) would make them collide.
    """
    choices = [{"const": n, "title": n, "description": d} for n, d in names.items()]
    return Annotated[
        Literal[tuple(names)],  # type: ignore[valid-type]
        WithJsonSchema({"type": "string", "oneOf": choices}),
    ]


class ErrorResponse(BaseModel):
    """An error that concerns the whole request (unknown job, wrong state, busy)."""

    model_config = OUT
    detail: str = Field(
        description="What went wrong, for people.",
        examples=["job 3f2a9c0e1b2d4c5f8a6b7c8d9e0f1a2b not found"],
    )


class FieldError(BaseModel):
    """One validation problem, naming its field."""

    model_config = OUT
    loc: list[str | int] = Field(
        description=(
            "Path of the offending field from the request root, e.g. "
            '["body", "parameters", "caster_deg"].'
        ),
        examples=[["body", "parameters", "caster_deg"]],
    )
    field: str = Field(
        description=(
            "Dotted name of the offending field within the body or query, e.g. "
            "'parameters.caster_deg', 'mu', 'speeds_kmh'."
        ),
        examples=["parameters.caster_deg"],
    )
    msg: str = Field(
        description="Why it was rejected, with units.",
        examples=["Input should be a finite number"],
    )
    type: str = Field(
        description="Machine-readable error type, e.g. 'less_than_equal', "
        "'extra_forbidden', 'finite_number', 'parameter'.",
        examples=["extra_forbidden"],
    )


class ValidationErrorResponse(BaseModel):
    """HTTP 422: the request is malformed or out of range; every entry names its field."""

    model_config = OUT
    detail: list[FieldError] = Field(description="The problems found, one per field.")
