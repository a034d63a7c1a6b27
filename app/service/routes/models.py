"""``GET /v1/models[/{model_name}]``: the model catalogue with the work limits of this instance."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path

from dynamics import broken_models, get_model, list_models

from ..deps import ServiceDep
from ..manager import NotFound
from ..responses import E404, E422, V1
from ..schemas import MAX_CASES, MAX_EXCITATIONS, Limits, ModelInfo, ModelList, SkippedModel

__all__ = ["router", "limits_of"]

router = APIRouter(prefix=V1, tags=["models"])


def limits_of(service: ServiceDep) -> Limits:
    """The work limits in force (published under ``limits``)."""
    s = service.settings
    return Limits(
        max_cases=MAX_CASES,
        max_excitations=MAX_EXCITATIONS,
        sync_max_cost=service.sync_limits,
        max_body_bytes=s.max_body_bytes,
        max_pending_jobs=s.max_pending_jobs,
        sync_timeout_s=s.sync_timeout_s,
        job_timeout_s=s.job_timeout_s,
        case_max_seconds=s.case_max_seconds,
    )


@router.get(
    "/models",
    name="list_models",
    response_model=ModelList,
    summary="List the models with their parameter schema and presets",
)
def list_models_route(service: ServiceDep) -> ModelList:
    """Every model with its parameters (edge name, unit, default, range, description,
    group), presets, wheels and axles, the default design box, the work limits of this
    instance and the model plug-ins that were skipped (with the reason)."""
    models = [ModelInfo.model_validate(get_model(n).info()) for n in sorted(list_models())]
    skipped = [SkippedModel(name=b.name, source=b.source, reason=b.reason) for b in broken_models()]
    return ModelList(models=models, limits=limits_of(service), skipped=skipped)


@router.get(
    "/models/{model_name}",
    name="get_model",
    response_model=ModelInfo,
    responses={404: E404, 422: E422},
    summary="One model with its parameter schema",
)
def get_model_route(
    model_name: Annotated[
        str,
        Path(description="Model name.", examples=["dual_axle_9dof"]),
    ],
) -> ModelInfo:
    names = sorted(list_models())
    if model_name not in names:
        raise NotFound(f"model {model_name!r} not found; available: {', '.join(names)}")
    return ModelInfo.model_validate(get_model(model_name).info())
