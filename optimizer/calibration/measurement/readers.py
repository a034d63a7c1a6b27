"""Readers of measured logs: ASAM MDF 4 (asammdf), NI TDMS (npTDMS) and CSV, the format told by
the bytes, never by the file name.

A log is a set of channels, each with its own time base (s) and its unit as written in the file
(None where the file gives none). CSV: a header line, a time column (``time``, ``t``,
``timestamp``; unit s or ms), channels in columns, units in the header as ``name [unit]`` or
``name_unit`` (``VehSpd [km/h]``, ``theta1_deg``); ``#`` lines before the header are comments; the
delimiter is ``,``, ``;`` or a tab.
"""

from __future__ import annotations

import csv
import gc
import hashlib
import io
import re
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import LogCorruptError, LogFormatError, TimeBaseError

__all__ = ["FORMATS", "Channel", "Log", "detect_format", "read_log", "read_log_bytes"]

#: Formats this module reads, by their name in results.
FORMATS = ("mf4", "tdms", "csv")
#: Units a CSV ``name_unit`` header may end with (the part after the last underscore).
_SUFFIX_UNITS = {
    "deg": "deg",
    "rad": "rad",
    "kmh": "km/h",
    "kph": "km/h",
    "mps": "m/s",
    "mph": "mph",
    "s": "s",
    "ms": "ms",
}
_TIME_NAMES = ("time", "t", "timestamp", "zeit")


@dataclass(frozen=True)
class Channel:
    """One recorded channel: name, unit as in the file (None: none given), time t (s, (n,))
    and values (n,) in that unit."""

    name: str
    unit: str | None
    t: np.ndarray
    values: np.ndarray

    @property
    def rate_hz(self) -> float:
        """Sample rate (Hz) from the median time step; 0 for fewer than two samples."""
        if self.t.size < 2:
            return 0.0
        dt = float(np.median(np.diff(self.t)))
        return 1.0 / dt if dt > 0 else 0.0

    @property
    def duration_s(self) -> float:
        return float(self.t[-1] - self.t[0]) if self.t.size else 0.0

    def value_range(self) -> tuple[float, float] | None:
        """(min, max) of the finite values, None when there are none."""
        v = self.values[np.isfinite(self.values)]
        return (float(v.min()), float(v.max())) if v.size else None


@dataclass(frozen=True)
class Log:
    """A measured log: its name, format (:data:`FORMATS`), size (bytes), SHA-256 and channels."""

    name: str
    format: str
    size: int
    sha256: str
    channels: dict[str, Channel]

    def listing(self) -> list[dict]:
        """One entry per channel: name, unit, rate_hz, duration_s, min, max, samples."""
        out = []
        for ch in self.channels.values():
            rng = ch.value_range()
            out.append(
                {
                    "name": ch.name,
                    "unit": ch.unit,
                    "rate_hz": ch.rate_hz,
                    "duration_s": ch.duration_s,
                    "min": None if rng is None else rng[0],
                    "max": None if rng is None else rng[1],
                    "samples": int(ch.t.size),
                }
            )
        return out


def detect_format(head: bytes) -> str:
    """The format of a file from its first bytes: ``mf4`` (MDF identification block), ``tdms``
    (TDMS lead-in) or ``csv`` (text with a delimited header line); else LogFormatError."""
    if head.startswith((b"MDF     ", b"UnFinMF ")):
        return "mf4"
    if head.startswith((b"TDSm", b"TDSh")):
        return "tdms"
    sample = head[:65536]
    if b"\x00" not in sample:
        try:
            text = sample.decode("utf-8")
        except UnicodeDecodeError as exc:
            text = sample[: exc.start].decode("utf-8") if exc.start > len(sample) - 4 else ""
        lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
        if lines and any(d in lines[0] for d in ",;\t"):
            return "csv"
    shown = head[:8]
    raise LogFormatError(
        "log",
        f"not an MF4, TDMS or CSV file (starts with {shown!r}): an MDF 4 file starts with "
        "'MDF     ', a TDMS file with 'TDSm', a CSV file with a delimited header line",
    )


def read_log(path: str | Path) -> Log:
    """Read a log file (format from its bytes)."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise LogFormatError("log", f"cannot read {p}: {exc.strerror}") from None
    return read_log_bytes(data, p.name)


def read_log_bytes(data: bytes, name: str = "log") -> Log:
    """Read a log from its bytes; ``name`` is only reported."""
    fmt = detect_format(data[:65536])
    reader = {"mf4": _read_mf4, "tdms": _read_tdms, "csv": _read_csv}[fmt]
    channels = reader(data, name)
    if not channels:
        raise LogCorruptError("log", f"{name}: the {fmt.upper()} file has no data channels")
    for ch in channels.values():
        _check_time(ch, name)
    return Log(name, fmt, len(data), hashlib.sha256(data).hexdigest(), channels)


def _check_time(ch: Channel, name: str) -> None:
    if ch.t.size and not np.all(np.isfinite(ch.t)):
        k = int(np.flatnonzero(~np.isfinite(ch.t))[0])
        raise TimeBaseError("time", f"{name}, channel {ch.name!r}: time is missing at sample {k}")
    d = np.diff(ch.t)
    bad = np.flatnonzero(d <= 0)
    if bad.size:
        k = int(bad[0])
        raise TimeBaseError(
            "time",
            f"{name}, channel {ch.name!r}: time is not monotonic at sample {k + 1} "
            f"(t = {ch.t[k + 1]:.6g} s after {ch.t[k]:.6g} s; {bad.size} such steps)",
        )


def _corrupt(name: str, fmt: str, exc: BaseException) -> LogCorruptError:
    what = str(exc).strip().splitlines()[0][:200] if str(exc).strip() else type(exc).__name__
    return LogCorruptError("log", f"{name}: truncated or corrupt {fmt} file ({what})")


def _same_lengths(out: dict[str, Channel], name: str) -> dict[str, Channel]:
    for ch in out.values():
        if ch.t.size != ch.values.size:
            raise LogCorruptError("log", f"{name}: channel {ch.name!r} has a broken time base")
    return out


def _quiet_del(unraisable) -> None:
    """sys.unraisablehook while reading MF4: asammdf's ``MDF4.__del__`` raises AttributeError
    on an object whose constructor failed (a corrupt file); that is dropped, the rest passed on."""
    obj = getattr(unraisable, "object", None)
    if isinstance(unraisable.exc_value, AttributeError) and "asammdf" in repr(obj):
        return
    sys.__unraisablehook__(unraisable)


def _read_mf4(data: bytes, name: str) -> dict[str, Channel]:
    import logging

    from asammdf import MDF

    logging.getLogger("asammdf").setLevel(logging.CRITICAL)
    hook, sys.unraisablehook = sys.unraisablehook, _quiet_del
    try:
        return _read_mf4_blocks(MDF, data, name)
    finally:
        gc.collect()
        sys.unraisablehook = hook


def _read_mf4_blocks(MDF, data: bytes, name: str) -> dict[str, Channel]:  # noqa: N803
    out: dict[str, Channel] = {}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            mdf = MDF(io.BytesIO(data))
            try:
                for gi, group in enumerate(mdf.groups):
                    master = mdf.masters_db.get(gi)
                    for ci, ch in enumerate(group.channels):
                        if ci == master or ch.name in out:
                            continue
                        sig = mdf.get(group=gi, index=ci, raw=False)
                        vals = np.asarray(sig.samples)
                        if vals.ndim != 1 or vals.dtype.kind not in "fiub":
                            continue
                        out[ch.name] = Channel(
                            ch.name,
                            sig.unit or None,
                            np.asarray(sig.timestamps, dtype=float),
                            vals.astype(float),
                        )
            finally:
                mdf.close()
    except LogCorruptError:
        raise
    except Exception as exc:  # asammdf raises many types on bad bytes
        raise _corrupt(name, "MF4", exc) from None
    return _same_lengths(out, name)


def _read_tdms(data: bytes, name: str) -> dict[str, Channel]:
    from nptdms import TdmsFile

    out: dict[str, Channel] = {}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            f = TdmsFile.read(io.BytesIO(data))
            for group in f.groups():
                chans = group.channels()
                # a channel named like a time column is the group's time base
                tcol = next((c for c in chans if c.name.lower() in _TIME_NAMES), None)
                for c in chans:
                    if c is tcol:
                        continue
                    vals = np.asarray(c[:])
                    if vals.ndim != 1 or vals.dtype.kind not in "fiub":
                        continue
                    if tcol is not None:
                        t = np.asarray(tcol[:], dtype=float)
                        if str(tcol.properties.get("unit_string", "s")).strip() == "ms":
                            t = t / 1000.0
                    else:
                        t = _tdms_time(c, vals.size, name)
                    unit = c.properties.get("unit_string")
                    out[c.name] = Channel(
                        c.name, str(unit).strip() or None if unit else None, t, vals.astype(float)
                    )
    except LogCorruptError:
        raise
    except Exception as exc:  # npTDMS raises many types on bad bytes
        raise _corrupt(name, "TDMS", exc) from None
    return _same_lengths(out, name)


def _tdms_time(c, n: int, name: str) -> np.ndarray:
    """A waveform channel's time (s): wf_start_offset + k · wf_increment."""
    props = c.properties
    inc = props.get("wf_increment")
    try:
        inc = float(inc)
        off = float(props.get("wf_start_offset", 0.0) or 0.0)
    except (TypeError, ValueError):
        inc = 0.0
    if not inc > 0:
        raise LogCorruptError(
            "log",
            f"{name}: TDMS channel {c.name!r} has no time base: neither a wf_increment "
            "property nor a time channel in its group",
        )
    return off + inc * np.arange(n)


def parse_header(cell: str) -> tuple[str, str | None]:
    """A CSV header cell -> (channel name, unit or None): ``name [unit]``, ``name (unit)`` or
    ``name_unit`` with a known unit suffix."""
    s = cell.strip().strip('"').strip()
    m = re.fullmatch(r"(.*?)\s*[\[(]\s*([^\])]*?)\s*[\])]", s)
    if m and m.group(1):
        return m.group(1), m.group(2) or None
    if "_" in s:
        base, suf = s.rsplit("_", 1)
        if base and suf.lower() in _SUFFIX_UNITS:
            return base, _SUFFIX_UNITS[suf.lower()]
    return s, None


def _read_csv(data: bytes, name: str) -> dict[str, Channel]:
    import pandas as pd

    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise LogCorruptError(
            "log", f"{name}: not UTF-8 text at byte {exc.start} (a CSV log is UTF-8)"
        ) from None
    lines = text.splitlines()
    k0 = next(
        (k for k, ln in enumerate(lines) if ln.strip() and not ln.lstrip().startswith("#")), None
    )
    if k0 is None:
        raise LogCorruptError("log", f"{name}: no header line (only comments or blank lines)")
    header_line = lines[k0]
    delim = max(",;\t", key=header_line.count)
    cells = next(csv.reader([header_line], delimiter=delim))
    heads = [parse_header(c) for c in cells]
    names = [h[0] for h in heads]
    if any(not n for n in names):
        raise LogCorruptError("log", f"{name}: line {k0 + 1}: an empty column name in the header")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise LogCorruptError("log", f"{name}: line {k0 + 1}: column {dup[0]!r} appears twice")
    tcol = next((i for i, n in enumerate(names) if n.lower() in _TIME_NAMES), None)
    if tcol is None:
        raise LogCorruptError(
            "log",
            f"{name}: line {k0 + 1}: no time column (name one of {', '.join(_TIME_NAMES)}; "
            f"the header has {', '.join(repr(n) for n in names[:8])})",
        )
    body = "\n".join(lines[k0 + 1 :])
    if not body.strip():
        raise LogCorruptError("log", f"{name}: no data rows after the header (line {k0 + 1})")
    opts = dict(sep=delim, header=None, names=list(range(len(names))), comment="#")
    try:  # the fast path: every cell a number (or empty / nan)
        df = pd.read_csv(io.StringIO(body), dtype=float, engine="c", **opts)
        cols = {i: df[i].to_numpy(float) for i in range(len(names))}
    except Exception:  # a bad cell or a ragged row: read as text to name it
        df, cols = None, None
    if cols is None:
        try:
            df = pd.read_csv(io.StringIO(body), dtype=str, engine="c", na_filter=False, **opts)
        except Exception as exc:  # pandas.errors.ParserError and friends
            raise _corrupt(name, "CSV", exc) from None
        cols = {}
        for i, n in enumerate(names):
            raw = df[i].fillna("").astype(str).str.strip()
            num = pd.to_numeric(raw.where(raw != "", "nan"), errors="coerce").to_numpy(float)
            nan_words = raw.str.lower().isin(("", "nan", "na", "-nan"))
            bad = np.flatnonzero(np.isnan(num) & ~nan_words.to_numpy())
            if bad.size:
                r = int(bad[0])
                raise LogCorruptError(
                    "log",
                    f"{name}: data row {r + 1}, column {n!r}: not a number: {raw.iloc[r][:40]!r}",
                )
            cols[i] = num
    out: dict[str, Channel] = {}
    if df.shape[0] == 0:
        raise LogCorruptError("log", f"{name}: no data rows after the header (line {k0 + 1})")
    t = cols[tcol]
    if heads[tcol][1] == "ms":
        t = t / 1000.0
    elif heads[tcol][1] not in (None, "s"):
        raise LogCorruptError(
            "log", f"{name}: time column {names[tcol]!r} in {heads[tcol][1]!r}: use s or ms"
        )
    for i, (n, unit) in enumerate(heads):
        if i != tcol:
            out[n] = Channel(n, unit, t, cols[i])
    return out
