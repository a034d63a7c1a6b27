"""Exceptions of the FMU export."""

from __future__ import annotations

from ..errors import CompileError, ShimmyError

__all__ = ["FmuExportError", "CompilerNotFoundError"]


class FmuExportError(ShimmyError):
    """An FMU cannot be built from this model or these settings; nothing was written."""


class CompilerNotFoundError(FmuExportError, CompileError):
    """No C compiler to build the FMU's binary (``CC`` or gcc/cc on the PATH)."""
