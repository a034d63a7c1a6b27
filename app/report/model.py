"""The parts of a design-review report, independent of its format: a :class:`Report` of
:class:`Section` s, each with paragraphs, warnings, bullets, :class:`Table` s and
:class:`Figure` s; and :func:`cell`, the text of one table cell."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

__all__ = ["Table", "Figure", "Section", "Report", "cell"]


@dataclass
class Table:
    """A table: caption, column headings and rows of cell texts."""

    caption: str
    columns: list[str]
    rows: list[list[str]]


@dataclass
class Figure:
    """A figure of the report: title and a builder of its matplotlib Figure."""

    title: str
    make: Callable[[], Any]


@dataclass
class Section:
    """A titled section; its parts are rendered in a fixed order by each format."""

    title: str
    paragraphs: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    figures: list[Figure] = field(default_factory=list)
    bullets: list[str] = field(default_factory=list)


@dataclass
class Report:
    """A whole report: title, subtitle, provenance rows (label, value) and sections."""

    title: str
    subtitle: str
    meta: list[tuple[str, str]]
    sections: list[Section]

    @property
    def figures(self) -> list[Figure]:
        return [f for s in self.sections for f in s.figures]


def cell(x: Any, digits: int = 4) -> str:
    """A value as table-cell text: ``digits`` significant digits for numbers, yes/no for
    booleans, a dash for a missing value."""
    if x is None:
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, float)):
        return f"{x:.{digits}g}"
    return str(x)
