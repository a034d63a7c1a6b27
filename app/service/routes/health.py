"""``GET /healthz``: liveness and readiness (503 when the job store cannot be reached)."""

from __future__ import annotations

import os
import threading
import time
from importlib import metadata
from typing import Any

from fastapi import APIRouter
from fastapi.responses import JSONResponse

from ..deps import ServiceDep
from ..schemas import ClusterInfo, Health

__all__ = ["router", "version", "cluster_info"]

router = APIRouter(tags=["health"])

#: A cluster probe is reused this long (s): health checks come often, probes cost a round trip.
CLUSTER_PROBE_TTL_S = 10.0
#: Longest a probe may wait for an unreachable scheduler (s).
CLUSTER_PROBE_TIMEOUT_S = 2.0
_probe: dict[str, tuple[float, ClusterInfo]] = {}
_probe_lock = threading.Lock()


def cluster_info() -> ClusterInfo | None:
    """State of the cluster at DASK_SCHEDULER_ADDRESS (probed at most every CLUSTER_PROBE_TTL_S),
    or None when none is configured."""
    from dynamics.runners import cluster_status

    address = os.environ.get("DASK_SCHEDULER_ADDRESS")
    if not address:
        return None
    with _probe_lock:
        hit = _probe.get(address)
        if hit is not None and time.monotonic() - hit[0] < CLUSTER_PROBE_TTL_S:
            return hit[1]
        st = cluster_status(address, timeout=CLUSTER_PROBE_TIMEOUT_S)
        info = ClusterInfo(address=address, state=st.state, workers=st.workers, message=st.message)
        _probe[address] = (time.monotonic(), info)
        return info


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
        cluster=cluster_info(),
    )
    if db != "ok":
        return JSONResponse(status_code=503, content=body.model_dump(mode="json"))
    return body
