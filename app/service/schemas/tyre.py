"""The request's tyre: the text of a TNO / Pacejka ``.tir`` property file, reduced at the
model's load (:mod:`dynamics.tyres`). It sets the tyre's force law, relaxation length and trail;
a parameter also given in ``parameters`` keeps that value."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, Field

from dynamics import Model, ParameterError, ParamSet
from dynamics.tyres import TirError, apply_tyre, parse_tir

from .common import STRICT

__all__ = ["MAX_TIR_CHARS", "TyreFile", "apply_request_tyre", "tyre_field"]

#: Largest accepted .tir text (characters); real files are 10-30 k.
MAX_TIR_CHARS = 500_000


class TyreFile(BaseModel):
    """A tyre property file: its name (shown in the report) and its text."""

    model_config = STRICT
    name: str = Field(
        default="tyre.tir",
        min_length=1,
        max_length=200,
        description="File name, for messages and the report.",
        examples=["pac2002_185_80R14.tir"],
    )
    text: str = Field(
        min_length=1,
        max_length=MAX_TIR_CHARS,
        description=(
            "The file's text: FITTYP 61/62 (MF 6.1/6.2), 6/21/52 (MF 5.x) or PROPERTY_FILE_FORMAT "
            "'PAC2002'; [UNITS] honoured. An unusable file answers 422 naming its line and key."
        ),
    )


def tyre_field() -> tuple[Any, Any]:
    """The ``tyre`` field of a request: a TyreFile or null."""
    return (
        TyreFile | None,
        Field(
            default=None,
            description=(
                "Tyre property file reduced at the model's vertical load (see shimmy tyre): it "
                "sets mf_a1..mf_a8, mf_C, sigma and the pneumatic trail; null keeps the model's "
                "tyre. A parameter also given in parameters keeps that value."
            ),
        ),
    )


def apply_request_tyre(
    model: Model, ps: ParamSet, tyre: TyreFile | None, keep: dict[str, float]
) -> ParamSet:
    """``ps`` with the request's tyre applied (unchanged when there is none); an unusable
    file raises ParameterError on the field ``tyre``."""
    if tyre is None:
        return ps
    try:
        ps, _ = apply_tyre(model.name, ps, parse_tir(tyre.text, tyre.name), keep=keep)
    except TirError as exc:
        raise ParameterError("tyre", str(exc)) from None
    return ps
