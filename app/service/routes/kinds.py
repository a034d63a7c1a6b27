"""The POST route of every job kind (``/v1/sweeps``, ``/v1/analyses``, ...), generated from the
kind registry.

A kind with a cost estimate answers synchronously (200 with the result) up to its sync/async
line and queues a job (202) above it or on ``Prefer: respond-async``; a kind without one is
always a job. Each generated endpoint only declares its body type (the kind's request model)
and hands over to :func:`sync_or_job` / :func:`submit_job`, which get the shared objects
through ``Depends``. (No ``from __future__ import annotations`` here: the endpoint signatures
refer to the kinds' request types.)

Every route of :func:`kind_router` depends on :func:`~app.service.deps.submitter`: a valid key
where one is needed (401) and one submission off that key's rate limit (429); a queued job
belongs to the caller.
"""

from typing import Annotated, Any

import numpy as np
from fastapi import APIRouter, Body, Depends, Header
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse

from dynamics import ParameterError, ShimmyError
from dynamics.errors import Cancelled

from ..auth import User
from ..deps import ManagerDep, Service, ServiceDep, SubmitterDep, submitter
from ..handlers import FieldProblem, param_problem
from ..kind_registry import JobKind, KindRegistry
from ..limits import bind_options
from ..manager import JobManager
from ..responses import (
    E400,
    E401,
    E413,
    E422,
    E429,
    E503,
    E504,
    JOB_ACCEPTED,
    LOCATION,
    accepted,
)
from ..schemas import JobStatus, dump_request
from ..store import NonFiniteResult, encode_json

__all__ = ["kind_router", "sync_or_job", "submit_job"]

Prefer = Annotated[
    str | None,
    Header(
        description="RFC 7240 preferences; `respond-async` queues a job whatever the size.",
        examples=["respond-async"],
    ),
]


class CallersJobs:
    """The job store as one caller sees it: another user's job does not exist (the same rule
    as the job routes), so a request cannot name it either (``JobKind.prepare``)."""

    def __init__(self, store: Any, user: User) -> None:
        self._store, self._user = store, user

    def get(self, job_id: str) -> Any:
        rec = self._store.get(job_id)
        return rec if rec is not None and self._user.sees(rec.owner) else None

    def get_result(self, job_id: str) -> Any:
        return self._store.get_result(job_id) if self.get(job_id) is not None else None


def checked(kind: JobKind, body: Any, store: Any, user: User) -> dict:
    """The kind's semantic check (422 naming the field), then the request's JSON form,
    completed by the kind's ``prepare`` from the caller's jobs."""
    try:
        if kind.check is not None:
            kind.check(body)
        request = dump_request(body)
        if kind.prepare is not None:
            request = kind.prepare(request, CallersJobs(store, user))
    except ParameterError as exc:
        raise param_problem(exc, set(type(body).model_fields)) from None
    return request


def _computation_failed(exc: Exception) -> FieldProblem:
    return FieldProblem(["body"], f"computation failed: {exc}", "computation_failed")


def compute(run: Any, request: dict, fields: set[str], cancel_check: Any) -> Any:
    """The synchronous computation (in a SyncRunner thread); numerical failures answer 422,
    a computation stopped at the sync deadline (:class:`Cancelled`) goes back to the runner."""
    try:
        result = run(request, lambda f, phase=None: None, cancel_check)
        encode_json(result)  # NaN/inf never reach a response
        return result
    except ParameterError as exc:
        raise param_problem(exc, fields) from None
    except Cancelled:  # stopped at its deadline: the SyncRunner answers 504, not a failure
        raise
    except (NonFiniteResult, ShimmyError, ArithmeticError, np.linalg.LinAlgError) as exc:
        raise _computation_failed(exc) from None


async def sync_or_job(
    kind: JobKind, body: Any, prefer: str | None, service: Service, user: User
) -> Any:
    """200 with the result when the request costs at most the kind's sync/async line (and no
    ``respond-async`` is preferred), else 202 with the queued job of ``user``."""
    request = checked(kind, body, service.manager.store, user)
    wants_async = prefer is not None and "respond-async" in prefer.lower()
    limit = service.sync_limits[kind.name]
    if kind.cost is not None and kind.cost(body) <= limit and not wants_async:
        run = bind_options(kind.run, kind.run_options, service.run_options)
        fields = set(type(body).model_fields)
        return await service.sync.run(lambda cancel: compute(run, request, fields, cancel))
    job = await run_in_threadpool(service.manager.submit, kind.name, request, owner=user.name)
    return accepted(job)


def submit_job(kind: JobKind, body: Any, manager: JobManager, user: User) -> JSONResponse:
    """202 with the queued job of ``user``."""
    return accepted(
        manager.submit(kind.name, checked(kind, body, manager.store, user), owner=user.name)
    )


def _body(kind: JobKind) -> Any:
    """The endpoint's body parameter type: the kind's request model."""
    desc = f"The {kind.name} request; see the schema for units and ranges."
    return Annotated[kind.request_model, Body(description=desc)]


def _add_route(router: APIRouter, kind: JobKind, endpoint: Any, how: str, **kw: Any) -> None:
    """The kind's POST route; ``how`` (sync or job) is appended to the kind's description."""
    router.add_api_route(
        kind.path,
        endpoint,
        methods=["POST"],
        name=kind.operation_id,
        tags=[kind.tag],
        summary=kind.summary,
        description=kind.description + "\n\n" + how,
        **kw,
    )


def _always_job_route(router: APIRouter, kind: JobKind) -> None:
    KindBody = _body(kind)

    def submit(body: KindBody, manager: ManagerDep, user: SubmitterDep) -> JSONResponse:
        return submit_job(kind, body, manager, user)

    _add_route(
        router,
        kind,
        submit,
        "Always a job: 202 Accepted, `Location: /v1/jobs/{id}`, body: the job status.",
        status_code=202,
        response_model=JobStatus,
        responses={**JOB_ACCEPTED, **(kind.responses or {})},
    )


def _sync_or_job_route(router: APIRouter, kind: JobKind, limit: int) -> None:
    KindBody = _body(kind)

    async def submit(
        body: KindBody, service: ServiceDep, user: SubmitterDep, prefer: Prefer = None
    ) -> Any:
        return await sync_or_job(kind, body, prefer, service, user)

    _add_route(
        router,
        kind,
        submit,
        f"**Synchronous or job:** requests of at most {limit} {kind.cost_unit} are "
        "answered synchronously: 200 with the result. Larger ones, or any request with "
        "`Prefer: respond-async`, are queued as a job: 202 Accepted, `Location: /v1/jobs/{id}`, "
        "body: the job status; the result is then at `GET /v1/jobs/{id}/result`. A synchronous "
        "answer takes at most the server's sync_timeout_s (see `GET /v1/models`, limits): past "
        "it, 504; when every synchronous slot is busy and the waiting line is full, 503 with "
        "Retry-After.",
        status_code=200,
        response_model=kind.result_schema,
        responses={
            200: {"description": f"The {kind.name} result (small requests)."},
            202: {
                "model": JobStatus,
                "headers": LOCATION,
                "description": "Queued as a job (large requests or Prefer: respond-async).",
            },
            400: E400,
            413: E413,
            422: E422,
            429: E429,
            503: E503,
            504: E504,
        },
    )


def kind_router(kinds: KindRegistry, sync_limits: dict[str, int]) -> APIRouter:
    """One POST route per kind; ``sync_limits`` (kind -> line) goes into the route docs."""
    router = APIRouter(dependencies=[Depends(submitter)], responses={401: E401})
    for kind in kinds:
        if kind.always_job:
            _always_job_route(router, kind)
        else:
            _sync_or_job_route(router, kind, sync_limits[kind.name])
    return router
