"""The report as a PDF with matplotlib's PDF backend: A4 pages of text and tables, and one
page per figure (the figure embedded as a 200 dpi image with its caption)."""

from __future__ import annotations

import io
import textwrap

import matplotlib

matplotlib.use("Agg")
import matplotlib.image as mpimg  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.backends.backend_pdf import PdfPages  # noqa: E402

from .html import png_bytes  # noqa: E402
from .model import Report, Table  # noqa: E402

__all__ = ["to_pdf"]

A4 = (8.27, 11.69)
_TOP, _BOTTOM, _LEFT = 0.95, 0.05, 0.07
_LINE = 0.0165  # page fraction per 9 pt line
_WIDTH = 100  # characters per text line


class _Pages:
    """Flows lines of text onto A4 pages."""

    def __init__(self, pdf: PdfPages, footer: str) -> None:
        self.pdf, self.footer = pdf, footer
        self.fig = None
        self.y = _TOP
        self.page = 0

    def _new(self) -> None:
        self.close_page()
        self.fig = plt.figure(figsize=A4)
        self.page += 1
        self.y = _TOP

    def close_page(self) -> None:
        if self.fig is not None:
            self.fig.text(
                0.5, 0.02, f"{self.footer} — page {self.page}", ha="center", fontsize=7, color="0.4"
            )
            self.pdf.savefig(self.fig)
            plt.close(self.fig)
            self.fig = None

    def line(
        self,
        text: str,
        size: float = 9,
        weight: str = "normal",
        color: str = "k",
        family: str = "sans-serif",
        gap: float = 1.0,
    ) -> None:
        need = _LINE * gap * size / 9
        if self.fig is None or self.y - need < _BOTTOM:
            self._new()
        self.fig.text(
            _LEFT, self.y, text, fontsize=size, weight=weight, color=color, family=family, va="top"
        )
        self.y -= need

    def para(self, text: str, **kw) -> None:
        for ln in textwrap.wrap(text, _WIDTH) or [""]:
            self.line(ln, **kw)
        self.y -= _LINE * 0.4

    def table(self, t: Table) -> None:
        widths = [max(len(str(c)) for c in col) for col in zip(t.columns, *t.rows)]
        widths = [min(w, 40) for w in widths]
        fmt = "  ".join(f"{{:<{w}}}" for w in widths)
        self.para(t.caption, weight="bold")
        self.line(
            fmt.format(*[c[:w] for c, w in zip(t.columns, widths)]),
            size=7.5,
            family="monospace",
            weight="bold",
        )
        for row in t.rows:
            cells = [str(c) for c in row]
            wrapped = [textwrap.wrap(c, w) or [""] for c, w in zip(cells, widths)]
            for k in range(max(len(x) for x in wrapped)):
                self.line(
                    fmt.format(*[x[k] if k < len(x) else "" for x in wrapped]),
                    size=7.5,
                    family="monospace",
                )
        self.y -= _LINE * 0.6

    def figure(self, png: bytes, caption: str) -> None:
        self._new()
        img = mpimg.imread(io.BytesIO(png), format="png")
        h, w = img.shape[:2]
        aspect = h / w
        width = 0.86
        height = min(0.8, width * aspect * A4[0] / A4[1])
        width = height / aspect * A4[1] / A4[0]
        ax = self.fig.add_axes([(1 - width) / 2, _TOP - height, width, height])
        ax.imshow(img, interpolation="none")
        ax.set_axis_off()
        self.y = _TOP - height - 0.02
        self.para(caption, size=9)


def to_pdf(report: Report) -> bytes:
    """The PDF (bytes)."""
    buf = io.BytesIO()
    with PdfPages(
        buf, metadata={"Title": f"{report.title}: {report.subtitle}", "Creator": "shimmy"}
    ) as pdf:
        pages = _Pages(pdf, f"{report.title}: {report.subtitle}")
        pages.line(report.title, size=18, weight="bold", gap=1.6)
        pages.para(report.subtitle, size=11, color="0.3")
        for k, v in report.meta:
            pages.line(f"{k:<10} {v}", size=9, family="monospace")
        pages.y -= _LINE
        n = 0
        for s in report.sections:
            pages.line(s.title, size=13, weight="bold", gap=1.5)
            for w in s.warnings:
                pages.para(f"Warning: {w}", color="#b33a00", weight="bold")
            for p in s.paragraphs:
                if p:
                    pages.para(p)
            for b in s.bullets:
                pages.para(f"• {b}")
            for t in s.tables:
                pages.table(t)
            for f in s.figures:
                n += 1
                pages.figure(png_bytes(f.make()), f"Figure {n}. {f.title}")
                pages.close_page()
        pages.close_page()
    return buf.getvalue()
