"""Units and the channel map of a measured log: which channel is the speed, which is each wheel.

Roles are ``speed`` and the model's wheel names (``theta1`` ... of ``shimmy models -v``). Units
come from the file; ``unit_overrides`` (``--unit NAME=UNIT``, NAME a channel or a role) supply or
replace them. Angles: deg, rad; speeds: km/h, m/s, mph. :func:`resolve` puts the mapped channels
on one time base (the first wheel's) in edge units: speed km/h, angles deg.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .errors import ChannelNotFoundError, NaNRunError, UnitError, did_you_mean
from .readers import Channel, Log

__all__ = [
    "ANGLE_UNITS",
    "SPEED_UNITS",
    "ChannelMap",
    "Signals",
    "angle_factor",
    "guess_map",
    "parse_pairs",
    "resolve",
    "speed_factor",
]

#: Angle unit spellings -> factor to degrees.
ANGLE_UNITS = {
    "deg": 1.0,
    "degree": 1.0,
    "degrees": 1.0,
    "°": 1.0,
    "rad": 180.0 / math.pi,
    "radian": 180.0 / math.pi,
    "radians": 180.0 / math.pi,
}
#: Speed unit spellings -> factor to km/h.
SPEED_UNITS = {
    "km/h": 1.0,
    "kmh": 1.0,
    "kph": 1.0,
    "km/hr": 1.0,
    "m/s": 3.6,
    "mps": 3.6,
    "m s-1": 3.6,
    "mph": 1.609344,
    "mi/h": 1.609344,
}


def _norm(unit: str | None) -> str:
    return (unit or "").strip().lower().replace("[", "").replace("]", "")


def _factor(kind: str, table: dict[str, float], unit: str | None, channel: str, names: str):
    """table[unit] of a channel's unit; UnitError naming the channel and the accepted names."""
    u = _norm(unit)
    first = names.split(",")[0]
    if not u:
        raise UnitError(
            f"unit.{channel}",
            f"{kind} channel {channel!r} has no unit in the file: give it with "
            f"--unit {channel}={first} (or{names[len(first) + 1 :]})",
        )
    if u not in table:
        raise UnitError(
            f"unit.{channel}",
            f"{kind} channel {channel!r} is in {unit!r}, not {'an' if kind == 'angle' else 'a'} "
            f"{kind} unit: use {names} (--unit {channel}={first})",
        )
    return table[u]


def angle_factor(unit: str | None, channel: str) -> float:
    """Factor of an angle channel's unit to degrees; UnitError for none or another unit."""
    return _factor("angle", ANGLE_UNITS, unit, channel, "deg, rad")


def speed_factor(unit: str | None, channel: str) -> float:
    """Factor of a speed channel's unit to km/h; UnitError for none or another unit."""
    return _factor("speed", SPEED_UNITS, unit, channel, "km/h, m/s, mph")


def parse_pairs(items: Sequence[str] | None, what: str) -> dict[str, str]:
    """``["A=B", ...]`` -> {A: B}; ParameterError-like UnitError naming the bad item."""
    out: dict[str, str] = {}
    for item in items or ():
        key, sep, val = str(item).partition("=")
        if not sep or not key.strip() or not val.strip():
            raise UnitError(what, f"{item!r}: write NAME=VALUE")
        out[key.strip()] = val.strip()
    return out


@dataclass(frozen=True)
class ChannelMap:
    """Channel names per role: ``speed`` and ``wheels`` {wheel name: channel}; ``guessed``
    lists the roles filled by :func:`guess_map` rather than given."""

    speed: str
    wheels: dict[str, str]
    guessed: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        return {"speed": self.speed, "wheels": dict(self.wheels), "guessed": list(self.guessed)}


_SPEED_WORDS = re.compile(r"(spd|speed|veloc|vel\b|vx|v_veh|vehv)", re.I)
_ANGLE_WORDS = re.compile(r"(ang|theta|kp|kingpin|steer|delta)", re.I)


def _wheel_of(name: str, wheels: Sequence[str], axles: Mapping[str, Sequence[str]]) -> str | None:
    """The wheel a channel name points to: the wheel's own name, or an axle number and side
    (``A1R``, ``Ax2_L``, ``axle1_left``: right is the axle's first wheel, left its second)."""
    low = name.lower()
    for w in sorted(wheels, key=len, reverse=True):
        if re.search(rf"(^|[^a-z0-9]){re.escape(w.lower())}($|[^a-z0-9])", low) or low == w.lower():
            return w
    m = re.search(r"a(?:xle)?[_ ]?(\d)[_ ]?(r|l|right|left)\b", low) or re.search(
        r"a(?:xle)?[_ ]?(\d)[_ ]?(r|l|right|left)", low
    )
    if m:
        axle_list = list(axles.values())
        k = int(m.group(1)) - 1
        if 0 <= k < len(axle_list):
            side = 0 if m.group(2).startswith("r") else 1
            ws = list(axle_list[k])
            if side < len(ws):
                return ws[side]
    return None


def guess_map(log: Log, wheels: Sequence[str], axles: Mapping[str, Sequence[str]]) -> dict:
    """Roles the channel names allow to guess: {"speed": name, wheel: name, ...} (only the ones
    found, each channel once)."""
    out: dict[str, str] = {}
    speed = [
        c.name
        for c in log.channels.values()
        if _norm(c.unit) in SPEED_UNITS or _SPEED_WORDS.search(c.name)
    ]
    if speed:
        with_unit = [n for n in speed if _norm(log.channels[n].unit) in SPEED_UNITS]
        out["speed"] = (with_unit or speed)[0]
    for c in log.channels.values():
        if c.name == out.get("speed"):
            continue
        w = _wheel_of(c.name, wheels, axles)
        if (
            w is not None
            and w not in out
            and (_norm(c.unit) in ANGLE_UNITS or _ANGLE_WORDS.search(c.name) or c.name == w)
        ):
            out[w] = c.name
    return out


def build_map(
    log: Log,
    wheels: Sequence[str],
    axles: Mapping[str, Sequence[str]],
    speed: str | None = None,
    channels: Mapping[str, str] | None = None,
) -> ChannelMap:
    """The channel map: the given roles, the rest guessed from the names. Errors name the role
    and the channel ("did you mean ...?")."""
    given = dict(channels or {})
    for role in given:
        if role not in wheels:
            raise ChannelNotFoundError(
                f"channel.{role}",
                f"unknown wheel {role!r}: the model's wheels are {', '.join(wheels)}",
            )
    guess = guess_map(log, wheels, axles)
    guessed = []
    if speed is None:
        if "speed" not in guess:
            raise ChannelNotFoundError(
                "channel.speed",
                "no speed channel recognised by name or unit: name it with --speed CHANNEL"
                + did_you_mean("speed", log.channels),
            )
        speed, _ = guess["speed"], guessed.append("speed")
    mapped = {}
    for w in wheels:
        if w in given:
            mapped[w] = given[w]
        elif w in guess and guess[w] not in given.values():
            mapped[w] = guess[w]
            guessed.append(w)
    if not mapped:
        raise ChannelNotFoundError(
            "channel",
            "no wheel angle channel recognised by name: map them with --channel "
            f"{wheels[0]}=CHANNEL" + did_you_mean(wheels[0], log.channels),
        )
    for role, ch in [("speed", speed), *mapped.items()]:
        if ch not in log.channels:
            raise ChannelNotFoundError(
                f"channel.{role}",
                f"no channel {ch!r} in {log.name}" + did_you_mean(ch, log.channels),
            )
    return ChannelMap(speed, mapped, tuple(guessed))


@dataclass(frozen=True)
class Signals:
    """The mapped channels on one time base: t (s, (n,)), speed (km/h, (n,)), angles
    {wheel: (n,) deg}, rate_hz; units as read (after overrides)."""

    t: np.ndarray
    speed_kmh: np.ndarray
    angles_deg: dict[str, np.ndarray]
    rate_hz: float
    units: dict[str, str]


def _check_nan(ch: Channel, log: Log) -> None:
    bad = ~np.isfinite(ch.values)
    if not bad.any():
        return
    d = np.diff(np.concatenate([[0], bad.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1
    t0, t1 = ch.t[starts[0]], ch.t[ends[0]]
    raise NaNRunError(
        f"channel.{ch.name}",
        f"{log.name}, channel {ch.name!r}: {int(bad.sum())} missing (NaN) or infinite samples in "
        f"{starts.size} run(s), the first from t = {t0:.3f} s to {t1:.3f} s "
        f"({ends[0] - starts[0] + 1} samples); cut the log or fill the gap",
    )


def resolve(log: Log, cmap: ChannelMap, unit_overrides: Mapping[str, str] | None = None) -> Signals:
    """The mapped channels in km/h and deg on the first wheel's time base (others
    interpolated linearly). Errors: units, NaN runs."""
    over = dict(unit_overrides or {})
    roles = {"speed": cmap.speed, **cmap.wheels}
    for key in over:
        if key not in log.channels and key not in roles:
            raise ChannelNotFoundError(
                f"unit.{key}",
                f"--unit names {key!r}, not a channel or a role" + did_you_mean(key, log.channels),
            )

    def unit_of(role: str, name: str) -> str | None:
        return over.get(name, over.get(role, log.channels[name].unit))

    units: dict[str, str] = {}
    sp = log.channels[cmap.speed]
    fs = speed_factor(unit_of("speed", cmap.speed), cmap.speed)
    units[cmap.speed] = str(unit_of("speed", cmap.speed))
    facs = {}
    for w, name in cmap.wheels.items():
        facs[w] = angle_factor(unit_of(w, name), name)
        units[name] = str(unit_of(w, name))
    for name in {cmap.speed, *cmap.wheels.values()}:
        _check_nan(log.channels[name], log)
    first = log.channels[next(iter(cmap.wheels.values()))]
    t = first.t

    def on_t(ch: Channel) -> np.ndarray:
        if ch.t is t or (ch.t.size == t.size and np.array_equal(ch.t, t)):
            return ch.values
        return np.interp(t, ch.t, ch.values)

    angles = {w: on_t(log.channels[n]) * facs[w] for w, n in cmap.wheels.items()}
    return Signals(t, on_t(sp) * fs, angles, first.rate_hz, units)
