"""Job kind "recommendation": design recommendations from the optimizer (always a job).

Wraps ``optimizer.recommend(model, ps, mu_cases, bounds=None, speeds_kmh=(lo, hi), options=None,
progress=None, seed=0) -> list[Recommendation]``. The result is ``{"recommendations":
[Recommendation.to_dict(), ...]}``. With a robust box (``mu_range``, ``uncertain``,
``calibration``, or a ``calibration_job_id`` without ``mu_cases``: :mod:`.robust_fields`) it
wraps ``optimizer.robust_recommend.recommend_robust`` instead: one recommendation, the keys of
a per-μ one plus ``robust``.
"""

from __future__ import annotations

import os
from typing import Annotated, Any, Literal

from pydantic import BaseModel, Field, TypeAdapter, create_model, model_validator

from dynamics import get_model
from dynamics.errors import ParameterError
from optimizer import Recommendation, recommend
from optimizer.options import OPERATING_RANGE_KMH, RecommendOptions, make_options
from optimizer.robust_recommend import recommend_robust
from optimizer.space import build_space, mu_case

from ..kind_registry import CancelCheck, JobKind, ProgressCallback, cancellable, register_kind
from ..schemas import (
    DEG_UNIT,
    KMH_UNIT,
    OUT,
    SPEED_MAX_KMH,
    STRICT,
    camel,
    edge_unit,
    request_union,
    resolve,
    unit_extra,
)
from .calibrated import calibration_fields, from_calibration
from .robust_fields import is_robust, robust_box, robust_fields

__all__ = ["RecommendationRequest", "run", "check", "prepare", "make_kind"]

MAX_MU_CASES = 16
MAX_SAMPLES = 512


class OperatingRange(BaseModel):
    """Operating speed range [lo, hi] (km/h) the design must be free of shimmy in."""

    model_config = STRICT
    lo: float = Field(
        OPERATING_RANGE_KMH[0],
        gt=0.0,
        le=SPEED_MAX_KMH,
        description=(
            f"Lowest operating speed, in (0, {SPEED_MAX_KMH:g}] km/h; default "
            f"{OPERATING_RANGE_KMH[0]:g} km/h."
        ),
        json_schema_extra=unit_extra(KMH_UNIT),
        examples=[5.0],
    )
    hi: float = Field(
        OPERATING_RANGE_KMH[1],
        gt=0.0,
        le=SPEED_MAX_KMH,
        description=(
            f"Highest operating speed (> lo), in (0, {SPEED_MAX_KMH:g}] km/h; default "
            f"{OPERATING_RANGE_KMH[1]:g} km/h."
        ),
        json_schema_extra=unit_extra(KMH_UNIT),
        examples=[100.0],
    )

    @model_validator(mode="after")
    def _order(self) -> OperatingRange:
        if not self.lo < self.hi:
            raise ValueError(f"lo ({self.lo:g} km/h) must be below hi ({self.hi:g} km/h)")
        return self


#: The optimizer's defaults (one source for the schema's defaults).
_DEFAULTS = RecommendOptions()


class OptimizerGoals(BaseModel):
    """Goals of the recommendation (the optimizer's defaults apply to omitted fields)."""

    model_config = STRICT
    amplitude_limit_deg: float = Field(
        _DEFAULTS.amplitude_limit_deg,
        gt=0.0,
        le=45.0,
        description=("Largest steady kingpin amplitude allowed."),
        json_schema_extra=unit_extra(DEG_UNIT),
        examples=[1.0],
    )
    min_caster_deg: float = Field(
        _DEFAULTS.min_caster_deg,
        ge=0.0,
        le=10.0,
        description=(
            "Smallest caster angle an engineer accepts: a hard lower bound of the "
            "model's caster parameter (caster_param in GET /v1/models); it binds nothing "
            "for a model without one."
        ),
        json_schema_extra=unit_extra(DEG_UNIT),
        examples=[0.75],
    )
    margin_required: float = Field(
        _DEFAULTS.margin_required,
        ge=0.0,
        le=100.0,
        description=(
            "Required Hopf margin ε (margin = −max Re λ of the shimmy modes of straight "
            "running with kingpin friction excluded, over the operating range extended "
            "by margin_extend_kmh): every such mode has Re λ <= −ε."
        ),
        json_schema_extra=unit_extra("1/s"),
        examples=[0.05],
    )
    margin_extend_kmh: float = Field(
        _DEFAULTS.margin_extend_kmh,
        ge=0.0,
        le=100.0,
        description=("Operating range extension on both sides for the margin."),
        json_schema_extra=unit_extra(KMH_UNIT),
        examples=[5.0],
    )
    priorities: list[Literal["shimmy", "margin", "closeness"]] = Field(
        default=["shimmy", "margin", "closeness"],
        min_length=3,
        max_length=3,
        json_schema_extra={"uniqueItems": True},
        description=("Order of the goals; goals before 'closeness' are hard where the box allows."),
        examples=[["shimmy", "margin", "closeness"]],
    )
    n_samples: int = Field(
        _DEFAULTS.n_samples,
        ge=4,
        le=MAX_SAMPLES,
        description=f"Sobol designs sampled per case (count, 4 to {MAX_SAMPLES}).",
        examples=[32],
    )


def _goals_model(model) -> type[BaseModel]:
    """The goals of ``model``: for a model without a caster parameter, min_caster_deg says
    that it binds nothing."""
    if model.caster_param is not None:
        return OptimizerGoals
    return create_model(
        f"{camel(model.name)}OptimizerGoals",
        __base__=OptimizerGoals,
        min_caster_deg=(
            float,
            Field(
                _DEFAULTS.min_caster_deg,
                ge=0.0,
                le=10.0,
                description=(
                    f"Smallest caster angle accepted. Model {model.name} has no caster "
                    "parameter (caster_param null), so this binds nothing here."
                ),
                json_schema_extra=unit_extra(DEG_UNIT),
                examples=[0.75],
            ),
        ),
    )


def _bounds_model(model) -> type[BaseModel]:
    fields: dict[str, Any] = {}
    skip = set(model.adhesion_params)
    for s in model.params:
        if s.name in skip:
            continue
        unit = edge_unit(s.edge_unit or s.unit)
        lo, hi = s.to_edge(s.lo), s.to_edge(s.hi)
        u = f" {unit}" if unit else ""
        fields[s.edge_name] = (
            Annotated[
                list[Annotated[float, Field(ge=lo, le=hi, strict=True, allow_inf_nan=False)]],
                Field(min_length=2, max_length=2),
            ]
            | None,
            Field(
                default=None,
                description=(
                    f"Search interval [lo, hi] of {s.edge_name} ({s.description}), within "
                    f"[{lo:g}, {hi:g}]{u}."
                ),
                examples=[[s.to_edge(s.default) * 0.5, s.to_edge(s.default) * 1.5]],
                json_schema_extra=unit_extra(unit),
            ),
        )
    return create_model(
        f"{camel(model.name)}DesignBounds",
        __config__=STRICT,
        __doc__=(
            "Design box by edge name and unit; default: the model's design variables with the "
            "optimizer's default box. A parameter that is not a design variable adds it."
        ),
        **fields,
    )


def _fields(model) -> dict[str, Any]:
    n, axles = len(model.adhesion_params), len(model.axles)
    specs = {s.name: s for s in model.params}
    lo = max(specs[a].lo for a in model.adhesion_params)
    hi = min(specs[a].hi for a in model.adhesion_params)
    Mu = Annotated[float, Field(ge=lo, le=hi, strict=True, allow_inf_nan=False)]
    Case = Mu | Annotated[list[Mu], Field(min_length=1, max_length=n)]
    per_axle = f", {axles} (per axle)" if n == len(model.wheels) and axles != n else ""
    box = {k: list(v) for k, v in model.design_bounds.items()}
    first = next(iter(box.items()), None)
    example = {first[0]: first[1]} if first else {}
    return {
        "mu_cases": (
            Annotated[list[Case], Field(min_length=1, max_length=MAX_MU_CASES)] | None,
            Field(
                default=None,
                description=(
                    f"Road adhesion cases, one recommendation each (1 to {MAX_MU_CASES}); "
                    "required unless the request gives a robust box (mu_range, uncertain or "
                    "calibration), which it cannot be combined with. "
                    f"A case is one μ for every wheel, or a list of 1{per_axle} or {n} values "
                    f"in the order {', '.join(model.adhesion_params)} "
                    f"(dimensionless, [{lo:g}, {hi:g}])."
                ),
                examples=[[0.3, 0.8]],
            ),
        ),
        "bounds": (
            _bounds_model(model) | None,
            Field(
                default=None,
                description=(
                    "Design box by edge name, each [lo, hi] in the parameter's edge unit; "
                    f"null for the model's default box {box}."
                ),
                examples=[example],
            ),
        ),
        "speeds_kmh": (
            OperatingRange,
            Field(
                default_factory=OperatingRange,
                description=(
                    "Operating speed range; default "
                    f"{{'lo': {OPERATING_RANGE_KMH[0]:g}, 'hi': {OPERATING_RANGE_KMH[1]:g}}} "
                    "(the same in the CLI and the form)."
                ),
                examples=[{"lo": 5.0, "hi": 100.0}],
                json_schema_extra=unit_extra(KMH_UNIT),
            ),
        ),
        "options": (
            _goals_model(model) | None,
            Field(
                default=None,
                description=(
                    "Goals (amplitude limit in deg, minimum caster angle in deg, margin in 1/s, "
                    "priorities, samples); null for the optimizer's defaults."
                ),
                examples=[{"amplitude_limit_deg": 1.0}],
            ),
        ),
        "seed": (
            int,
            Field(
                default=0,
                ge=0,
                le=2**31 - 1,
                strict=True,
                description=(
                    "Sampling seed (integer); the result is deterministic for a given seed."
                ),
                examples=[0],
            ),
        ),
        **robust_fields(model),
        **calibration_fields(),
    }


RecommendationRequest: Any = request_union(
    "recommendation",
    _fields,
    "Design recommendation: values of the model's design variables that avoid shimmy, per road "
    "adhesion",
    with_mu=False,
)
_ADAPTER: TypeAdapter = TypeAdapter(RecommendationRequest)


def _args(req: Any) -> tuple[Any, Any, dict]:
    model, ps, _ = resolve(req)
    bounds = None
    if req.bounds is not None:
        bounds = {k: tuple(v) for k, v in req.bounds.model_dump(exclude_none=True).items()}
    options = req.options.model_dump(exclude_unset=True) if req.options is not None else None
    if options and "priorities" in options:
        options["priorities"] = tuple(options["priorities"])
    if req.mu_cases is None and not is_robust(req):
        raise ParameterError(
            "mu_cases",
            "give adhesion cases, or a robust box (mu_range, uncertain, calibration, "
            "calibration_job_id)",
        )
    kw = {
        "mu_cases": None if req.mu_cases is None else list(req.mu_cases),
        "bounds": bounds or None,
        "speeds_kmh": (req.speeds_kmh.lo, req.speeds_kmh.hi),
        "options": options,
        "seed": req.seed,
    }
    return model, ps, kw


def run(request: dict, progress: ProgressCallback, cancel_check: CancelCheck) -> dict:
    """Job function: validated request dict -> {"recommendations": [...]}."""
    req = _ADAPTER.validate_python(request)
    model, ps, kw = _args(req)
    kw["progress"] = cancellable(progress, cancel_check)
    if is_robust(req):
        return {"recommendations": [_run_robust(req, model, ps, kw, cancel_check).to_dict()]}
    return {"recommendations": [r.to_dict() for r in recommend(model, ps, **kw)]}


def _run_robust(req: Any, model, ps, kw: dict, cancel_check: CancelCheck) -> Any:
    """The robust recommendation; the audits' chunks run in this worker (the C kernel's threads)
    or on Dask when DASK_SCHEDULER_ADDRESS is set."""
    from dynamics.runners import InlineRunner, get_runner

    box = robust_box(req, model, ps)
    if box is None:  # a calibration job never filled in (prepare does that at submission)
        raise ParameterError("calibration_job_id", "its intervals are missing: resubmit")
    dask = os.environ.get("DASK_SCHEDULER_ADDRESS")
    runner = get_runner(None, fallback=True) if dask else InlineRunner()
    kw.pop("mu_cases")
    try:
        return recommend_robust(
            model, ps, box, runner=runner, audit_samples=req.audit_samples, **kw
        )
    finally:
        runner.close()


def check(req: Any) -> None:
    """Validate what the schema cannot (mu case lengths, design box) before queueing."""
    model, ps, kw = _args(req)
    if is_robust(req):
        robust_box(req, model, ps)
    for i, case in enumerate(req.mu_cases or []):
        try:
            mu_case(get_model(req.model), case)
        except ParameterError as exc:
            raise ParameterError(f"mu_cases.{i}", exc.reason) from None
    try:
        opts = make_options(kw["options"])
    except ParameterError as exc:
        raise ParameterError(f"options.{exc.field}", exc.reason) from None
    try:
        build_space(model, ps, kw["bounds"], opts.weights, opts.min_caster_deg)
    except ParameterError as exc:
        raise ParameterError(f"bounds.{exc.field}", exc.reason) from None


def prepare(request: dict, store: Any) -> dict:
    """:func:`.calibrated.from_calibration`, then the box of a robust request again with the
    calibration job's intervals in it (ParameterError naming the field)."""
    out = from_calibration(request, store)
    if out is not request:
        req = _ADAPTER.validate_python(out)
        if is_robust(req):
            model, ps, _ = resolve(req)
            robust_box(req, model, ps)
    return out


def result_model(item: Any) -> Any:
    """``{recommendations: list[item]}`` as a pydantic model (the result schema)."""
    return create_model(
        "RecommendationResult",
        __config__=OUT,
        __doc__="Recommendations, one per adhesion case.",
        recommendations=(
            list[item],
            Field(
                description=(
                    "One recommendation per requested adhesion case, in the order of mu_cases."
                )
            ),
        ),
    )


def make_kind(run=run, item_schema: Any = Recommendation) -> JobKind:
    """The recommendation kind (tests pass a fake run function and item type)."""
    return JobKind(
        name="recommendation",
        request_model=RecommendationRequest,
        run=run,
        result_schema=result_model(item_schema),
        path="/v1/recommendations",
        operation_id="create_recommendation",
        tag="recommendations",
        summary="Design recommendation per road adhesion μ (always a job)",
        description=(
            "Runs the optimizer: for each adhesion case in mu_cases, values of the model's design "
            "variables (GET /v1/models: design_variables, design_bounds; edge names and units) "
            "that keep the vehicle free of shimmy over the operating speed range (km/h), proven "
            "by a fresh full-model check."
        ),
        cost=None,
        check=check,
        prepare=prepare,
    )


KIND = register_kind(make_kind())
