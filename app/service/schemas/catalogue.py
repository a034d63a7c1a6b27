"""The model catalogue of the HTTP edge (``GET /v1/models``): models with their parameters in
edge units, presets, and the work limits of this instance."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from dynamics.sweep import MAX_CASES

from .common import OUT, unit_extra
from .requests import MAX_EXCITATIONS

__all__ = ["ParameterInfo", "ModelInfo", "SkippedModel", "Limits", "ModelList"]


class ParameterInfo(BaseModel):
    """One model parameter at the edge (edge name and unit)."""

    model_config = ConfigDict(extra="ignore")
    name: str = Field(
        description="Edge name used in requests, e.g. caster_deg.", examples=["caster_deg"]
    )
    si_name: str = Field(description="Internal (SI) name, e.g. caster.", examples=["caster"])
    unit: str = Field(description="Edge unit; '-' for dimensionless.", examples=["deg"])
    default: float = Field(description="Reference value in the edge unit.", examples=[2.5])
    min: float = Field(description="Smallest valid value (edge unit).", examples=[0.0])
    max: float = Field(description="Largest valid value (edge unit).", examples=[10.0])
    description: str = Field(
        description="What it is.",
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
    name: str = Field(description="Model name for requests.", examples=["dual_axle_9dof"])
    title: str = Field(
        description="Title.",
        examples=["9-DOF dual-axle steering"],
    )
    description: str = Field(description="What the model covers (text).")
    states: list[str] = Field(
        description="State names (SI inside: rad, rad/s, m).",
        examples=[["theta1", "theta2"]],
    )
    wheels: list[str] = Field(
        description=(
            "Kingpin angle outputs, one per steered wheel; keys of amplitude_deg in a sweep."
        ),
        examples=[["theta1", "theta2", "theta3", "theta4"]],
    )
    axles: dict[str, list[str]] = Field(
        description="Axle -> its wheels.",
        examples=[{"axle1": ["theta1", "theta2"]}],
    )
    adhesion_params: list[str] = Field(
        description="Adhesion parameters, in the order of a per-wheel mu list.",
        examples=[["mu1", "mu2", "mu3", "mu4"]],
    )
    design_variables: list[str] = Field(
        description="Parameters the optimizer may change (SI names).",
        examples=[["caster", "k_t1", "k_t2"]],
    )
    design_bounds: dict[str, list[float]] = Field(
        default_factory=dict,
        description=(
            "Default design box of a recommendation: edge name -> [lo, hi] in the "
            "parameter's edge unit (see parameters)."
        ),
        examples=[{"caster_deg": [0.5, 4.0], "k_t1": [1.0e5, 1.5e6]}],
    )
    caster_param: str | None = Field(
        default=None,
        description=(
            "SI name of the caster-angle parameter to which a recommendation's "
            "min_caster_deg applies; null when the model has none (min_caster_deg then "
            "binds nothing)."
        ),
        examples=["caster"],
    )
    parameters: list[ParameterInfo] = Field(
        description="Every parameter with edge name, unit, default, range, description and group."
    )
    presets: dict[str, dict[str, float]] = Field(
        description=("Preset name -> the parameters it changes (edge names and units)."),
        examples=[{"sample_truck": {}}],
    )


class SkippedModel(BaseModel):
    """A model plug-in that was not loaded (the service runs without it)."""

    model_config = OUT
    name: str = Field(description="Entry-point name of the plug-in.", examples=["my_model"])
    source: str = Field(
        description="Where it points (module:attribute, distribution).", examples=["my_pkg:MODEL"]
    )
    reason: str = Field(
        description="Why it was skipped.", examples=["ImportError: No module named my_pkg"]
    )


class Limits(BaseModel):
    """Work limits of this instance."""

    model_config = OUT
    max_cases: int = Field(
        description="Largest sweep per request (speeds × excitations, cases).",
        examples=[MAX_CASES],
    )
    max_excitations: int = Field(
        description="Most excitations per request (count).",
        examples=[MAX_EXCITATIONS],
    )
    sync_max_cost: dict[str, int] = Field(
        description=(
            "Per job kind, the largest cost answered synchronously (200); larger "
            "requests become jobs (202). Units: sweep in cases, analysis in speed "
            "points."
        ),
        examples=[{"sweep": 32}],
    )
    max_body_bytes: int | None = Field(
        default=None,
        description=("Largest request body (bytes); larger bodies answer 413."),
        examples=[4194304],
        json_schema_extra=unit_extra("B"),
    )
    max_pending_jobs: int | None = Field(
        default=None,
        description=(
            "Jobs queued or running (count) beyond which submissions answer 503 with Retry-After."
        ),
        examples=[200],
    )
    sync_timeout_s: float | None = Field(
        default=None,
        description=(
            "Longest synchronous answer (s, waiting for a slot included); past it 504 "
            "and the computation is stopped; 0: no limit."
        ),
        examples=[30.0],
        json_schema_extra=unit_extra("s"),
    )
    job_timeout_s: float | None = Field(
        default=None,
        description=(
            "Longest run of one job (s); a job past it is stopped and fails with error "
            "type JobTimeout; 0: no limit."
        ),
        examples=[14400.0],
        json_schema_extra=unit_extra("s"),
    )
    case_max_seconds: float | None = Field(
        default=None,
        description=(
            "Wall-time cap of one simulated case per stage (s); a case past it is a "
            "failed case ('stopped: per-case wall-time cap reached'); 0: none."
        ),
        examples=[20.0],
        json_schema_extra=unit_extra("s"),
    )


class ModelList(BaseModel):
    """The models this service offers, with their parameter schema and presets."""

    model_config = OUT
    models: list[ModelInfo] = Field(description="Available models.")
    limits: Limits = Field(
        description="Work limits of this instance (cases, excitations, body size, timeouts)."
    )
    skipped: list[SkippedModel] = Field(
        default_factory=list,
        description=(
            "Model plug-ins found but not loaded, with the reason (empty when all loaded)."
        ),
        examples=[[]],
    )
