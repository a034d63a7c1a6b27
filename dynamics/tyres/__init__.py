"""Tyre property files (TNO / Pacejka ``.tir``): the reader, the reduction to the models'
magic-formula tyre and its application to a parameter set (:mod:`.tir`, :mod:`.reduction`)."""

from .reduction import (
    FAMILIES,
    MODEL_TYRES,
    PARAMETER_OF,
    QUANTITIES,
    ReducedTyre,
    TyreSlots,
    apply_tyre,
    formulas,
    mf_lateral_force,
    model_load,
    reduce_tyre,
    tyre_parameters,
)
from .tir import KEY_DIMENSIONS, TirError, TirFile, parse_tir, read_tir

__all__ = [
    "FAMILIES",
    "KEY_DIMENSIONS",
    "MODEL_TYRES",
    "PARAMETER_OF",
    "QUANTITIES",
    "ReducedTyre",
    "TirError",
    "TirFile",
    "TyreSlots",
    "apply_tyre",
    "formulas",
    "mf_lateral_force",
    "model_load",
    "parse_tir",
    "read_tir",
    "reduce_tyre",
    "tyre_parameters",
]
