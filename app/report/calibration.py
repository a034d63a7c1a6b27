"""The report's calibration-fit section: for a recommendation on calibrated parameters
(``calibration_job_id`` in its request), the fitted values with their units, Wald and profile
95 % intervals and identifiability, the goodness of fit, and the intervals the recommendation
carries (``calibration_intervals``)."""

from __future__ import annotations

from typing import Any

from .model import Section, Table, cell

__all__ = ["calibration_section"]


def _iv(iv: Any, unit: str = "") -> str:
    if not iv:
        return "–"
    lo, hi = (None, None) if len(iv) != 2 else iv
    txt = f"[{cell(lo)}, {cell(hi)}]"
    return f"{txt} {unit}".strip()


def calibration_section(request: dict, calibration: dict | None) -> Section | None:
    """The section, or None when the recommendation names no calibration. ``calibration``:
    the named calibration job's result (None when it is no longer stored: the intervals in the
    request are shown alone)."""
    job = request.get("calibration_job_id")
    if not job:
        return None
    sec = Section("Calibration fit")
    sec.paragraphs.append(
        f"The nominal parameters are the values fitted by calibration job {job}; the "
        "recommendation carries their 95 % intervals."
    )
    if calibration:
        rows = []
        for name, p in (calibration.get("parameters") or {}).items():
            unit = p.get("unit") or ""
            rows.append(
                [
                    name,
                    f"{cell(p.get('value'))} {unit}".strip(),
                    _iv(p.get("ci95"), unit),
                    _iv(p.get("ci95_profile"), unit),
                    cell(bool(p.get("identifiable"))),
                ]
            )
        sec.tables.append(
            Table(
                "Fitted parameters",
                ["parameter", "fitted", "Wald 95 %", "profile 95 %", "identifiable"],
                rows,
            )
        )
        rows_n = len(calibration.get("residuals") or [])
        src = calibration.get("source") or "the upload"
        sec.paragraphs.append(
            f"χ² = {cell(calibration.get('chi2'))} with {calibration.get('dof')} degrees of "
            f"freedom (p = {cell(calibration.get('p_value'), 3)}); {rows_n} data rows from "
            f"{src}. {calibration.get('message') or ''}".strip()
        )
    else:
        sec.paragraphs.append("The calibration job's result is no longer stored.")
    box = request.get("calibration_intervals") or {}
    if box:
        sec.tables.append(
            Table(
                "Intervals carried by the recommendation (edge units)",
                ["parameter", "95 % interval"],
                [[k, _iv(v)] for k, v in box.items()],
            )
        )
    return sec
