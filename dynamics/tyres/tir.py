"""Reader of TNO / Pacejka tyre property files (``.tir``, the MF-Tyre / ADAMS layout).

Syntax read: ``[SECTION]`` headers, ``KEY = value`` lines (a number, a quoted string or nothing),
``$`` and ``!`` comments (a whole line or the rest of one, outside quotes) and ``{...}`` table
blocks (``[SHAPE]``), which are skipped with a note. Keys and sections are case-insensitive and
kept upper case; a key is looked up by name whatever its section, as the MF solvers do.

``[UNITS]`` is honoured: :meth:`TirFile.number` returns SI values (m, N, rad) for the keys whose
dimension :data:`KEY_DIMENSIONS` knows, whatever LENGTH, FORCE and ANGLE the file declares. Every
error is a :class:`TirError` naming the file, the line and the key or section.
"""

from __future__ import annotations

import hashlib
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ShimmyError

__all__ = ["KEY_DIMENSIONS", "TirError", "TirFile", "parse_tir", "read_tir"]


class TirError(ShimmyError, ValueError):
    """A tyre property file cannot be used. ``source`` names the file, ``line`` the line (1-based,
    None when the file as a whole is at fault) and ``key`` the key or section concerned."""

    def __init__(self, source: str, line: int | None, key: str | None, message: str) -> None:
        where = source if line is None else f"{source}, line {line}"
        what = f" {key}:" if key else ""
        super().__init__(f"{where}:{what} {message}")
        self.source, self.line, self.key, self.reason = source, line, key, message


#: Factor to SI of each unit name a ``[UNITS]`` entry may give (lower case).
_UNITS: dict[str, dict[str, float]] = {
    "LENGTH": {
        **dict.fromkeys(("meter", "metre", "m", "meters", "metres"), 1.0),
        **dict.fromkeys(("mm", "millimeter", "millimetre", "millimeters"), 1e-3),
        **dict.fromkeys(("cm", "centimeter", "centimetre"), 1e-2),
        **dict.fromkeys(("km", "kilometer", "kilometre"), 1e3),
        **dict.fromkeys(("inch", "in", "inches"), 0.0254),
        **dict.fromkeys(("foot", "ft", "feet"), 0.3048),
    },
    "FORCE": {
        **dict.fromkeys(("newton", "n", "newtons"), 1.0),
        **dict.fromkeys(("kn", "kilonewton", "kilonewtons"), 1e3),
        **dict.fromkeys(("pound_force", "lbf", "pound-force"), 4.4482216152605),
        **dict.fromkeys(("kg_force", "kgf"), 9.80665),
    },
    "ANGLE": {
        **dict.fromkeys(("radian", "radians", "rad"), 1.0),
        **dict.fromkeys(("degree", "degrees", "deg"), math.pi / 180.0),
    },
    "MASS": {
        **dict.fromkeys(("kg", "kilogram", "kilograms"), 1.0),
        **dict.fromkeys(("gram", "g", "grams"), 1e-3),
        **dict.fromkeys(("pound_mass", "lbm"), 0.45359237),
        **dict.fromkeys(("tonne", "t"), 1e3),
    },
    "TIME": {
        **dict.fromkeys(("second", "seconds", "sec", "s"), 1.0),
        **dict.fromkeys(("millisecond", "ms"), 1e-3),
        **dict.fromkeys(("minute", "min"), 60.0),
        **dict.fromkeys(("hour", "h"), 3600.0),
    },
}

#: Dimension of the keys read with units: exponents of (LENGTH, FORCE, ANGLE). PKY1 is a
#: stiffness per unit slip angle (Kyα/Fz0), the shifts PHY* and QHZ* are angles.
KEY_DIMENSIONS: dict[str, tuple[int, int, int]] = {
    "UNLOADED_RADIUS": (1, 0, 0),
    "FNOMIN": (0, 1, 0),
    "FZMIN": (0, 1, 0),
    "FZMAX": (0, 1, 0),
    "LATERAL_STIFFNESS": (-1, 1, 0),
    "PKY1": (0, 0, -1),
    "PHY1": (0, 0, 1),
    "PHY2": (0, 0, 1),
    "QHZ1": (0, 0, 1),
    "QHZ2": (0, 0, 1),
    "ALPMIN": (0, 0, 1),
    "ALPMAX": (0, 0, 1),
}

_SECTION = re.compile(r"^\[\s*([A-Za-z0-9_ ]+?)\s*\]$")
_KEY = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\s*=\s*(.*)$")
_NUMBER = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eEdD][+-]?\d+)?$")


@dataclass(frozen=True)
class Entry:
    """One ``KEY = value`` of the file: value (float, str, or None when blank), section, line."""

    key: str
    value: float | str | None
    section: str
    line: int


@dataclass
class TirFile:
    """A parsed ``.tir`` file. ``entries`` by upper-case key (the first if a key appears in
    several sections; [UNITS] apart, in ``units``); ``sections`` maps each section to the line
    of its header and its keys; ``notes`` says what was skipped or ignored; ``text`` is the file
    as read."""

    source: str
    text: str
    entries: dict[str, Entry] = field(default_factory=dict)
    units: dict[str, Entry] = field(default_factory=dict)
    sections: dict[str, tuple[int, list[str]]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    @property
    def sha256(self) -> str:
        """SHA-256 (hex) of the file's text as UTF-8: its identity in provenance records."""
        return hashlib.sha256(self.text.encode("utf-8")).hexdigest()

    def has(self, key: str) -> bool:
        """True when ``key`` is given with a value (a blank value counts as absent)."""
        e = self.entries.get(key.upper())
        return e is not None and e.value is not None

    def error(self, key: str, message: str) -> TirError:
        """A :class:`TirError` about ``key``, at its line when the file has it."""
        e = self.entries.get(key.upper())
        return TirError(self.source, e.line if e else None, key.upper(), message)

    def raw(self, key: str) -> float | str:
        """The value of ``key`` as written (no unit conversion); missing or blank is an error."""
        e = self.entries.get(key.upper())
        if e is None:
            raise TirError(self.source, None, key.upper(), "missing (required by the reduction)")
        if e.value is None:
            raise TirError(self.source, e.line, e.key, "has no value (required by the reduction)")
        return e.value

    def number(self, key: str, default: float | None = None) -> float:
        """``key`` as a number in SI units; ``default`` (SI) when absent or blank, an error when
        absent without a default or not a number."""
        if default is not None and not self.has(key):
            return float(default)
        v = self.raw(key)
        if isinstance(v, str):
            raise self.error(key, f"not a number: {v!r}")
        return v * self.si_factor(key)

    def text_value(self, key: str) -> str | None:
        """``key`` as a string (quotes removed), None when absent or blank."""
        return None if not self.has(key) else str(self.raw(key)).strip()

    def si_factor(self, key: str) -> float:
        """Factor from the file's units to SI for ``key`` (1 for dimensionless keys)."""
        dims = KEY_DIMENSIONS.get(key.upper())
        if dims is None:
            return 1.0
        f = 1.0
        for quantity, power in zip(("LENGTH", "FORCE", "ANGLE"), dims):
            if power:
                f *= self.unit_factor(quantity) ** power
        return f

    def unit_factor(self, quantity: str) -> float:
        """SI factor of the file's unit for ``quantity`` (LENGTH, FORCE, ANGLE, MASS, TIME);
        SI when [UNITS] does not give it."""
        e = self.units.get(quantity)
        if e is None or e.value is None:
            return 1.0
        name = str(e.value).strip().lower()
        table = _UNITS[quantity]
        if name not in table:
            known = ", ".join(sorted({k for k in table if len(k) > 2}))
            raise TirError(self.source, e.line, quantity, f"unknown unit {e.value!r} ({known})")
        return table[name]


def _strip_comment(line: str) -> str:
    """The line without its ``$`` / ``!`` comment (quotes protect both characters)."""
    quote = None
    for i, ch in enumerate(line):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "'\"":
            quote = ch
        elif ch in "$!":
            return line[:i]
    return line


def _value(source: str, lineno: int, key: str, text: str) -> float | str | None:
    text = text.strip()
    if not text:
        return None
    if text[0] in "'\"":
        if len(text) < 2 or text[-1] != text[0]:
            raise TirError(source, lineno, key, f"unterminated string {text!r}")
        return text[1:-1]
    if _NUMBER.match(text):
        v = float(text.replace("d", "e").replace("D", "e"))
        if not math.isfinite(v):
            raise TirError(source, lineno, key, f"must be finite, got {text!r}")
        return v
    if text.lower().lstrip("+-") in ("nan", "inf", "infinity"):
        raise TirError(source, lineno, key, f"must be a finite number, got {text!r}")
    raise TirError(source, lineno, key, f"not a number nor a quoted string: {text!r}")


def parse_tir(text: str, source: str = "<text>") -> TirFile:
    """Parse the text of a ``.tir`` file; ``source`` names it in errors. Raises TirError when
    the text is not a tyre property file (no section, binary content, FILE_TYPE not 'tir'), on a
    line that is none of header / key / comment / table row, a non-finite number, a key given
    twice, or a section without any key."""
    if "\x00" in text:
        raise TirError(source, None, None, "not a .tir file (binary content)")
    tir = TirFile(source=source, text=text)
    section: str | None = None
    table: tuple[str, int, int] | None = None  # (section, line, rows) of a {...} block
    for lineno, raw in enumerate(text.splitlines(), start=1):
        if raw.lstrip()[:1] in ("$", "!"):
            continue
        line = _strip_comment(raw).strip()
        if not line:
            continue
        m = _SECTION.match(line)
        if m:
            table = _close_table(tir, table)
            section = m.group(1).strip().upper().replace(" ", "_")
            if section in tir.sections:
                first = tir.sections[section][0]
                raise TirError(source, lineno, section, f"section repeated (first at line {first})")
            tir.sections[section] = (lineno, [])
            continue
        if line.startswith("{"):
            if section is None:
                raise TirError(source, lineno, None, "not a .tir file (table before a section)")
            table = _close_table(tir, table)
            table = (section, lineno, 0)
            tir.sections[section][1].append("{table}")
            continue
        m = _KEY.match(line)
        if m and section is not None:
            table = _close_table(tir, table)
            key = m.group(1).upper()
            value = _value(source, lineno, key, m.group(2))
            if key in tir.sections[section][1]:
                raise TirError(source, lineno, key, f"given twice in [{section}]")
            entry = Entry(key, value, section, lineno)
            table_of = tir.units if section == "UNITS" else tir.entries
            old = table_of.setdefault(key, entry)
            if old is not entry:
                tir.notes.append(f"{key} also in [{section}] (line {lineno}): the first is used")
            tir.sections[section][1].append(key)
            continue
        if table is not None and _is_row(line):
            table = (table[0], table[1], table[2] + 1)
            continue
        if section is None:
            raise TirError(source, lineno, None, "not a .tir file (no [SECTION] header first)")
        raise TirError(source, lineno, section, f"cannot read line {line[:60]!r}")
    _close_table(tir, table)
    blank = [k for k, e in tir.entries.items() if e.value is None]
    if blank:
        tir.notes.append(
            f"{len(blank)} keys without a value, treated as absent: {', '.join(blank)}"
        )
    if not tir.sections:
        raise TirError(source, None, None, "not a .tir file (no [SECTION] header)")
    ftype = tir.text_value("FILE_TYPE")
    if ftype is not None and ftype.lower() != "tir":
        raise tir.error("FILE_TYPE", f"not a .tir file (FILE_TYPE = {ftype!r})")
    for name, (lineno, keys) in tir.sections.items():
        if not keys:
            raise TirError(source, lineno, name, "empty section")
    for q in _UNITS:
        tir.unit_factor(q)  # an unknown unit fails here, naming its line
    return tir


def _is_row(line: str) -> bool:
    return all(_NUMBER.match(c) for c in line.replace(",", " ").split())


def _close_table(tir: TirFile, table: tuple[str, int, int] | None) -> None:
    if table is not None:
        sec, lineno, rows = table
        tir.notes.append(f"[{sec}] table block at line {lineno} ({rows} rows) skipped")
    return None


def read_tir(path: str | Path) -> TirFile:
    """Read and parse a ``.tir`` file (any encoding that decodes as UTF-8 or Latin-1)."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise TirError(str(p), None, None, f"cannot read: {exc.strerror or exc}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    return parse_tir(text, p.name)
