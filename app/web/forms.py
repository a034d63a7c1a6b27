"""View model of the form: built from the service's model catalogue (the body of
``GET /v1/models``) and its OpenAPI document (request schemas), never from a list of its own.

Every numeric field becomes a :class:`NumberField` with the constraints the API enforces (min,
max, exclusive bounds, integer), its unit and default; the page renders them with Jinja2 and the
browser script validates against the same attributes before anything is sent.
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass, field
from typing import Any

__all__ = ["NumberField", "ModelView", "build_page", "GROUPS", "num", "hint_num"]

#: How engineers group parameters, in form order: ParameterInfo.group -> heading. Groups the
#: catalogue names but this table does not are appended in catalogue order, titled as named.
GROUPS: dict[str, str] = {
    "inertia": "Masses and inertias",
    "stiffness": "Stiffnesses",
    "damping": "Damping",
    "tyre": "Tyre",
    "friction": "Kingpin friction",
    "geometry": "Geometry",
    "adhesion": "Road adhesion",
}
ADHESION_GROUP = "adhesion"


def num(x: float | int | None) -> str:
    """Exact, round-tripping text of a number for an input value or data attribute."""
    if x is None:
        return ""
    if isinstance(x, bool):
        return str(int(x))
    if isinstance(x, int):
        return str(x)
    if math.isfinite(x) and x == int(x) and abs(x) < 1e15:
        return str(int(x))
    return repr(float(x))


def hint_num(x: float | int | None) -> str:
    """Short text of a number for people (6 significant digits)."""
    if x is None:
        return ""
    if isinstance(x, int) and not isinstance(x, bool):
        return str(x)
    return f"{float(x):.6g}"


def unit_text(unit: str | None) -> str:
    """'' for dimensionless ('-'), else the unit."""
    return "" if unit in (None, "", "-") else str(unit)


@dataclass
class NumberField:
    """One numeric input with the API's constraints (edge unit)."""

    id: str
    name: str
    data_field: str  # the API's dotted field name (FieldError.field), e.g. parameters.caster_deg
    label: str
    unit: str = ""
    default: float | int | None = None
    min: float | None = None
    max: float | None = None
    exclusive_min: bool = False
    exclusive_max: bool = False
    integer: bool = False
    required: bool = True
    code: str = ""
    description: str = ""
    placeholder: str = ""

    @property
    def value(self) -> str:
        return num(self.default)

    @property
    def inputmode(self) -> str:
        """Phone keyboards: 'decimal' has no minus sign, so only for non-negative fields."""
        return "decimal" if self.min is not None and self.min >= 0 else "text"

    @property
    def hint(self) -> str:
        u = f" {self.unit}" if self.unit else ""
        parts = []
        h = (lambda x: str(int(x))) if self.integer else hint_num
        if self.default is not None:
            parts.append(f"default {h(self.default)}{u}")
        lo = h(self.min) if self.min is not None else "−∞"
        hi = h(self.max) if self.max is not None else "∞"
        if self.min is not None or self.max is not None:
            left = "(" if self.exclusive_min or self.min is None else "["
            right = ")" if self.exclusive_max or self.max is None else "]"
            parts.append(f"range {left}{lo}, {hi}{right}{u}")
        if self.integer:
            parts.append("whole number")
        if not self.required:
            parts.append("optional")
        text = " · ".join(parts)
        return text[:1].upper() + text[1:]

    def attrs(self) -> dict[str, str]:
        """data-* attributes the browser validates with."""
        a = {"data-field": self.data_field, "data-unit": self.unit, "data-label": self.label}
        if self.min is not None:
            a["data-min"] = num(self.min)
        if self.max is not None:
            a["data-max"] = num(self.max)
        if self.exclusive_min:
            a["data-exclusive-min"] = "1"
        if self.exclusive_max:
            a["data-exclusive-max"] = "1"
        if self.integer:
            a["data-integer"] = "1"
        if self.required:
            a["data-required"] = "1"
        if self.default is not None:
            a["data-default"] = num(self.default)
        return a


@dataclass
class Group:
    key: str
    label: str
    fields: list[NumberField]


@dataclass
class Axle:
    name: str
    label: str
    wheels: list[str]
    adhesion: list[str]  # adhesion parameter names of its wheels, in adhesion order


@dataclass
class ModelView:
    name: str
    title: str
    description: str
    presets: list[str]
    preset_values: dict[str, dict[str, float]]
    groups: list[Group]
    adhesion: list[NumberField]
    adhesion_lo: float
    adhesion_hi: float
    adhesion_default: float
    axles: list[Axle]
    per_axle: bool
    bounds: list[tuple[NumberField, NumberField]]
    wheels: list[str]
    design_variables: list[str]  # edge names
    units: dict[str, str] = field(default_factory=dict)  # edge name -> unit text

    def case_fields(self) -> dict[str, list[NumberField]]:
        """Inputs of one adhesion case per mode (ids and fields hold ``__I__``, the case index,
        which the browser replaces): one μ, one per axle, one per adhesion parameter."""
        lo, hi, d = self.adhesion_lo, self.adhesion_hi, self.adhesion_default
        base = f"mu-{_slug(self.name)}-__I__"

        def mk(suffix: str, label: str, data_field: str, default: float, code: str = ""):
            return NumberField(
                id=f"{base}-{suffix}",
                name=f"mu-{suffix}",
                data_field=data_field,
                label=label,
                unit="",
                default=default,
                min=lo,
                max=hi,
                code=code,
            )

        out = {"uniform": [mk("all", "μ, every wheel", "mu_cases.__I__", d)]}
        if self.per_axle:
            out["axle"] = [
                mk(a.name, f"μ, {a.label} ({', '.join(a.adhesion)})", "mu_cases.__I__", d)
                for a in self.axles
            ]
        out["wheel"] = [
            mk(f.name, f.label, f"mu_cases.__I__.{j}", f.default or d, f.name)
            for j, f in enumerate(self.adhesion)
        ]
        return out

    def script_data(self) -> dict[str, Any]:
        """What the browser script needs beyond the rendered fields (plot labels, mapping)."""
        return {
            "name": self.name,
            "title": self.title,
            "wheels": self.wheels,
            "axles": {a.name: a.wheels for a in self.axles},
            "axle_adhesion": {a.name: a.adhesion for a in self.axles},
            "adhesion_params": [f.name for f in self.adhesion],
            "per_axle": self.per_axle,
            "design_variables": self.design_variables,
            "units": self.units,
            "presets": self.preset_values,
        }


def _label(p: dict) -> str:
    d = str(p.get("description") or p["name"]).strip()
    d = re.sub(r"\s*\(design variable\)\s*$", "", d)
    text = d[:1].upper() + d[1:]
    sym = str(p.get("symbol") or "")
    if sym and sym != p["name"] and sym not in text:
        text = f"{text} {sym}"
    return text


def _slug(*parts: str) -> str:
    return "-".join(re.sub(r"[^0-9A-Za-z_]+", "_", p) for p in parts)


def _param_field(model: str, p: dict) -> NumberField:
    return NumberField(
        id=_slug("p", model, p["name"]),
        name=p["name"],
        data_field=f"parameters.{p['name']}",
        label=_label(p),
        unit=unit_text(p.get("unit")),
        default=p.get("default"),
        min=p.get("min"),
        max=p.get("max"),
        code=p["name"],
        description=str(p.get("description") or ""),
    )


def _axle_label(name: str) -> str:
    m = re.fullmatch(r"axle[_-]?(\d+)", name)
    return f"Axle {m.group(1)}" if m else name.replace("_", " ").capitalize()


def model_view(info: dict) -> ModelView:
    name = info["name"]
    params = info["parameters"]
    by_si = {p.get("si_name", p["name"]): p for p in params}
    order = list(GROUPS)
    for p in params:
        if p["group"] not in order:
            order.append(p["group"])
    groups = []
    for key in order:
        if key == ADHESION_GROUP:
            continue
        fs = [_param_field(name, p) for p in params if p["group"] == key]
        if fs:
            groups.append(Group(key, GROUPS.get(key, key.replace("_", " ").capitalize()), fs))
    adhesion_specs = [by_si[a] for a in info.get("adhesion_params", []) if a in by_si]
    # adhesion parameters outside the adhesion group still belong to the adhesion block
    ad_names = {p["name"] for p in adhesion_specs}
    for g in groups:
        g.fields = [f for f in g.fields if f.name not in ad_names]
    groups = [g for g in groups if g.fields]
    adhesion = [_param_field(name, p) for p in adhesion_specs]
    lo = max((p["min"] for p in adhesion_specs), default=0.0)
    hi = min((p["max"] for p in adhesion_specs), default=0.0)
    default = adhesion_specs[0]["default"] if adhesion_specs else 0.0
    wheels = list(info.get("wheels", []))
    ad = [p["name"] for p in adhesion_specs]
    per_wheel = len(ad) == len(wheels)
    axles = []
    for axle, ws in info.get("axles", {}).items():
        idx = [wheels.index(w) for w in ws if w in wheels]
        axles.append(
            Axle(axle, _axle_label(axle), list(ws), [ad[i] for i in idx] if per_wheel else [])
        )
    per_axle = per_wheel and 1 < len(axles) < len(ad)
    bounds = []
    dvs = []
    for dv in info.get("design_variables", []):
        p = by_si.get(dv)
        if p is None:
            continue
        dvs.append(p["name"])
        mk = [
            NumberField(
                id=_slug("b", name, p["name"], end),
                name=f"{p['name']}.{end}",
                data_field=f"bounds.{p['name']}",
                label="Lowest" if end == "lo" else "Highest",
                unit=unit_text(p.get("unit")),
                default=None,
                min=p["min"],
                max=p["max"],
                required=False,
                placeholder="default box",
                description=_label(p),
            )
            for end in ("lo", "hi")
        ]
        bounds.append((mk[0], mk[1]))
    return ModelView(
        name=name,
        title=info.get("title", name),
        description=info.get("description", ""),
        presets=sorted(info.get("presets", {})),
        preset_values=dict(info.get("presets", {})),
        groups=groups,
        adhesion=adhesion,
        adhesion_lo=lo,
        adhesion_hi=hi,
        adhesion_default=default,
        axles=axles,
        per_axle=per_axle,
        bounds=bounds,
        wheels=wheels,
        design_variables=dvs,
        units={p["name"]: unit_text(p.get("unit")) for p in params},
    )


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


_UNIT = re.compile(r"Unit:\s*([^.,;]+?)(?:[.,;]|\s+in\s|\s+each|$)")


def _unit_of(desc: str) -> str:
    m = _UNIT.search(desc or "")
    if not m:
        return ""
    u = m.group(1).strip()
    return "" if u in ("dimensionless", "-") else u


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
        unit=_unit_of(desc) if unit is None else unit,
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
class ChoiceField:
    id: str
    name: str
    data_field: str
    label: str
    options: list[tuple[str, str]]  # (value, text)
    default: str
    description: str = ""


@dataclass
class Settings:
    """Run settings of the form, with the API's constraints."""

    speeds: list[NumberField]  # lo, hi, step of the sweep/analysis grid
    operating_lo_exclusive: bool  # recommendation: lo > 0
    excitations: NumberField  # one excitation's constraints; the input takes a list
    excitations_default: list[float]
    excitations_max: int
    goals: list[NumberField | ChoiceField]
    seed: NumberField | None
    mu_cases_max: int
    kinds: dict[str, bool]


def _excitation_item(doc: dict, sweep: dict) -> tuple[NumberField, list[float], int]:
    prop = _non_null(doc, sweep["properties"]["excitations_deg"])
    item = _deref(doc, prop.get("items", {}))
    f = number_field(
        doc,
        {**item, "description": prop.get("description", "")},
        id="excitations",
        name="excitations_deg",
        data_field="excitations_deg",
        label="Initial kingpin excitations",
        unit="deg",
    )
    return f, list(prop.get("default") or []), int(prop.get("maxItems") or 1)


def _speed_fields(doc: dict, variant: dict) -> list[NumberField]:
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
    defaults = {"lo": 10.0, "hi": 100.0, "step": 5.0}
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
            unit="km/h",
        )
        f.default = defaults[key]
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


def build_settings(doc: dict, model: str) -> Settings:
    sweeps = request_schemas(doc, "/v1/sweeps")
    analyses = request_schemas(doc, "/v1/analyses")
    recs = request_schemas(doc, "/v1/recommendations")
    base = sweeps.get(model) or analyses.get(model) or {}
    speeds = _speed_fields(doc, base) if base else []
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
                unit="",
            )
        op = _deref(doc, rec["properties"]["speeds_kmh"])
        op_lo_excl = "exclusiveMinimum" in _deref(doc, op.get("properties", {}).get("lo", {}))
        mu_max = int(_non_null(doc, rec["properties"]["mu_cases"]).get("maxItems") or 1)
    return Settings(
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
        },
    )


def build_page(catalogue: dict, doc: dict, selected: str | None = None) -> dict[str, Any]:
    """Template context: the models (from GET /v1/models) and run settings (from OpenAPI)."""
    models = [model_view(m) for m in catalogue["models"]]
    names = [m.name for m in models]
    if selected not in names:
        selected = names[0] if names else None
    # run settings do not depend on the model in the schema: those of the selected model
    settings = build_settings(doc, selected) if selected else None
    return {
        "models": models,
        "selected": selected,
        "settings": settings,
        "limits": catalogue.get("limits", {}),
    }
