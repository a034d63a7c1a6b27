"""The report's tyre section: the request's .tir file (name, SHA-256, formulation), the values
it was reduced to at the model's load, the model parameters they became and the force curve."""

from __future__ import annotations

from dynamics import get_model
from dynamics.tyres import QUANTITIES, model_load, parse_tir, reduce_tyre, tyre_parameters
from dynamics.tyres.plot import tyre_figure

from .content import Figure, Section, Table

__all__ = ["tyre_meta", "tyre_section"]


def tyre_meta(request: dict) -> list[tuple[str, str]]:
    """Provenance row of the request's tyre file (its name and SHA-256), none without one."""
    t = request.get("tyre")
    if not t:
        return []
    tir = parse_tir(t["text"], t.get("name", "tyre.tir"))
    return [("tyre file", f"{tir.source}, SHA-256 {tir.sha256}")]


def tyre_section(request: dict) -> Section | None:
    """The tyre section of a request with a ``tyre`` object, None without one."""
    t = request.get("tyre")
    if not t:
        return None
    name = t.get("name", "tyre.tir")
    tir = parse_tir(t["text"], name)
    model = get_model(request["model"])
    ps = model.param_set(request.get("parameters") or {}, preset=request.get("preset"))
    red = reduce_tyre(tir, model_load(model.name, ps.values))
    sec = Section("Tyre")
    sec.paragraphs.append(
        f"File {name} (SHA-256 {tir.sha256}): {red.formulation}"
        f"{f' (FITTYP {red.fittyp})' if red.fittyp else ''}, FNOMIN {red.fnomin:g} N, reduced "
        f"at the model's load Fz = {red.fz:.6g} N (pure lateral slip, zero camber, nominal "
        "pressure, the file's scaling factors). It sets the force law, the relaxation length and "
        "the pneumatic trail; every other parameter keeps its value."
    )
    rows = []
    for label, attr, unit in QUANTITIES:
        v = getattr(red, attr)
        u = "–" if unit == "-" else unit
        rows.append([label, "not given (model value kept)" if v is None else f"{v:.6g}", u])
    sec.tables.append(Table("Reduced values", ["quantity", "value", "unit"], rows))
    given = {ps.resolve(k)[0].name for k in request.get("parameters") or {}}
    params = {k: v for k, v in tyre_parameters(model.name, ps, red).items() if k not in given}
    sec.tables.append(
        Table(
            "Model parameters set",
            ["parameter", "value"],
            [[k, f"{v:.8g}"] for k, v in params.items()],
        )
    )
    sec.warnings.extend(red.warnings)
    sec.bullets.extend(
        f"Not represented: {u['name']} = {u['value']:.4g} {u['unit']} ({u['reason']})"
        for u in red.unrepresented
    )
    sec.figures.append(
        Figure("Lateral force: the file's MF and the reduced law", lambda: tyre_figure(tir, red))
    )
    return sec
