"""Errors of measured logs: each names the problem (the file, the channel, the time or the hold).

Every one is a :class:`dynamics.errors.ParameterError` (``field`` says where: ``log``,
``channel.<role>``, ``unit.<channel>``, ``time``, ``holds``), so the CLI and the service report
them like any other bad input.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

from dynamics.errors import ParameterError

__all__ = [
    "ChannelNotFoundError",
    "HoldTooShortError",
    "LogCorruptError",
    "LogFormatError",
    "MeasurementError",
    "NaNRunError",
    "NoHoldError",
    "SampleRateError",
    "TimeBaseError",
    "UnitError",
    "did_you_mean",
]


class MeasurementError(ParameterError):
    """Base class of the errors of a measured log."""


class LogFormatError(MeasurementError):
    """The bytes are not an MF4, TDMS or CSV file."""


class LogCorruptError(MeasurementError):
    """The file has the format's signature but cannot be read (truncated, corrupt, bad cell)."""


class ChannelNotFoundError(MeasurementError):
    """A mapped channel is not in the file."""


class UnitError(MeasurementError):
    """A channel has no unit, or a unit that is not an angle / speed / time unit."""


class TimeBaseError(MeasurementError):
    """Time is not strictly increasing."""


class NaNRunError(MeasurementError):
    """A used channel has missing (NaN) samples."""


class SampleRateError(MeasurementError):
    """The sample rate is below 10 times the shimmy frequency."""


class NoHoldError(MeasurementError):
    """No steady-speed hold in the log (the message gives the speed histogram)."""


class HoldTooShortError(MeasurementError):
    """Steady speed is held, but never for the minimum duration."""


def did_you_mean(name: str, options: Iterable[str]) -> str:
    """' (did you mean 'X'?)' for the closest option names, or the list of options."""
    opts = list(options)
    close = difflib.get_close_matches(name, opts, n=3, cutoff=0.5)
    if not close:
        low = {o.lower(): o for o in opts}
        close = [low[k] for k in difflib.get_close_matches(name.lower(), list(low), 3, 0.5)]
    if close:
        return " (did you mean " + " or ".join(repr(c) for c in close) + "?)"
    shown = ", ".join(repr(o) for o in opts[:12]) + (" ..." if len(opts) > 12 else "")
    return f" (the file has {shown})" if opts else " (the file has no channels)"
