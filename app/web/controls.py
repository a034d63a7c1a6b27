"""Run controls of the form (speed grid, excitations, optimizer goals, seed), read from the
request schemas of the service's OpenAPI document: each number with the constraints and the unit
(``x-unit``) the API publishes.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass, field
from typing import Any

from app.service.schemas import X_UNIT

from .fields import ChoiceField, NumberField

__all__ = ["RunControls", "build_run_controls", "request_schemas", "number_field"]


# --------------------------------------------------------------------------- OpenAPI
def _deref(doc: dict, s: Any) -> Any:
    while isinstance(s, dict) and "$ref" in s:
        ref = s["$ref"]
        if not ref.startswith("#/"):
            raise ValueError(f"unsupported $ref {ref!r}")
        node: Any = doc
        for part in ref[2:].split("/"):
            node = node[part]
        s = node
    return s


def request_schemas(doc: dict, path: str) -> dict[str, dict]:
    """Model name -> request body schema (resolved) of ``POST path``; {} if no such route."""
    op = doc.get("paths", {}).get(path, {}).get("post")
    if not op:
        return {}
    body = op["requestBody"]["content"]["application/json"]["schema"]
    body = _deref(doc, body)
    variants = body.get("oneOf") or body.get("anyOf") or [body]
    out = {}
    for v in variants:
        v = _deref(doc, v)
        const = v.get("properties", {}).get("model", {}).get("const")
        if const:
            out[const] = v
    return out


def _non_null(doc: dict, s: dict) -> dict:
    s = _deref(doc, s)
    for key in ("anyOf", "oneOf"):
        if key in s:
            opts = [_deref(doc, o) for o in s[key] if _deref(doc, o).get("type") != "null"]
            if len(opts) == 1:
                merged = {k: v for k, v in s.items() if k != key}
                return {**opts[0], **merged}
    return s


def _first_sentence(desc: str) -> str:
    d = (desc or "").strip()
    d = re.split(r"\.\s|\s\(|\.$|:\s|;\s", d, maxsplit=1)[0]
    return d.strip()


def number_field(
    doc: dict,
    prop: dict,
    *,
    id: str,
    name: str,
    data_field: str,
    label: str | None = None,
    unit: str | None = None,
    required: bool = True,
) -> NumberField:
    """A NumberField from a JSON-schema number/integer property (the API's constraints)."""
    s = _non_null(doc, prop)
    desc = str(s.get("description", ""))
    lo, hi = s.get("minimum"), s.get("maximum")
    xlo, xhi = s.get("exclusiveMinimum"), s.get("exclusiveMaximum")
    return NumberField(
        id=id,
        name=name,
        data_field=data_field,
        label=label or _first_sentence(desc),
        unit=str(s.get(X_UNIT, "")) if unit is None else unit,
        default=s.get("default"),
        min=xlo if xlo is not None else lo,
        max=xhi if xhi is not None else hi,
        exclusive_min=xlo is not None,
        exclusive_max=xhi is not None,
        integer=s.get("type") == "integer",
        required=required,
        description=desc,
    )


@dataclass
class RunControls:
    """The form's run controls (what to run and how), with the API's constraints."""

    speeds: list[NumberField]  # lo, hi, step of the sweep/analysis grid
    operating_lo_exclusive: bool  # recommendation: lo > 0
    excitations: NumberField  # one excitation's constraints; the input takes a list
    excitations_default: list[float]
    excitations_max: int
    goals: list[NumberField | ChoiceField]
    seed: NumberField | None
    mu_cases_max: int
    kinds: dict[str, bool]
    robust: list[NumberField] = field(default_factory=list)  # mu_range lo, hi; audit_samples


def _excitation_item(doc: dict, sweep: dict) -> tuple[NumberField, list[float], int]:
    prop = _non_null(doc, sweep["properties"]["excitations_deg"])
    item = _deref(doc, prop.get("items", {}))
    f = number_field(
        doc,
        {**item, "description": prop.get("description", ""), X_UNIT: prop.get(X_UNIT, "")},
        id="excitations",
        name="excitations_deg",
        data_field="excitations_deg",
        label="Initial kingpin excitations",
    )
    return f, list(prop.get("default") or []), int(prop.get("maxItems") or 1)


#: Grid step of the form's quick sweep and stability report (km/h): the operating range comes
#: from the API's default (the recommendation's speeds_kmh), the step is the form's own.
FORM_STEP_KMH = 5.0


def _operating_defaults(doc: dict, rec: dict | None) -> dict[str, float]:
    """lo/hi defaults of the recommendation's operating range (the API's one default)."""
    if not rec:
        return {}
    op = _deref(doc, rec["properties"]["speeds_kmh"])
    props = op.get("properties", {})
    return {
        k: _deref(doc, props[k])["default"] for k in ("lo", "hi") if "default" in props.get(k, {})
    }


def _speed_fields(doc: dict, variant: dict, defaults: dict[str, float]) -> list[NumberField]:
    prop = variant["properties"]["speeds_kmh"]
    opts = prop.get("oneOf") or prop.get("anyOf") or [prop]
    rng = None
    for o in opts:
        o = _deref(doc, o)
        if o.get("type") == "object" or "properties" in o:
            rng = o
    if rng is None:
        rng = _deref(doc, prop)
    labels = {"lo": "From", "hi": "To", "step": "Step"}
    defaults = {**defaults, "step": FORM_STEP_KMH}
    out = []
    for key in ("lo", "hi", "step"):
        if key not in rng.get("properties", {}):
            continue
        f = number_field(
            doc,
            rng["properties"][key],
            id=f"speed-{key}",
            name=key,
            data_field=f"speeds_kmh.{key}",
            label=labels[key],
        )
        f.default = defaults.get(key)
        out.append(f)
    return out


def _goal_fields(doc: dict, rec: dict) -> list[NumberField | ChoiceField]:
    s = _non_null(doc, rec["properties"].get("options", {}))
    out: list[NumberField | ChoiceField] = []
    for key, prop in s.get("properties", {}).items():
        prop = _non_null(doc, prop)
        if prop.get("type") in ("number", "integer"):
            out.append(
                number_field(doc, prop, id=f"goal-{key}", name=key, data_field=f"options.{key}")
            )
        elif prop.get("type") == "array":
            item = _deref(doc, prop.get("items", {}))
            enum = item.get("enum") or []
            n = int(prop.get("minItems") or len(enum))
            if enum and n == len(enum) == int(prop.get("maxItems") or n):
                default = list(prop.get("default") or enum)
                perms = [default] + [
                    list(p) for p in itertools.permutations(enum) if list(p) != default
                ]
                out.append(
                    ChoiceField(
                        id=f"goal-{key}",
                        name=key,
                        data_field=f"options.{key}",
                        label=_first_sentence(str(prop.get("description", ""))) or key,
                        options=[(",".join(p), " → ".join(p)) for p in perms],
                        default=",".join(default),
                        description=str(prop.get("description", "")),
                    )
                )
    return out


def _robust_fields(doc: dict, rec: dict) -> list[NumberField]:
    """Adhesion range (lo, hi: one range for every wheel) and audit samples of a robust
    recommendation, with the API's constraints; [] when the server has no robust fields."""
    props = rec["properties"]
    if "mu_range" not in props:
        return []
    prop = _deref(doc, props["mu_range"])
    pair = next(
        (
            _deref(doc, o)
            for o in prop.get("anyOf") or prop.get("oneOf") or [prop]
            if _deref(doc, _deref(doc, o).get("items", {})).get("type") == "number"
        ),
        None,
    )
    if pair is None:
        return []
    item = {**_deref(doc, pair["items"]), "description": prop.get("description", "")}
    out = [
        number_field(doc, item, id=f"robust-mu-{k}", name=k, data_field=f"mu_range.{i}", label=lab)
        for i, (k, lab) in enumerate((("lo", "Lowest adhesion μ"), ("hi", "Highest adhesion μ")))
    ]
    out[0].default, out[1].default = 0.4, 0.8
    if "audit_samples" in props:
        out.append(
            number_field(
                doc,
                props["audit_samples"],
                id="robust-audit",
                name="audit_samples",
                data_field="audit_samples",
                label="Audit samples",
            )
        )
    return out


def build_run_controls(doc: dict, model: str, kind_paths: dict[str, str]) -> RunControls:
    """The run controls of ``model`` from the request schemas of the kinds' POST routes
    (kind_paths: kind -> path; a kind the server does not offer has no controls)."""

    def schemas(kind: str) -> dict[str, dict]:
        return request_schemas(doc, kind_paths[kind]) if kind in kind_paths else {}

    sweeps, analyses, recs = schemas("sweep"), schemas("analysis"), schemas("recommendation")
    base = sweeps.get(model) or analyses.get(model) or {}
    speeds = _speed_fields(doc, base, _operating_defaults(doc, recs.get(model))) if base else []
    if sweeps.get(model):
        exc, exc_default, exc_max = _excitation_item(doc, sweeps[model])
    else:  # pragma: no cover - the sweep kind always exists
        exc, exc_default, exc_max = (
            NumberField("excitations", "excitations_deg", "excitations_deg", "Excitations"),
            [],
            0,
        )
    goals: list[NumberField | ChoiceField] = []
    seed = None
    op_lo_excl = False
    mu_max = 1
    robust: list[NumberField] = []
    rec = recs.get(model)
    if rec:
        goals = _goal_fields(doc, rec)
        if "seed" in rec["properties"]:
            seed = number_field(
                doc,
                rec["properties"]["seed"],
                id="seed",
                name="seed",
                data_field="seed",
                label="Sampling seed",
            )
        op = _deref(doc, rec["properties"]["speeds_kmh"])
        op_lo_excl = "exclusiveMinimum" in _deref(doc, op.get("properties", {}).get("lo", {}))
        mu_max = int(_non_null(doc, rec["properties"]["mu_cases"]).get("maxItems") or 1)
        robust = _robust_fields(doc, rec)
    return RunControls(
        speeds=speeds,
        operating_lo_exclusive=op_lo_excl,
        excitations=exc,
        excitations_default=exc_default,
        excitations_max=exc_max,
        goals=goals,
        seed=seed,
        mu_cases_max=mu_max,
        kinds={
            "sweep": bool(sweeps.get(model)),
            "analysis": bool(analyses.get(model)),
            "recommendation": bool(rec),
            "calibration": bool(schemas("calibration").get(model)),
        },
        robust=robust,
    )
