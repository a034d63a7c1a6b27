"""Dependencies of the route handlers: the objects one app shares, from ``request.app.state``.

:func:`app.service.app.create_app` builds them once and stores them in a :class:`Service`
(``app.state.service``); the handlers ask for them with ``Depends`` (the ``...Dep`` aliases),
so routers are plain module-level :class:`fastapi.APIRouter` objects without closures.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Any

from fastapi import Depends, Path, Request

from .jobs import KindRegistry
from .limits import SyncRunner
from .manager import JobManager
from .settings import Settings
from .store import JobRecord, JobStore

__all__ = [
    "Service",
    "get_service",
    "get_settings",
    "get_manager",
    "get_store",
    "get_kinds",
    "get_sync",
    "existing_job",
    "JOB_ID_PATTERN",
    "JobIdPath",
    "ServiceDep",
    "SettingsDep",
    "ManagerDep",
    "StoreDep",
    "KindsDep",
    "SyncDep",
    "JobDep",
]


@dataclass(frozen=True)
class Service:
    """What the handlers of one app share.

    sync_limits: kind -> largest cost answered synchronously (settings over kind defaults).
    run_options: keyword options bound into every job function (the per-case wall-time cap).
    """

    settings: Settings
    manager: JobManager
    kinds: KindRegistry
    sync: SyncRunner
    sync_limits: dict[str, int]
    run_options: dict[str, Any]

    @property
    def store(self) -> JobStore:
        return self.manager.store


async def get_service(request: Request) -> Service:
    return request.app.state.service


ServiceDep = Annotated[Service, Depends(get_service)]


async def get_settings(service: ServiceDep) -> Settings:
    return service.settings


async def get_manager(service: ServiceDep) -> JobManager:
    return service.manager


async def get_store(service: ServiceDep) -> JobStore:
    return service.store


async def get_kinds(service: ServiceDep) -> KindRegistry:
    return service.kinds


async def get_sync(service: ServiceDep) -> SyncRunner:
    return service.sync


SettingsDep = Annotated[Settings, Depends(get_settings)]
ManagerDep = Annotated[JobManager, Depends(get_manager)]
StoreDep = Annotated[JobStore, Depends(get_store)]
KindsDep = Annotated[KindRegistry, Depends(get_kinds)]
SyncDep = Annotated[SyncRunner, Depends(get_sync)]

JOB_ID_PATTERN = r"^[0-9a-f]{32}$"
JobIdPath = Annotated[
    str,
    Path(
        pattern=JOB_ID_PATTERN,
        description=(
            "Job id as returned on submission (32 hex digits). "
            "Example: 3f2a9c0e1b2d4c5f8a6b7c8d9e0f1a2b."
        ),
        examples=["3f2a9c0e1b2d4c5f8a6b7c8d9e0f1a2b"],
    ),
]


def existing_job(job_id: JobIdPath, manager: ManagerDep) -> JobRecord:
    """The job of the path (404 :class:`~app.service.manager.NotFound` if there is none)."""
    return manager.get(job_id)


JobDep = Annotated[JobRecord, Depends(existing_job)]
