"""Tyre property files (TNO / Pacejka ``.tir``): the reader (:mod:`.tir`), the reduction to the
models' magic-formula tyre (:mod:`.reduction`) and its application to a parameter set
(:mod:`.models`)."""

from .models import MODEL_TYRES, PARAMETER_OF, TyreSlots, apply_tyre, model_load, tyre_parameters
from .reduction import FAMILIES, QUANTITIES, ReducedTyre, formulas, mf_lateral_force, reduce_tyre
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
