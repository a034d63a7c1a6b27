"""The content of a design-review report (a :class:`~app.report.model.Report`, figures built
when rendered).

:func:`build_report` makes it from a job's kind, request and result (the JSON the service
stores and the CLI prints): the vehicle variant with every parameter that differs from its
preset, the model and its spec version, per adhesion case the bifurcation diagrams before and
after, the fold curves with the design points, the amplitude curves and the table of
recommended values with margins, coexistence intervals and max swing; the robust-design audit
when the result has one and the calibration fit when the request names a calibration job
(:mod:`.calibration`); the assumptions and the model's known
departures from the papers; the software version, job id and date.
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from dynamics import get_model
from dynamics.analysis import report_from_dict
from dynamics.identity import identity, project_version
from dynamics.models.notes import notes_for
from dynamics.units import AMPLITUDE_RESOLUTION_DEG, fmt_amplitude, fmt_intervals
from dynamics.variant import changes

from . import figures
from .calibration import calibration_section
from .model import Figure, Report, Section, Table, cell

__all__ = ["build_report", "REPORT_KINDS"]

#: Job kinds that have a design-review report.
REPORT_KINDS = ("analysis", "recommendation")


def _mu_text(mu: Any) -> str:
    vals = mu if isinstance(mu, list) else [mu]
    return ", ".join(f"{float(v):g}" for v in sorted({float(v) for v in vals}))


def _variant(model, request: dict, parameters: dict[str, float] | None) -> Section:
    preset = request.get("preset")
    given = dict(request.get("parameters") or {})
    values = {**model.param_set({}, preset=preset).edge_dict(), **(parameters or {}), **given}
    rows = [
        [c.name, cell(c.value, 6), cell(c.preset, 6), c.unit if c.unit not in ("", "-") else "–"]
        for c in changes(model, values, preset)
    ]
    sec = Section("Vehicle variant")
    sec.paragraphs.append(
        f"Model {model.title} ({model.name}); preset: {preset or 'none (reference values)'}. "
        f"{len(rows)} parameter(s) differ from the {'preset' if preset else 'reference values'}."
    )
    if rows:
        sec.tables.append(
            Table(
                "Parameters that differ from the preset",
                ["parameter", "value", "preset", "unit"],
                rows,
            )
        )
    return sec


def _model_section(model) -> Section:
    notes = notes_for(model.name)
    fp = identity([model.name]).get("models", {}).get(model.name, "")
    sec = Section("Model and spec")
    if notes is None:
        sec.paragraphs.append(
            f"{model.title}: a plug-in model; it declares no spec notes (no spec version, "
            "assumptions or known departures)."
        )
    else:
        sec.paragraphs.append(f"Spec: {notes.spec}. Spec version {notes.spec_version}.")
    if fp:
        sec.paragraphs.append(f"Equations fingerprint (SHA-256 of the generated C): {fp[:16]}.")
    return sec


def _departures(model) -> Section:
    notes = notes_for(model.name)
    sec = Section("Assumptions and known departures from the papers")
    if notes is None:
        sec.paragraphs.append("None declared for this model.")
        return sec
    sec.paragraphs.append("Assumptions:")
    sec.bullets.extend(notes.assumptions)
    sec.bullets.extend(f"Departure: {d}" for d in notes.departures)
    return sec


def _extra(result: dict, key: str, title: str) -> Section | None:
    """A section for a result block another feature adds (the robust-design audit)."""
    block = result.get(key)
    if not block:
        return None
    sec = Section(title)
    items = block.items() if isinstance(block, dict) else enumerate(block)
    sec.tables.append(
        Table(
            title,
            ["item", "value"],
            [
                [str(k), cell(v) if not isinstance(v, (dict, list)) else str(v)[:200]]
                for k, v in items
            ],
        )
    )
    return sec


#: Columns of a Hopf-point table (the first names the design or the friction treatment).
HOPF_COLUMNS = ["friction", "speed (km/h)", "frequency (Hz)", "direction", "kind"]


def _hopf_row(first: str, h: dict) -> list[str]:
    """A Hopf point (JSON form) as a table row."""
    kind = h.get("kind") or "–"
    return [
        first,
        cell(h["speed_kmh"], 4),
        cell(h["frequency_hz"], 3),
        h["direction"].replace("_", " "),
        kind,
    ]


def _case_tables(r: dict) -> list[Table]:
    b, a = r["before"], r["after"]
    rows = [
        [k, cell(r["nominal"][k], 6), cell(v, 6), cell(r["change"][k], 4)]
        for k, v in r["recommended"].items()
    ]
    values = Table(
        "Recommended values (edge units as named)",
        ["variable", "nominal", "recommended", "change"],
        rows,
    )
    hm = r["hopf_margin"]
    res = r.get("amplitude_resolution_deg") or AMPLITUDE_RESOLUTION_DEG

    def coex(rep: dict) -> str:
        ivs = sorted({tuple(iv) for v in rep["protocol_coexistence_kmh"].values() for iv in v})
        return fmt_intervals(ivs, digits=3)

    def folds(rep: dict) -> str:
        f = rep.get("fold_coexistence_kmh")
        return "not computed" if f is None else fmt_intervals(f, digits=3)

    metrics = [
        [
            "Hopf margin (1/s), required ≥ " + cell(hm["required"], 3),
            cell(hm.get("nominal"), 3),
            cell(hm["achieved"], 3),
        ],
        [
            "unstable without friction (km/h)",
            fmt_intervals(b["margin"].get("unstable_kmh"), digits=3),
            fmt_intervals(a["margin"].get("unstable_kmh"), digits=3),
        ],
        ["coexistence, sweep protocol (km/h)", coex(b), coex(a)],
        ["coexistence, stability report (km/h)", folds(b), folds(a)],
    ]
    for axle in a["max_swing_deg"]:
        metrics.append(
            [
                f"max swing {axle} (deg)",
                fmt_amplitude(b["max_swing_deg"][axle], res),
                fmt_amplitude(a["max_swing_deg"][axle], res),
            ]
        )
    thr = [(rep.get("trigger_threshold_deg") or {}) for rep in (b, a)]
    metrics.append(
        [
            "smallest trigger amplitude (deg)",
            *[cell(t.get("min_deg"), 3) if t else "none" for t in thr],
        ]
    )
    stab = [(rep.get("stability_report") or {}).get("status", "not run") for rep in (b, a)]
    metrics.append(["stability report", *stab])
    out = [values, Table("Before and after", ["metric", "nominal", "recommended"], metrics)]
    hopf = [
        _hopf_row(w, h)
        for w, rep in (("nominal", b), ("recommended", a))
        for h in rep["hopf_points"]
    ]
    if hopf:
        out.append(Table("Hopf points, friction excluded", ["design", *HOPF_COLUMNS[1:]], hopf))
    mf = r.get("margin_first")
    if mf:
        rows = [[k, cell(v, 6)] for k, v in mf["design"].items()]
        rows.append(["Hopf margin (1/s)", cell(mf["achieved"], 3)])
        rows.append(["max swing (deg)", fmt_amplitude(mf["report"]["max_amplitude_deg"], res)])
        out.append(Table("Margin-first alternative: " + mf["message"], ["", "value"], rows))
    return out


def _recommendation(model, request: dict, result: dict, sections: list[Section]) -> None:
    for k, r in enumerate(result.get("recommendations", [])):
        sec = Section(f"Case {k + 1}: μ = {_mu_text(r['mu'])}")
        lo, hi = r["speeds_kmh"]
        sec.paragraphs.append(
            f"Status: {r['status']}. Operating range {lo:g}–{hi:g} km/h. {r['message']}"
        )
        sec.paragraphs.append(r["hopf_margin"].get("definition", ""))
        sec.warnings.extend(r.get("warnings", []))
        sec.tables.extend(_case_tables(r))
        for label, key in (("nominal", "before"), ("recommended", "after")):
            stab = (r[key].get("stability_report") or {}).get("report")
            if stab:
                rep = report_from_dict(stab)
                sec.figures.append(
                    Figure(
                        f"Bifurcation diagram, {label} design (μ = {_mu_text(r['mu'])})",
                        lambda rep=rep: figures.analysis(rep, request.get("preset")),
                    )
                )
                if label == "nominal" and rep.fold_curves:
                    sec.figures.append(
                        Figure(
                            "Fold curves of the nominal design with the design points",
                            lambda rep=rep, r=r: figures.fold_curves(rep, r, request.get("preset")),
                        )
                    )
        if r["before"].get("amplitude_curves") and r["after"].get("amplitude_curves"):
            sec.figures.append(
                Figure(
                    f"Steady amplitude vs speed, before and after (μ = {_mu_text(r['mu'])})",
                    lambda r=r: figures.amplitude_curves(model, r, request.get("preset")),
                )
            )
        sections.append(sec)


def _add_table(sec: Section, caption: str, columns: list[str], rows: list[list[str]]) -> None:
    """Add a table to the section when it has rows."""
    if rows:
        sec.tables.append(Table(caption, columns, rows))


def _analysis(model, request: dict, result: dict, sections: list[Section]) -> None:
    rep = report_from_dict(result)
    sec = Section(
        f"Stability report: μ = {_mu_text(rep.mu)}, "
        f"{rep.speed_range_kmh[0]:g}–{rep.speed_range_kmh[1]:g} km/h"
    )
    sec.paragraphs.append(f"Status: {rep.status}.")
    sec.paragraphs.extend(rep.explanation)
    if rep.status != "ok":
        sec.warnings.append(f"Partial report: {rep.message}")
    hopf = [_hopf_row(h.friction, vars(h)) for h in rep.hopf_points]
    _add_table(sec, "Hopf points of straight running", HOPF_COLUMNS, hopf)
    sec.tables.append(
        Table(
            "Coexistence and folds",
            ["quantity", "value"],
            [
                ["coexisting attractors (km/h)", fmt_intervals(rep.coexistence_kmh, digits=4)],
                ["folds of cycles (km/h)", ", ".join(f"{v:.4g}" for v in rep.folds_kmh) or "none"],
            ],
        )
    )
    tips = [
        [
            fc.param,
            cell(t.value, 6),
            fc.unit,
            cell(t.speed_kmh, 4),
            "refined" if t.refined else "estimated",
        ]
        for fc in rep.fold_curves
        for t in fc.special_points
    ]
    _add_table(sec, "Tips of the fold curves", ["parameter", "value", "unit", "speed", "how"], tips)
    sec.figures.append(
        Figure("Bifurcation diagram", lambda: figures.analysis(rep, request.get("preset")))
    )
    if rep.fold_curves:
        sec.figures.append(
            Figure(
                "Fold curves with the design point",
                lambda: figures.fold_curves(rep, None, request.get("preset")),
            )
        )
    sections.append(sec)


def build_report(
    kind: str,
    request: dict,
    result: dict,
    job_id: str | None = None,
    created_at: datetime | None = None,
    calibration: dict | None = None,
) -> Report:
    """The design-review report of a finished job (see the module docstring); calibration:
    the result of the calibration job a recommendation names (calibration_job_id)."""
    if kind not in REPORT_KINDS:
        raise ValueError(
            f"no design-review report for {kind} jobs; kinds: {', '.join(REPORT_KINDS)}"
        )
    model = get_model(request.get("model") or result.get("model"))
    when = (created_at or datetime.now(UTC)).astimezone(UTC)
    params = result.get("parameters") if kind == "analysis" else None
    from .tyre import tyre_meta, tyre_section

    sections = [_variant(model, request, params), _model_section(model)]
    sections += [s for s in (tyre_section(request),) if s is not None]
    if kind == "recommendation":
        _recommendation(model, request, result, sections)
        extra = _extra(result, "robust", "Robust-design audit")
        if extra:
            sections.append(extra)
        fit = calibration_section(request, calibration)
        if fit:
            sections.append(fit)
    else:
        _analysis(model, request, result, sections)
    sections.append(_departures(model))
    meta = [
        ("software", f"shimmy {project_version()}"),
        ("job", job_id or "– (command line)"),
        ("date", when.strftime("%Y-%m-%d %H:%M UTC")),
        ("model", f"{model.title} ({model.name})"),
        ("kind", kind),
        *tyre_meta(request),
    ]
    title = "Shimmy design review" if kind == "recommendation" else "Shimmy stability report"
    return Report(title, f"{model.title}, {kind}", meta, sections)
