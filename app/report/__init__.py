"""Design-review reports of finished jobs, as self-contained HTML or PDF (matplotlib's PDF
backend): :func:`render` for the service (``GET /v1/jobs/{id}/report``) and
:func:`write_report` for the CLI (``--report FILE.pdf|.html``)."""

from __future__ import annotations

from datetime import datetime
from pathlib import Path

from dynamics.errors import ParameterError

from .content import REPORT_KINDS, build_report
from .html import to_html
from .model import Report
from .pdf import to_pdf

__all__ = [
    "REPORT_KINDS",
    "FORMATS",
    "Report",
    "build_report",
    "render",
    "report_format",
    "write_report",
]

#: Format -> media type.
FORMATS = {"html": "text/html; charset=utf-8", "pdf": "application/pdf"}


def render(
    fmt: str,
    kind: str,
    request: dict,
    result: dict,
    job_id: str | None = None,
    created_at: datetime | None = None,
    calibration: dict | None = None,
) -> bytes:
    """The report of a job in ``fmt`` ("html" or "pdf"); calibration: the result of the
    calibration job a recommendation names (its fit section)."""
    if fmt not in FORMATS:
        raise ValueError(f"unknown report format {fmt!r}; use html or pdf")
    rep = build_report(kind, request, result, job_id, created_at, calibration)
    return to_html(rep).encode("utf-8") if fmt == "html" else to_pdf(rep)


def report_format(path: str | Path) -> str:
    """ "pdf" or "html" from a file name; raises ParameterError for anything else (the CLI
    checks before it computes)."""
    fmt = Path(path).suffix.lower().lstrip(".")
    fmt = "html" if fmt == "htm" else fmt
    if fmt not in FORMATS:
        raise ParameterError("report", f"give a .pdf or .html file name, got {Path(path).name!r}")
    return fmt


def write_report(path: str | Path, kind: str, request: dict, result: dict) -> Path:
    """Write the report to ``path``; the format follows its suffix (.pdf or .html)."""
    path = Path(path)
    path.write_bytes(render(report_format(path), kind, request, result))
    return path
