"""``/v1/jobs``: list, status, result, progress events, cancel and resubmit.

:data:`router` holds the routes whose schema is fixed. :func:`registry_router` adds the two
whose schema depends on the kind registry (the ``kind`` filter of ``GET /v1/jobs`` and the result
union of ``GET /v1/jobs/{id}/result``); their handlers, like all others, get the shared objects
through ``Depends``. (No ``from __future__ import annotations`` here: the generated signature
refers to a type built at run time.)

Both routers depend on :func:`~app.service.deps.current_user` (401 without a valid key where
one is needed), and every ``{job_id}`` route takes its job from ``JobDep`` (404 for another
user's job); ``GET /v1/jobs`` lists the caller's own jobs (an admin's: everybody's).
"""

import asyncio
from collections.abc import AsyncIterable
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Depends, Header, Query
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse
from fastapi.sse import EventSourceResponse, ServerSentEvent

from ..deps import JobDep, KindsDep, ManagerDep, StoreDep, SubmitterDep, UserDep, current_user
from ..jobs import JOB_STATES, TERMINAL_STATES, KindRegistry
from ..manager import Conflict
from ..responses import (
    E401,
    E404,
    E409,
    E422,
    E429,
    E503_JOBS,
    JOB,
    JOB_EVENTS,
    JOB_RESUBMIT,
    JOB_RESULT,
    JOBS,
    LOCATION,
    V1,
    accepted,
    job_status,
)
from ..schemas import JobEvent, JobPage, JobStatus, job_result_type
from ..store import JobStore

__all__ = ["router", "registry_router"]

#: What every job route has: a caller (401 without a valid key where one is needed).
PROTECTED: dict[str, Any] = {"dependencies": [Depends(current_user)], "responses": {401: E401}}

router = APIRouter(prefix=V1, tags=["jobs"], **PROTECTED)

Limit = Annotated[
    int,
    Query(ge=1, le=200, description="Page size (count), 1 to 200. Example: 20.", examples=[20]),
]
Offset = Annotated[
    int,
    Query(ge=0, le=10**9, description="Index of the first job (count). Example: 0.", examples=[0]),
]
StateFilter = Annotated[
    Literal[JOB_STATES] | None,  # type: ignore[valid-type]
    Query(description="Only jobs in this state. Example: running.", examples=["running"]),
]
LastEventId = Annotated[
    int | None,
    Header(
        alias="Last-Event-ID",
        ge=0,
        description=(
            "Resume after this event id (sent automatically by EventSource on reconnect). "
            "Example: 7."
        ),
    ),
]
After = Annotated[
    int | None,
    Query(
        ge=0,
        description="Same as Last-Event-ID, for clients that cannot set headers. Example: 7.",
        examples=[7],
    ),
]


def job_page(
    store: JobStore,
    limit: int,
    offset: int,
    state: str | None,
    kind: str | None,
    owner: str | None = None,
) -> JobPage:
    """One page of jobs, newest first, filtered by state, kind and owner (None: all)."""
    recs, total = store.list(limit, offset, state, kind, owner)
    nxt = offset + len(recs) if offset + len(recs) < total else None
    return JobPage(
        items=[job_status(r) for r in recs],
        total=total,
        limit=limit,
        offset=offset,
        next_offset=nxt,
    )


@router.get(
    JOB,
    name="get_job",
    response_model=JobStatus,
    responses={404: E404, 422: E422},
    summary="Job status: state, progress, times, error",
)
def get_job(job: JobDep) -> JobStatus:
    """State (queued, running, done, failed, cancelled, interrupted), progress 0–1,
    timestamps and, for failed/cancelled/interrupted jobs, the error with its reason."""
    return job_status(job)


def get_job_result(job: JobDep, kinds: KindsDep, store: StoreDep) -> Any:
    """The result with the request it answers (409 until the job is done)."""
    if job.state != "done":
        why = f": {job.error_reason}" if job.error_reason else ""
        raise Conflict(f"job {job.id} is {job.state} (progress {job.progress:.0%}){why}; no result")
    if job.kind not in kinds:
        raise Conflict(f"job kind {job.kind!r} is not available in this server")
    result = store.get_result(job.id)
    if result is None:  # cannot happen: result and state are written together
        raise Conflict(f"job {job.id} has no stored result")
    return {"kind": job.kind, "job_id": job.id, "request": job.request, "result": result}


@router.get(
    JOB_EVENTS,
    name="stream_job_events",
    response_class=EventSourceResponse,
    responses={404: E404, 422: E422},
    summary="Progress as server-sent events (resumable)",
)
async def stream_job_events(
    job: JobDep,
    manager: ManagerDep,
    last_event_id: LastEventId = None,
    after: After = None,
) -> AsyncIterable[JobEvent]:
    """Events `state` and `progress`, each with `id:` = its per-job sequence number and
    data = a JobEvent (JSON). The history is replayed first (after Last-Event-ID), then new
    events as they happen; the stream ends after the terminal state event (done, failed,
    cancelled, interrupted). Idle streams get a comment ping every 15 s."""
    store = manager.store
    seq = max(last_event_id or 0, after or 0)
    ev = manager.notifier.subscribe(job.id)
    try:
        while True:
            ev.clear()
            rows = await run_in_threadpool(store.events_after, job.id, seq)
            for r in rows:
                seq = r.seq
                data = JobEvent(
                    seq=r.seq,
                    job_id=r.job_id,
                    type=r.type,
                    state=r.state,
                    progress=r.progress,
                    message=r.message,
                    at=r.at,
                )
                yield ServerSentEvent(data=data, event=r.type, id=str(r.seq))
            if rows:
                continue
            cur = await run_in_threadpool(store.get, job.id)
            if cur is None or (cur.state in TERMINAL_STATES and seq >= cur.event_seq):
                return
            try:
                await asyncio.wait_for(ev.wait(), 1.0)
            except TimeoutError:
                pass
    finally:
        manager.notifier.unsubscribe(job.id, ev)


@router.delete(
    JOB,
    name="cancel_job",
    status_code=202,
    response_model=JobStatus,
    responses={404: E404, 409: E409, 422: E422},
    summary="Cancel a queued or running job",
)
def cancel_job(job: JobDep, manager: ManagerDep) -> JobStatus:
    """A queued job is cancelled at once; a running one stops at its next progress check
    (the worker is killed if it does not stop within the grace period). 409 if the job
    already finished."""
    return job_status(manager.cancel(job.id))


@router.post(
    JOB_RESUBMIT,
    name="resubmit_job",
    status_code=202,
    response_model=JobStatus,
    responses={
        202: {"headers": LOCATION},
        404: E404,
        409: E409,
        422: E422,
        429: E429,
        503: E503_JOBS,
    },
    summary="Run an interrupted (or failed/cancelled) job again",
)
def resubmit_job(_caller: SubmitterDep, job: JobDep, manager: ManagerDep) -> JSONResponse:
    """Queues a new job with the same kind, request and owner and links the two
    (resubmitted_from / resubmitted_as). Idempotent: a job already resubmitted answers with
    the job that re-runs it. Counts as a submission of the caller's key (rate limit)."""
    rec, _created = manager.resubmit(job.id)
    return accepted(rec)


def registry_router(kinds: KindRegistry) -> APIRouter:
    """``GET /v1/jobs`` (kind filter: the registered kinds) and ``GET /v1/jobs/{id}/result``
    (response: the union of the kinds' results)."""
    r = APIRouter(prefix=V1, tags=["jobs"], **PROTECTED)
    KindFilter = Annotated[
        Literal[tuple(kinds.names())] | None,  # type: ignore[valid-type]
        Query(description="Only jobs of this kind. Example: sweep.", examples=["sweep"]),
    ]

    def list_jobs(
        store: StoreDep,
        user: UserDep,
        limit: Limit = 20,
        offset: Offset = 0,
        state: StateFilter = None,
        kind: KindFilter = None,
    ) -> JobPage:
        """The caller's jobs (an admin's: everybody's) of every state; filter by state and
        kind; page with limit and offset."""
        return job_page(store, limit, offset, state, kind, None if user.admin else user.name)

    r.add_api_route(
        JOBS,
        list_jobs,
        methods=["GET"],
        name="list_jobs",
        response_model=JobPage,
        responses={422: E422},
        summary="List jobs, newest first (paginated)",
    )
    r.add_api_route(
        JOB_RESULT,
        get_job_result,
        methods=["GET"],
        name="get_job_result",
        response_model=job_result_type(kinds),
        response_model_exclude_unset=True,
        responses={404: E404, 409: E409, 422: E422},
        summary="Result of a finished job",
    )
    return r
