"""Measured logs in, calibration rows out: readers (MDF 4, TDMS, CSV), the channel map and units,
and the reduction of steady-speed holds to settled amplitudes, frequencies and censored decays.

Entry points: :func:`read_log` / :func:`read_log_bytes` (format from the bytes), :func:`reduce_log`
(channel map, units, holds, rows), :class:`ReductionSettings`. Knows nothing of HTTP.
"""

from .channels import ChannelMap, build_map, guess_map, parse_pairs
from .errors import (
    ChannelNotFoundError,
    HoldTooShortError,
    LogCorruptError,
    LogFormatError,
    MeasurementError,
    NaNRunError,
    NoHoldError,
    SampleRateError,
    TimeBaseError,
    UnitError,
)
from .readers import FORMATS, Channel, Log, detect_format, read_log, read_log_bytes
from .reduce import HoldResult, Reduction, ReductionSettings, reduce_log

__all__ = [
    "FORMATS",
    "Channel",
    "ChannelMap",
    "ChannelNotFoundError",
    "HoldResult",
    "HoldTooShortError",
    "Log",
    "LogCorruptError",
    "LogFormatError",
    "MeasurementError",
    "NaNRunError",
    "NoHoldError",
    "Reduction",
    "ReductionSettings",
    "SampleRateError",
    "TimeBaseError",
    "UnitError",
    "build_map",
    "detect_format",
    "guess_map",
    "parse_pairs",
    "read_log",
    "read_log_bytes",
    "reduce_log",
]
