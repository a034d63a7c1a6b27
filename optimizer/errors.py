"""Exception classes of the optimizer (specific subclasses of the dynamics errors)."""

from __future__ import annotations

from dynamics.errors import ParameterError, ShimmyError

__all__ = ["OptimizerError", "BoundsError", "OptionError"]


class OptimizerError(ShimmyError):
    """The optimizer could not run at all (a programming or set-up error, not an infeasible
    problem: infeasibility is reported in the result's ``status`` and ``message``)."""


class BoundsError(ParameterError):
    """Design bounds are invalid: unknown parameter, empty interval or outside the valid range.
    ``field`` names the parameter (edge name, e.g. ``caster_deg``)."""


class OptionError(ParameterError):
    """An optimizer option is invalid; ``field`` names the option."""
