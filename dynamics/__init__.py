"""Shimmy dynamics: models, fast ensemble simulation and analysis (SI units throughout)."""

from .errors import CompileError, ModelNotFoundError, ParameterError, ShimmyError
from .model import KMH, Model, get_model, list_models, register
from .params import ParamSet, ParamSpec

__all__ = [
    "KMH",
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
