"""Shimmy dynamics: models, fast ensemble simulation and analysis (SI units throughout)."""

from .errors import (
    Cancelled,
    CompileError,
    ModelContractError,
    ModelNotFoundError,
    ParameterError,
    ShimmyError,
)
from .model import Model, VehiclePathStates
from .params import ParamSet, ParamSpec
from .registry import broken_models, get_model, list_models, register
from .units import DEG, KMH

__all__ = [
    "DEG",
    "KMH",
    "Cancelled",
    "CompileError",
    "Model",
    "ModelContractError",
    "ModelNotFoundError",
    "ParamSet",
    "ParamSpec",
    "ParameterError",
    "ShimmyError",
    "VehiclePathStates",
    "broken_models",
    "get_model",
    "list_models",
    "register",
]
