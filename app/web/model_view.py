"""View model of the models: built from the service's model catalogue (the body of
``GET /v1/models``), never from a list of its own. Parameters become :class:`NumberField` inputs
grouped as engineers group them; the adhesion parameters become the per-case adhesion block.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

from app.service.schemas import edge_unit

from .fields import NumberField, hint_num

__all__ = ["GROUPS", "ADHESION_GROUP", "Group", "Axle", "ModelView", "model_view"]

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
        unit=edge_unit(p.get("unit")),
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
    box = info.get("design_bounds", {})
    for dv in info.get("design_variables", []):
        p = by_si.get(dv)
        if p is None:
            continue
        dvs.append(p["name"])
        default_box = box.get(p["name"], [None, None])
        mk = [
            NumberField(
                id=_slug("b", name, p["name"], end),
                name=f"{p['name']}.{end}",
                data_field=f"bounds.{p['name']}",
                label="Lowest" if end == "lo" else "Highest",
                unit=edge_unit(p.get("unit")),
                default=None,
                min=p["min"],
                max=p["max"],
                required=False,
                placeholder=hint_num(default_box[k]) or "model's default",
                description=_label(p),
            )
            for k, end in enumerate(("lo", "hi"))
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
        units={p["name"]: edge_unit(p.get("unit")) for p in params},
    )
