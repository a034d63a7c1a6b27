"""Request bodies of the HTTP edge, *generated* from the models' :class:`dynamics.ParamSpec`
definitions (no second list of parameter names).

For each model a ``<Model>Parameters`` model has one field per parameter under its edge name and
unit (``caster_deg`` in degrees), bounds from the spec's range, the description with unit, range,
default and an example, and the unit as data (``x-unit``). A request is a union over the models,
discriminated by ``model``; validation is strict (no strings for numbers, no NaN/inf, no unknown
names) and every error names its field.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from functools import cache
from typing import Annotated, Any, Literal, Union

from pydantic import (
    BaseModel,
    Discriminator,
    Field,
    Tag,
    ValidationInfo,
    create_model,
    field_validator,
    model_validator,
)

from dynamics import Model, ParamSet, get_model, list_models
from dynamics.sweep import EXCITATION_MAX_DEG, MAX_CASES, SPEED_MAX_KMH  # bounds of run_sweep

from ...ranges import parse_range
from .common import DEG_UNIT, KMH_UNIT, STRICT, camel, edge_unit, unit_extra
from .tyre import apply_request_tyre, tyre_field

__all__ = [
    "MAX_CASES",
    "SPEED_MAX_KMH",
    "EXCITATION_MAX_DEG",
    "MAX_EXCITATIONS",
    "MIN_STEP_KMH",
    "SpeedRange",
    "parameters_model",
    "request_union",
    "common_fields",
    "speeds_field",
    "excitations_field",
    "speeds_of",
    "count_speeds",
    "cases_cap",
    "param_names",
    "mu_type",
    "resolve",
    "dump_request",
]

#: Finest speed grid step (km/h).
MIN_STEP_KMH = 1e-3
#: Excitations per request (the grid cap MAX_CASES bounds speeds × excitations).
MAX_EXCITATIONS = 32


def _num(x: float) -> str:
    return f"{x:g}"


# --------------------------------------------------------------------------- parameters
@cache
def parameters_model(model_name: str) -> type[BaseModel]:
    """``<Model>Parameters``: one optional field per ParamSpec, edge name and unit, bounds."""
    model = get_model(model_name)
    fields: dict[str, Any] = {}
    for s in model.params:
        unit = edge_unit(s.edge_unit or s.unit)
        lo, hi, d = s.to_edge(s.lo), s.to_edge(s.hi), s.to_edge(s.default)
        u = f" {unit}" if unit else ""
        desc = (
            f"{s.description[:1].upper()}{s.description[1:]} ({s.symbol or s.name}). "
            f"Range [{_num(lo)}, {_num(hi)}]{u}; default {_num(d)}{u} (group: {s.group})."
        )
        fields[s.edge_name] = (
            float,
            Field(
                default=d,
                ge=lo,
                le=hi,
                allow_inf_nan=False,
                strict=True,
                description=desc,
                examples=[d],
                title=s.edge_name,
                json_schema_extra=unit_extra(unit),
            ),
        )
    return create_model(
        f"{camel(model_name)}Parameters",
        __config__=STRICT,
        __doc__=(
            f"Parameter overrides of model {model_name}, edge names and units (angles in "
            f"degrees, e.g. caster_deg). Omitted parameters keep the preset's or the reference "
            f"value; unknown names are rejected."
        ),
        **fields,
    )


# --------------------------------------------------------------------------- grids
class SpeedRange(BaseModel):
    """Inclusive speed grid lo, lo+step, ..., <= hi (km/h), like the CLI's ``lo:hi:step``."""

    model_config = STRICT

    lo: float = Field(
        ge=0.0,
        le=SPEED_MAX_KMH,
        description=f"First speed, in [0, {SPEED_MAX_KMH:g}] km/h.",
        json_schema_extra=unit_extra(KMH_UNIT),
        examples=[5.0],
    )
    hi: float = Field(
        ge=0.0,
        le=SPEED_MAX_KMH,
        description=f"Last speed (inclusive, >= lo), in [0, {SPEED_MAX_KMH:g}] km/h.",
        json_schema_extra=unit_extra(KMH_UNIT),
        examples=[100.0],
    )
    step: float = Field(
        ge=MIN_STEP_KMH,
        le=SPEED_MAX_KMH,
        description=f"Grid step, in [{MIN_STEP_KMH:g}, {SPEED_MAX_KMH:g}] km/h.",
        json_schema_extra=unit_extra(KMH_UNIT),
        examples=[0.5],
    )

    @model_validator(mode="after")
    def _check(self) -> SpeedRange:
        if self.hi < self.lo:
            raise ValueError(f"hi ({self.hi:g} km/h) is below lo ({self.lo:g} km/h)")
        n = self.count()
        if n > MAX_CASES:
            raise ValueError(f"{n} speeds exceed the cap of {MAX_CASES} points per request")
        return self

    def count(self) -> int:
        n = (self.hi - self.lo) / self.step + 1e-9
        if not math.isfinite(n) or n > 10 * MAX_CASES:
            return 10 * MAX_CASES
        return max(0, int(math.floor(n))) + 1

    def values(self) -> list[float]:
        return parse_range(f"{self.lo!r}:{self.hi!r}:{self.step!r}", "speeds_kmh")


Speed = Annotated[float, Field(ge=0.0, le=SPEED_MAX_KMH, strict=True, allow_inf_nan=False)]
Excitation = Annotated[
    float, Field(gt=0.0, le=EXCITATION_MAX_DEG, strict=True, allow_inf_nan=False)
]


def _speeds_tag(v: Any) -> str | None:
    if isinstance(v, Mapping) or isinstance(v, SpeedRange):
        return "range"
    if isinstance(v, (list, tuple)):
        return "list"
    return None


SpeedsSpec = Annotated[
    Union[  # noqa: UP007  (tagged union with a callable discriminator)
        Annotated[list[Speed], Tag("list"), Field(min_length=1, max_length=MAX_CASES)],
        Annotated[SpeedRange, Tag("range")],
    ],
    Discriminator(
        _speeds_tag,
        custom_error_type="speeds_type",
        custom_error_message="give a list of speeds (km/h) or {lo, hi, step}",
    ),
]


def speeds_of(spec: list[float] | SpeedRange) -> list[float]:
    """The speed list (km/h) of a request's ``speeds_kmh``."""
    return spec.values() if isinstance(spec, SpeedRange) else [float(v) for v in spec]


def count_speeds(spec: Any) -> int:
    """Number of speeds of a request's ``speeds_kmh`` (without building a grid)."""
    return spec.count() if isinstance(spec, SpeedRange) else len(spec)


def speeds_field(what: str = "the sweep") -> tuple[Any, Any]:
    return (
        SpeedsSpec,
        Field(
            description=(
                f"Forward speeds of {what}, each in [0, {SPEED_MAX_KMH:g}] km/h: a list, or an "
                "inclusive grid {lo, hi, step} (5 to 100 step 0.5: 191 speeds). At most "
                f"{MAX_CASES} speeds, and at most {MAX_CASES} cases (speeds × excitations) per "
                "request."
            ),
            examples=[[20.0, 40.0, 60.0], {"lo": 5.0, "hi": 100.0, "step": 0.5}],
            json_schema_extra=unit_extra(KMH_UNIT),
        ),
    )


def excitations_field() -> tuple[Any, Any]:
    return (
        Annotated[list[Excitation], Field(min_length=1, max_length=MAX_EXCITATIONS)],
        Field(
            default=[2.0, 10.0],
            description=(
                "Initial kingpin excitations, one run per speed and excitation, each in "
                f"(0, {EXCITATION_MAX_DEG:g}] deg; at most {MAX_EXCITATIONS} values (the papers' "
                "protocol: 2 and 10 deg)."
            ),
            examples=[[2.0, 10.0]],
            json_schema_extra=unit_extra(DEG_UNIT),
        ),
    )


def _cases_cap(cls, v: Any, info: ValidationInfo) -> Any:
    """speeds × excitations <= MAX_CASES (the error names speeds_kmh)."""
    exc = info.data.get("excitations_deg")
    n_s = count_speeds(v)
    n_e = len(exc) if exc is not None else 1
    if n_s * n_e > MAX_CASES:
        raise ValueError(
            f"{n_s} speeds × {n_e} excitations = {n_s * n_e} cases exceed the cap of "
            f"{MAX_CASES} cases per request"
        )
    return v


#: field_validator for request models with speeds_kmh and excitations_deg.
cases_cap = field_validator("speeds_kmh")(_cases_cap)


def param_names(model: Model, **extra: str) -> dict[str, str]:
    """Edge name -> description with unit of every non-adhesion parameter, then ``extra``
    (e.g. ``mu="road adhesion μ"``): the choices of a parameter-name field."""
    out = {}
    for s in model.params:
        if s.name not in model.adhesion_params:
            unit = edge_unit(s.edge_unit or s.unit) or "dimensionless"
            out[s.edge_name] = f"{s.description} ({unit})"
    return {**out, **extra}


# --------------------------------------------------------------------------- adhesion
def _adhesion(model: Model) -> tuple[list[str], float, float, str]:
    specs = {s.name: s for s in model.params}
    ad = [specs[n] for n in model.adhesion_params]
    lo = max(s.lo for s in ad)
    hi = min(s.hi for s in ad)
    names = ", ".join(f"{s.name} ({s.description.split(',')[-1].strip()})" for s in ad)
    return [s.name for s in ad], lo, hi, names


def mu_type(model: Model) -> tuple[Any, str]:
    names, lo, hi, listing = _adhesion(model)
    Mu = Annotated[float, Field(ge=lo, le=hi, strict=True, allow_inf_nan=False)]

    def tag(v: Any) -> str | None:
        if isinstance(v, bool):
            return None
        if isinstance(v, (int, float)):
            return "value"
        if isinstance(v, (list, tuple)):
            return "per_wheel"
        return None

    t = Annotated[
        Union[  # noqa: UP007
            Annotated[Mu, Tag("value")],
            Annotated[
                list[Mu], Tag("per_wheel"), Field(min_length=len(names), max_length=len(names))
            ],
        ],
        Discriminator(
            tag,
            custom_error_type="mu_type",
            custom_error_message=f"give one number or a list of {len(names)} numbers",
        ),
    ]
    desc = (
        f"Road adhesion coefficient μ (dimensionless, range [{_num(lo)}, {_num(hi)}]): one "
        f"value for all wheels, or one per adhesion parameter in the order {listing}. "
        "Overrides those parameters."
    )
    return t, desc


# --------------------------------------------------------------------------- requests
def common_fields(model: Model, with_mu: bool = True) -> dict[str, Any]:
    """model, preset, parameters (and mu) fields of a request variant for ``model``."""
    params = parameters_model(model.name)
    presets = sorted(model.presets)
    fields: dict[str, Any] = {
        "model": (
            Literal[model.name],  # type: ignore[valid-type]
            Field(
                description=f"Model name (see GET /v1/models): {model.title}.",
                examples=[model.name],
            ),
        ),
        "preset": (
            Literal[tuple(presets)] | None if presets else None,  # type: ignore[misc]
            Field(
                default=None,
                description=(
                    "Named parameter set of the model applied before the overrides, or null for "
                    f"the reference values. One of: {', '.join(presets) or 'none'}."
                ),
                examples=[presets[0]] if presets else [None],
            ),
        ),
        "parameters": (
            params,
            Field(
                default_factory=params,
                description=(
                    "Parameter overrides by edge name in edge units (angles in degrees), e.g. "
                    '{"caster_deg": 3.0}; see GET /v1/models for names, units and ranges.'
                ),
                examples=[{"caster_deg": 3.0}] if "caster_deg" in params.model_fields else [{}],
            ),
        ),
        "tyre": tyre_field(),
    }
    if with_mu:
        t, desc = mu_type(model)
        fields["mu"] = (
            t | None,
            Field(
                default=None,
                description=desc + " Null: use the parameters' adhesion values.",
                examples=[0.8, [0.8] * len(model.adhesion_params)],
            ),
        )
    return fields


def request_union(
    kind: str,
    fields: Callable[[Model], dict[str, Any]],
    doc: str,
    validators: dict[str, Any] | None = None,
    with_mu: bool = True,
) -> Any:
    """Union over all models of ``<Model><Kind>Request`` variants, discriminated by ``model``.

    fields(model) -> extra fields (pydantic create_model form) after the common ones.
    """
    variants = []
    for name in list_models():
        model = get_model(name)
        f = {**common_fields(model, with_mu), **fields(model)}
        variants.append(
            create_model(
                f"{camel(name)}{camel(kind)}Request",
                __config__=STRICT,
                __doc__=f"{doc} (model {name}: {model.title}).",
                __validators__=dict(validators or {}),
                **f,
            )
        )
    if len(variants) == 1:
        return variants[0]
    return Annotated[Union[tuple(variants)], Field(discriminator="model")]  # noqa: UP007


def resolve(req: Any) -> tuple[Model, ParamSet, float | list[float] | None]:
    """(model, parameter set, mu) of a validated request; raises ParameterError."""
    model = get_model(req.model)
    overrides = req.parameters.model_dump(exclude_unset=True)
    ps = apply_request_tyre(
        model, model.param_set(overrides, preset=req.preset), getattr(req, "tyre", None), overrides
    )
    mu = getattr(req, "mu", None)
    if mu is not None:
        model.with_adhesion(ps, mu)  # validates now; the numerics apply it themselves
    return model, ps, mu


def dump_request(req: BaseModel) -> dict:
    """JSON form of a validated request; parameters keep only what was given."""
    d = req.model_dump(mode="json")
    if d.get("tyre", 0) is None:
        del d["tyre"]
    if "parameters" in d:
        d["parameters"] = req.parameters.model_dump(mode="json", exclude_unset=True)
    return d
