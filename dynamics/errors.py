"""Exception classes of the dynamics package (python-control style: specific, catchable)."""

from __future__ import annotations

__all__ = [
    "ShimmyError",
    "ParameterError",
    "ModelNotFoundError",
    "CompileError",
    "Cancelled",
    "ClusterError",
    "VersionMismatchError",
    "ModelContractError",
]


class ShimmyError(Exception):
    """Base class of all errors raised by the shimmy packages."""


class ParameterError(ShimmyError, ValueError):
    """A parameter value or name is invalid. ``field`` names the offending parameter."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.reason = message


class ModelNotFoundError(ShimmyError, KeyError):
    """No model of that name in the registry."""


class ModelContractError(ShimmyError, ValueError):
    """A model breaks the model contract (:class:`dynamics.model.Model`). ``model`` names it,
    ``violations`` lists the broken rules as text ("rule 6 (wheels): ...")."""

    def __init__(self, model: str, violations: list[str]) -> None:
        super().__init__(f"model {model!r} breaks the model contract: " + "; ".join(violations))
        self.model = model
        self.violations = list(violations)


class CompileError(ShimmyError, RuntimeError):
    """The C code generated for a model failed to compile."""


class Cancelled(ShimmyError):
    """The caller cancelled the work (a chunk runner, a job's progress callback); no partial
    result is returned. The one cancellation signal of the project."""


class ClusterError(ShimmyError, ConnectionError):
    """A Dask cluster cannot be used: its scheduler is unreachable or it has no workers."""


class VersionMismatchError(ShimmyError):
    """A worker runs other code than the client (another shimmy version, or other model
    equations); its results would not be the client's, so the work is refused. The message names
    the worker and both versions."""
