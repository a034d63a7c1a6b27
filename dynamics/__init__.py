"""Shimmy dynamics: models, fast ensemble simulation and analysis (SI units throughout)."""

from .errors import Cancelled, CompileError, ModelNotFoundError, ParameterError, ShimmyError
from .model import Model, get_model, list_models, register
from .params import ParamSet, ParamSpec
from .units import DEG, KMH

__all__ = [
    "DEG",
    "KMH",
    "Cancelled",
    "CompileError",
    "Model",
    "ModelNotFoundError",
    "ParamSet",
    "ParamSpec",
    "ParameterError",
    "ShimmyError",
    "get_model",
    "list_models",
    "register",
]
