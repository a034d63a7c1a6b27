"""``GET /healthz``: liveness and readiness (503 when the job store cannot be reached)."""

from __future__ import annotations

from importlib import metadata
from typing import Any

from fastapi import APIRouter
from fastapi.responses import JSONResponse

from ..deps import ServiceDep
from ..schemas import Health

__all__ = ["router", "version"]

router = APIRouter(tags=["health"])


def version() -> str:
    """The installed package's version."""
    try:
        return metadata.version("shimmy")
    except metadata.PackageNotFoundError:  # pragma: no cover
        return "0.0.0"


@router.get(
    "/healthz",
    name="get_health",
    response_model=Health,
    responses={503: {"model": Health, "description": "Database unreachable."}},
    summary="Liveness and readiness",
)
def get_health(service: ServiceDep) -> Any:
    """ok with the executor state, or 503 when the database cannot be reached."""
    try:
        service.store.ping()
        db = "ok"
    except Exception as exc:
        db = f"error: {type(exc).__name__}: {exc}"[:500]
    body = Health(
        status="ok" if db == "ok" else "degraded",
        database=db,
        executor=service.manager.executor_info(),
        sync=service.sync.info(),
        kinds=service.kinds.names(),
        version=version(),
    )
    if db != "ok":
        return JSONResponse(status_code=503, content=body.model_dump(mode="json"))
    return body
