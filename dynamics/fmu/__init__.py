"""FMI 2.0 export of the models (Co-Simulation and Model Exchange FMUs)."""

from .errors import CompilerNotFoundError, FmuExportError
from .export import KINDS, FmuInfo, export_fmu, find_compiler
from .variables import START_EXCITATION_DEG, START_SPEED_KMH, variable_table

__all__ = [
    "KINDS",
    "START_EXCITATION_DEG",
    "START_SPEED_KMH",
    "CompilerNotFoundError",
    "FmuExportError",
    "FmuInfo",
    "export_fmu",
    "find_compiler",
    "variable_table",
]
