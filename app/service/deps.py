"""Dependencies of the route handlers: the objects one app shares, from ``request.app.state``.

:func:`app.service.app.create_app` builds them once and stores them in a :class:`Service`
(``app.state.service``); the handlers ask for them with ``Depends`` (the ``...Dep`` aliases),
so routers are plain module-level :class:`fastapi.APIRouter` objects without closures.

Who is asking: :func:`current_user` (``UserDep``) checks the API key (``Authorization: Bearer``,
declared as the OpenAPI security scheme ``ApiKey``); every job router and the job kinds' router
depend on it, so a route added to them is protected too. :func:`existing_job` (``JobDep``)
answers 404 for a job the caller may not see, exactly as for one that does not exist;
:func:`submitter` (``SubmitterDep``) is the caller of a submission, charged to their key's rate
limit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Any

from fastapi import Depends, Path, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from .auth import Authenticator, User
from .kind_registry import KindRegistry
from .limits import SyncRunner
from .manager import JobManager, NotFound
from .quotas import SubmissionRate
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
    "current_user",
    "submitter",
    "bearer",
    "JOB_ID_PATTERN",
    "JobIdPath",
    "ServiceDep",
    "SettingsDep",
    "ManagerDep",
    "StoreDep",
    "KindsDep",
    "SyncDep",
    "JobDep",
    "UserDep",
    "SubmitterDep",
]


@dataclass(frozen=True)
class Service:
    """What the handlers of one app share.

    sync_limits: kind -> largest cost answered synchronously (settings over kind defaults).
    run_options: keyword options bound into every job function (the per-case wall-time cap).
    auth: checks API keys; rate: the per-key submission rate limit.
    """

    settings: Settings
    manager: JobManager
    kinds: KindRegistry
    sync: SyncRunner
    sync_limits: dict[str, int]
    run_options: dict[str, Any]
    auth: Authenticator
    rate: SubmissionRate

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
        description="Job id as returned on submission (32 hex digits).",
        examples=["3f2a9c0e1b2d4c5f8a6b7c8d9e0f1a2b"],
    ),
]


bearer = HTTPBearer(
    scheme_name="ApiKey",
    bearerFormat="shimmy_<id>_<secret>",
    description=(
        "API key of a user (`shimmy users add NAME [--admin]` prints it once): "
        "`Authorization: Bearer KEY`. A server without users (single-user mode, loopback "
        "only unless started with --allow-unauthenticated) accepts requests without one."
    ),
    auto_error=False,
)
BearerDep = Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)]


def current_user(service: ServiceDep, creds: BearerDep) -> User:
    """The caller (401 :class:`~app.service.auth.Unauthorized` without a valid key where one
    is needed). A plain function: FastAPI runs it in a thread (store reads, scrypt)."""
    return service.auth.authenticate(creds.credentials if creds is not None else None)


UserDep = Annotated[User, Depends(current_user)]


def existing_job(job_id: JobIdPath, manager: ManagerDep, user: UserDep) -> JobRecord:
    """The job of the path (404 :class:`~app.service.manager.NotFound` if there is none, or if
    it belongs to another user and the caller is no admin: the same answer, so a job's
    existence is not revealed)."""
    rec = manager.get(job_id)
    if not user.sees(rec.owner):
        raise NotFound(f"job {job_id} not found")
    return rec


JobDep = Annotated[JobRecord, Depends(existing_job)]


def submitter(user: UserDep, service: ServiceDep) -> User:
    """The caller of a submission, after taking one from their key's rate limit (429
    :class:`~app.service.quotas.RateLimited` when it is exhausted)."""
    service.rate.take(user.bucket)
    return user


SubmitterDep = Annotated[User, Depends(submitter)]
