"""Pydantic models of the HTTP edge.

Request bodies are *generated* from the models' :class:`dynamics.ParamSpec` definitions (no
second list of parameter names): for each model a ``<Model>Parameters`` model with one field per
parameter under its edge name and unit (``caster_deg`` in degrees), bounds from the spec's range,
the description with unit, range, default and an example. A request is a union over the models,
discriminated by ``model``; validation is strict (no strings for numbers, no NaN/inf, no unknown
names) and every error names its field.

Result models are derived from the result dataclasses of the numerics (``SweepReport``); the
models here are the service's own envelopes: jobs, events, errors, the model catalogue.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from datetime import datetime
from functools import cache
from typing import Annotated, Any, Literal, Union

from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    TypeAdapter,
    ValidationInfo,
    create_model,
    field_validator,
    model_validator,
)

from dynamics import Model, ParamSet, get_model, list_models
from dynamics.sweep import EXCITATION_MAX_DEG, MAX_CASES, SPEED_MAX_KMH  # bounds of run_sweep

from ..ranges import parse_range
from .jobs import JOB_STATES

__all__ = [
    "MAX_CASES",
    "SPEED_MAX_KMH",
    "EXCITATION_MAX_DEG",
    "MAX_EXCITATIONS",
    "SpeedRange",
    "parameters_model",
    "request_union",
    "common_fields",
    "speeds_field",
    "excitations_field",
    "speeds_of",
    "count_speeds",
    "cases_cap",
    "mu_type",
    "OUT",
    "resolve",
    "dump_request",
    "ErrorResponse",
    "FieldError",
    "ValidationErrorResponse",
    "JobError",
    "JobLinks",
    "JobStatus",
    "JobPage",
    "JobEvent",
    "ParameterInfo",
    "ModelInfo",
    "ModelList",
    "Limits",
    "ExecutorInfo",
    "SyncInfo",
    "Health",
    "camel",
]

#: Finest speed grid step (km/h).
MIN_STEP_KMH = 1e-3
#: Excitations per request (the grid cap MAX_CASES bounds speeds × excitations).
MAX_EXCITATIONS = 32

STRICT = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)
OUT = ConfigDict(extra="forbid")


def camel(name: str) -> str:
    """``dual_axle_9dof`` -> ``DualAxle9dof`` (schema component names)."""
    return "".join(p[:1].upper() + p[1:] for p in re.split(r"[^0-9A-Za-z]+", name) if p)


def _num(x: float) -> str:
    return f"{x:g}"


def _unit_txt(unit: str) -> str:
    return "" if unit in ("-", "") else f" {unit}"


# --------------------------------------------------------------------------- parameters
@cache
def parameters_model(model_name: str) -> type[BaseModel]:
    """``<Model>Parameters``: one optional field per ParamSpec, edge name and unit, bounds."""
    model = get_model(model_name)
    fields: dict[str, Any] = {}
    for s in model.params:
        unit = s.edge_unit or s.unit
        lo, hi, d = s.to_edge(s.lo), s.to_edge(s.hi), s.to_edge(s.default)
        u = _unit_txt(unit)
        unit_name = "dimensionless" if unit in ("-", "") else unit
        desc = (
            f"{s.description[:1].upper()}{s.description[1:]} ({s.symbol or s.name}). "
            f"Unit: {unit_name}. Range [{_num(lo)}, {_num(hi)}]{u}; default {_num(d)}{u} "
            f"(group: {s.group}). Example: {_num(d)}."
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
        description=(f"First speed. Unit: km/h. Range [0, {SPEED_MAX_KMH:g}] km/h. Example: 5."),
        examples=[5.0],
    )
    hi: float = Field(
        ge=0.0,
        le=SPEED_MAX_KMH,
        description=(
            f"Last speed (inclusive, >= lo). Unit: km/h. Range [0, {SPEED_MAX_KMH:g}] km/h. "
            "Example: 100."
        ),
        examples=[100.0],
    )
    step: float = Field(
        ge=MIN_STEP_KMH,
        le=SPEED_MAX_KMH,
        description=(
            f"Grid step. Unit: km/h. Range [{MIN_STEP_KMH:g}, {SPEED_MAX_KMH:g}] km/h. "
            "Example: 0.5."
        ),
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
                f"Forward speeds of {what}. Unit: km/h, each in [0, {SPEED_MAX_KMH:g}] km/h. "
                "Either a list, e.g. [20, 40, 60], or an inclusive grid {lo, hi, step}, e.g. "
                f'{{"lo": 5, "hi": 100, "step": 0.5}} (191 speeds). At most {MAX_CASES} speeds, '
                f"and at most {MAX_CASES} cases (speeds × excitations) per request."
            ),
            examples=[[20.0, 40.0, 60.0], {"lo": 5.0, "hi": 100.0, "step": 0.5}],
        ),
    )


def excitations_field() -> tuple[Any, Any]:
    return (
        Annotated[list[Excitation], Field(min_length=1, max_length=MAX_EXCITATIONS)],
        Field(
            default=[2.0, 10.0],
            description=(
                "Initial kingpin excitations, one run per speed and excitation. Unit: deg, each in "
                f"(0, {EXCITATION_MAX_DEG:g}] deg; at most {MAX_EXCITATIONS} values. "
                "Example: [2, 10] (the papers' protocol)."
            ),
            examples=[[2.0, 10.0]],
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
    ex = ", ".join("0.8" for _ in names)
    desc = (
        f"Road adhesion coefficient μ (dimensionless, range [{_num(lo)}, {_num(hi)}]): one "
        f"value for all wheels, or one per adhesion parameter in the order {listing}. "
        f"Overrides those parameters. Example: 0.8 or [{ex}]."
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
                description=(
                    f"Model name (see GET /v1/models). Example: {model.name!r}: {model.title}."
                ),
                examples=[model.name],
            ),
        ),
        "preset": (
            Literal[tuple(presets)] | None if presets else None,  # type: ignore[misc]
            Field(
                default=None,
                description=(
                    "Named parameter set of the model applied before the overrides, or null for "
                    f"the reference values. One of: {', '.join(presets) or 'none'}. "
                    f"Example: {presets[0] if presets else None!r}."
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
    }
    if with_mu:
        t, desc = mu_type(model)
        fields["mu"] = (
            t | None,
            Field(
                default=None,
                description=desc + " Null: use the parameters' adhesion values.",
                examples=[0.8],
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
    ps = model.param_set(overrides, preset=req.preset)
    mu = getattr(req, "mu", None)
    if mu is not None:
        model.with_adhesion(ps, mu)  # validates now; the numerics apply it themselves
    return model, ps, mu


def dump_request(req: BaseModel) -> dict:
    """JSON form of a validated request; parameters keep only what was given."""
    d = req.model_dump(mode="json")
    if "parameters" in d:
        d["parameters"] = req.parameters.model_dump(mode="json", exclude_unset=True)
    return d


# --------------------------------------------------------------------------- errors
class ErrorResponse(BaseModel):
    """An error that concerns the whole request (unknown job, wrong state, busy)."""

    model_config = OUT
    detail: str = Field(
        description="What went wrong, for people. Example: 'job 3f2a... not found'.",
        examples=["job 3f2a9c0e1b2d4c5f8a6b7c8d9e0f1a2b not found"],
    )


class FieldError(BaseModel):
    """One validation problem, naming its field."""

    model_config = OUT
    loc: list[str | int] = Field(
        description=(
            "Path of the offending field from the request root, e.g. "
            '["body", "parameters", "caster_deg"].'
        ),
        examples=[["body", "parameters", "caster_deg"]],
    )
    field: str = Field(
        description=(
            "Dotted name of the offending field within the body or query, e.g. "
            "'parameters.caster_deg', 'mu', 'speeds_kmh'."
        ),
        examples=["parameters.caster_deg"],
    )
    msg: str = Field(
        description="Why it was rejected, with units. Example: 'Input should be "
        "less than or equal to 10'.",
        examples=["Input should be a finite number"],
    )
    type: str = Field(
        description="Machine-readable error type, e.g. 'less_than_equal', "
        "'extra_forbidden', 'finite_number', 'parameter'.",
        examples=["extra_forbidden"],
    )


class ValidationErrorResponse(BaseModel):
    """HTTP 422: the request is malformed or out of range; every entry names its field."""

    model_config = OUT
    detail: list[FieldError] = Field(
        description="The problems found, one per field. Example: "
        "[{loc: [body, mu], field: mu, msg: ..., type: ...}]."
    )


# --------------------------------------------------------------------------- jobs
JobStateLit = Literal[JOB_STATES]  # type: ignore[valid-type]  # the one list, in jobs.py


class JobError(BaseModel):
    """Why a job did not produce a result."""

    model_config = OUT
    type: str = Field(
        description=(
            "Error class: a numerics error (e.g. 'ParameterError', 'CompileError'), 'WorkerDied', "
            "'Cancelled', 'Interrupted', 'InvalidResult'. Example: 'Interrupted'."
        ),
        examples=["Interrupted"],
    )
    reason: str = Field(
        description="The reason, for people. Example: 'the server stopped while "
        "the job was running'.",
        examples=["cancelled by request"],
    )


class JobLinks(BaseModel):
    """Where to go next (relative URLs)."""

    model_config = OUT
    self: str = Field(
        description="This job's status. Example: /v1/jobs/{id}.",
        examples=["/v1/jobs/3f2a9c0e1b2d4c5f8a6b7c8d9e0f1a2b"],
    )
    result: str = Field(
        description="The result, once state is done. Example: /v1/jobs/{id}/result.",
        examples=["/v1/jobs/3f2a9c0e1b2d4c5f8a6b7c8d9e0f1a2b/result"],
    )
    events: str = Field(
        description="Server-sent progress events. Example: /v1/jobs/{id}/events.",
        examples=["/v1/jobs/3f2a9c0e1b2d4c5f8a6b7c8d9e0f1a2b/events"],
    )
    resubmit: str = Field(
        description="POST here to run an interrupted, failed or cancelled job "
        "again. Example: /v1/jobs/{id}/resubmit.",
        examples=["/v1/jobs/3f2a9c0e1b2d4c5f8a6b7c8d9e0f1a2b/resubmit"],
    )


_ID_EX = "3f2a9c0e1b2d4c5f8a6b7c8d9e0f1a2b"
_T_EX = "2025-01-31T12:00:00Z"


class JobStatus(BaseModel):
    """State of a job (also the body of every 202 Accepted)."""

    model_config = OUT
    id: str = Field(description=f"Job id, 32 hex digits. Example: {_ID_EX}.", examples=[_ID_EX])
    kind: str = Field(
        description="Job kind: sweep, analysis or recommendation. Example: sweep.",
        examples=["sweep"],
    )
    state: JobStateLit = Field(
        description=(
            "queued (waiting for a worker), running, done (result available), failed (see error), "
            "cancelled, interrupted (the server stopped while it ran; POST .../resubmit). "
            "Example: running."
        ),
        examples=["running"],
    )
    progress: float = Field(
        ge=0.0,
        le=1.0,
        description="Fraction of the work done, 0 to 1 (dimensionless). Example: 0.35.",
        examples=[0.35],
    )
    cancel_requested: bool = Field(
        description="A cancel was requested (the job stops at its next check). Example: false.",
        examples=[False],
    )
    created_at: datetime = Field(
        description=f"Submission time (UTC, ISO 8601). Example: {_T_EX}.", examples=[_T_EX]
    )
    started_at: datetime | None = Field(
        description=f"When a worker started it (UTC), or null. Example: {_T_EX}.", examples=[_T_EX]
    )
    finished_at: datetime | None = Field(
        description="When it reached done/failed/cancelled/"
        f"interrupted (UTC), or null. Example: {_T_EX}.",
        examples=[_T_EX],
    )
    updated_at: datetime = Field(
        description=f"Last change (UTC). Example: {_T_EX}.", examples=[_T_EX]
    )
    error: JobError | None = Field(
        description="Why it failed, was cancelled or interrupted; "
        "null otherwise. Example: {type: Interrupted, reason: ...}."
    )
    resubmitted_from: str | None = Field(
        description=f"Id of the job this one re-runs, or null. Example: {_ID_EX}.", examples=[None]
    )
    resubmitted_as: str | None = Field(
        description=f"Id of the job that re-runs this one, or null. Example: {_ID_EX}.",
        examples=[None],
    )
    links: JobLinks = Field(description="Related URLs. Example: {self: /v1/jobs/{id}, ...}.")


class JobPage(BaseModel):
    """One page of jobs, newest first."""

    model_config = OUT
    items: list[JobStatus] = Field(
        description="The jobs of this page, newest first. Example: [{id: ..., state: done, ...}]."
    )
    total: int = Field(
        ge=0, description="Jobs matching the filters (count). Example: 42.", examples=[42]
    )
    limit: int = Field(ge=1, description="Page size asked for (count). Example: 20.", examples=[20])
    offset: int = Field(
        ge=0, description="Index of the first item (count). Example: 0.", examples=[0]
    )
    next_offset: int | None = Field(
        description="Offset of the next page, null on the last page. Example: 20.", examples=[20]
    )


class JobEvent(BaseModel):
    """Data of one server-sent event (``event:`` is the type, ``id:`` the sequence number)."""

    model_config = OUT
    seq: int = Field(
        ge=1,
        description="Per-job sequence number, also the SSE id; resume with "
        "Last-Event-ID. Example: 7.",
        examples=[7],
    )
    job_id: str = Field(description=f"Job id. Example: {_ID_EX}.", examples=[_ID_EX])
    type: Literal["state", "progress"] = Field(
        description="state (a state change) or progress. Example: progress.", examples=["progress"]
    )
    state: JobStateLit = Field(
        description="Job state after this event. Example: running.", examples=["running"]
    )
    progress: float = Field(
        ge=0.0,
        le=1.0,
        description="Fraction done, 0 to 1 (dimensionless). Example: 0.5.",
        examples=[0.5],
    )
    message: str | None = Field(
        description="Reason of a failed/cancelled/interrupted state, "
        "else null. Example: 'cancelled by request'.",
        examples=[None],
    )
    at: datetime = Field(
        description=f"Time of the event (UTC). Example: {_T_EX}.", examples=[_T_EX]
    )


# --------------------------------------------------------------------------- catalogue
class ParameterInfo(BaseModel):
    """One model parameter at the edge (edge name and unit)."""

    model_config = ConfigDict(extra="ignore")
    name: str = Field(
        description="Edge name used in requests, e.g. caster_deg.", examples=["caster_deg"]
    )
    si_name: str = Field(description="Internal (SI) name, e.g. caster.", examples=["caster"])
    unit: str = Field(
        description="Edge unit; '-' for dimensionless. Example: deg.", examples=["deg"]
    )
    default: float = Field(
        description="Reference value in the edge unit. Example: 2.5.", examples=[2.5]
    )
    min: float = Field(description="Smallest valid value (edge unit). Example: 0.", examples=[0.0])
    max: float = Field(description="Largest valid value (edge unit). Example: 10.", examples=[10.0])
    description: str = Field(
        description="What it is. Example: kingpin caster angle γ.",
        examples=["kingpin caster angle γ (design variable)"],
    )
    group: str = Field(
        description="Engineering group for forms, e.g. geometry, inertia, tyre.",
        examples=["geometry"],
    )
    symbol: str = Field(description="Symbol in the papers, e.g. γ.", examples=["γ"])


class ModelInfo(BaseModel):
    """A model: its parameters (edge units), presets and metadata (from ``Model.info()``)."""

    model_config = ConfigDict(extra="ignore")  # new Model.info() keys must not break it
    name: str = Field(
        description="Model name for requests. Example: dual_axle_9dof.", examples=["dual_axle_9dof"]
    )
    title: str = Field(
        description="Title. Example: 9-DOF dual-axle steering mechanism.",
        examples=["9-DOF dual-axle steering"],
    )
    description: str = Field(description="What the model covers (text).")
    states: list[str] = Field(
        description="State names (SI inside: rad, rad/s, m). Example: [theta1, theta2, ...].",
        examples=[["theta1", "theta2"]],
    )
    wheels: list[str] = Field(
        description="Kingpin angle outputs, one per steered wheel; keys "
        "of amplitude_deg in a sweep. Example: [theta1, theta2].",
        examples=[["theta1", "theta2", "theta3", "theta4"]],
    )
    axles: dict[str, list[str]] = Field(
        description="Axle -> its wheels. Example: {axle1: [theta1, theta2]}.",
        examples=[{"axle1": ["theta1", "theta2"]}],
    )
    adhesion_params: list[str] = Field(
        description="Adhesion parameters, in the order of a "
        "per-wheel mu list. Example: [mu1, mu2, mu3, mu4].",
        examples=[["mu1", "mu2", "mu3", "mu4"]],
    )
    design_variables: list[str] = Field(
        description="Parameters the optimizer may change (SI "
        "names). Example: [caster, k_t1, k_t2].",
        examples=[["caster", "k_t1", "k_t2"]],
    )
    parameters: list[ParameterInfo] = Field(
        description="Every parameter with edge name, unit, default, range, description and group."
    )
    presets: dict[str, dict[str, float]] = Field(
        description=(
            "Preset name -> the parameters it changes (edge names and units). Example: "
            "{sample_truck: {}}."
        ),
        examples=[{"sample_truck": {}}],
    )


class Limits(BaseModel):
    """Work limits of this instance."""

    model_config = OUT
    max_cases: int = Field(
        description="Largest sweep per request (speeds × excitations, "
        f"cases). Example: {MAX_CASES}.",
        examples=[MAX_CASES],
    )
    max_excitations: int = Field(
        description=f"Most excitations per request (count). Example: {MAX_EXCITATIONS}.",
        examples=[MAX_EXCITATIONS],
    )
    sync_max_cost: dict[str, int] = Field(
        description=(
            "Per job kind, the largest cost answered synchronously (200); larger requests become "
            "jobs (202). Units: sweep in cases, analysis in speed points. Example: {sweep: 32}."
        ),
        examples=[{"sweep": 32}],
    )
    max_body_bytes: int | None = Field(
        default=None,
        description=("Largest request body (bytes); larger bodies answer 413. Example: 4194304."),
        examples=[4194304],
    )
    max_pending_jobs: int | None = Field(
        default=None,
        description=(
            "Jobs queued or running (count) beyond which submissions answer 503 with Retry-After. "
            "Example: 200."
        ),
        examples=[200],
    )
    sync_timeout_s: float | None = Field(
        default=None,
        description=(
            "Longest synchronous answer (s, waiting for a slot included); past it 504 and the "
            "computation is stopped; 0: no limit. Example: 30."
        ),
        examples=[30.0],
    )
    job_timeout_s: float | None = Field(
        default=None,
        description=(
            "Longest run of one job (s); a job past it is stopped and fails with error type "
            "JobTimeout; 0: no limit. Example: 14400."
        ),
        examples=[14400.0],
    )
    case_max_seconds: float | None = Field(
        default=None,
        description=(
            "Wall-time cap of one simulated case per stage (s); a case past it is a failed case "
            "('stopped: per-case wall-time cap reached'); 0: none. Example: 20."
        ),
        examples=[20.0],
    )


class ModelList(BaseModel):
    """The models this service offers, with their parameter schema and presets."""

    model_config = OUT
    models: list[ModelInfo] = Field(
        description="Available models. Example: [{name: dual_axle_9dof, ...}]."
    )
    limits: Limits = Field(description="Work limits of this instance.")


class ExecutorInfo(BaseModel):
    model_config = OUT
    name: str = Field(
        description="Executor in use. Example: local-processes.", examples=["local-processes"]
    )
    workers: int | None = Field(
        default=None, description="Worker processes or threads (count). Example: 1.", examples=[1]
    )
    running: int | None = Field(
        default=None, description="Jobs running now (count). Example: 0.", examples=[0]
    )
    pending: int | None = Field(
        default=None, description="Jobs waiting in the executor (count). Example: 0.", examples=[0]
    )


class SyncInfo(BaseModel):
    """Synchronous computations of this instance (bounded: slots + waiting line)."""

    model_config = OUT
    slots: int = Field(
        description="Threads for synchronous computations (count). Example: 2.", examples=[2]
    )
    running: int = Field(
        description="Synchronous computations running (count). Example: 1.", examples=[1]
    )
    waiting: int = Field(
        description="Synchronous requests waiting for a slot (count). Example: 0.", examples=[0]
    )
    rejected: int = Field(
        description="Requests refused with 503 since start (count). Example: 0.", examples=[0]
    )
    timed_out: int = Field(
        description="Requests answered 504 since start (count). Example: 0.", examples=[0]
    )


class Health(BaseModel):
    """Liveness and readiness."""

    model_config = OUT
    status: Literal["ok", "degraded"] = Field(
        description="ok, or degraded when the database is unreachable (HTTP 503). Example: ok.",
        examples=["ok"],
    )
    database: str = Field(description="ok or the database error. Example: ok.", examples=["ok"])
    executor: ExecutorInfo = Field(description="Executor state.")
    sync: SyncInfo | None = Field(default=None, description="Synchronous computations.")
    kinds: list[str] = Field(
        description="Job kinds offered. Example: [sweep].", examples=[["sweep"]]
    )
    version: str = Field(description="Service version. Example: 0.1.0.", examples=["0.1.0"])


def validate_info(info: dict) -> ModelInfo:
    return TypeAdapter(ModelInfo).validate_python(info)
