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
import time
from collections.abc import AsyncIterable
from datetime import UTC, datetime
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Depends, Header, Path, Query, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse
from fastapi.sse import EventSourceResponse, ServerSentEvent

from ..deps import JobDep, KindsDep, ManagerDep, StoreDep, SubmitterDep, UserDep, current_user
from ..kind_registry import KindRegistry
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
    JOB_REPORT,
    JOB_RESUBMIT,
    JOB_RESULT,
    JOBS,
    LOCATION,
    V1,
    accepted,
    job_status,
)
from ..schemas import JobEvent, JobPage, JobStatus, job_result_type
from ..store import JOB_STATES, TERMINAL_STATES, EventRecord, JobRecord, JobStore

__all__ = ["router", "registry_router"]

#: What every job route has: a caller (401 without a valid key where one is needed).
PROTECTED: dict[str, Any] = {"dependencies": [Depends(current_user)], "responses": {401: E401}}

router = APIRouter(prefix=V1, tags=["jobs"], **PROTECTED)

Limit = Annotated[
    int,
    Query(ge=1, le=200, description="Page size (count), 1 to 200.", examples=[20]),
]
Offset = Annotated[
    int,
    Query(ge=0, le=10**9, description="Index of the first job (count).", examples=[0]),
]
StateFilter = Annotated[
    Literal[JOB_STATES] | None,  # type: ignore[valid-type]
    Query(description="Only jobs in this state.", examples=["running"]),
]
LastEventId = Annotated[
    str | None,
    Header(
        alias="Last-Event-ID",
        pattern=r"^\s*[0-9]{1,12}\s*$",
        description=(
            "Resume after this event id: the id of the last event received, a decimal string "
            "(sent automatically by EventSource on reconnect)."
        ),
        examples=["7"],
    ),
]
After = Annotated[
    int | None,
    Query(
        ge=0,
        description="Same as Last-Event-ID, for clients that cannot set headers.",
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
    data = a JobEvent (JSON): progress events carry the phase (what is being done), the
    elapsed time and an estimate of the time left. The history is replayed first (after
    Last-Event-ID), then new events as they happen; while a job runs and nothing new happens,
    the latest progress is repeated every second with fresh times (`heartbeat`: true), so the
    stream is never silent for more than about 1 s. The stream ends after the terminal state
    event (done, failed, cancelled, interrupted)."""
    store = manager.store
    seq = max(int(last_event_id) if last_event_id else 0, after or 0)
    ev = manager.notifier.subscribe(job.id)
    last: JobEvent | None = None
    sent = time.monotonic()
    try:
        while True:
            ev.clear()
            rows = await run_in_threadpool(store.events_after, job.id, seq)
            cur = await run_in_threadpool(store.get, job.id) if rows else None
            for r in rows:
                seq = r.seq
                last = _event(r, cur.started_at if cur else None)
                yield ServerSentEvent(data=last, event=r.type, id=str(r.seq))
                sent = time.monotonic()
            if rows:
                continue
            cur = await run_in_threadpool(store.get, job.id)
            if cur is None or (cur.state in TERMINAL_STATES and seq >= cur.event_seq):
                return
            if cur.state == "running" and time.monotonic() - sent >= HEARTBEAT_S:
                beat = _heartbeat(last, cur, seq)
                yield ServerSentEvent(data=beat, event="progress", id=str(seq))
                sent = time.monotonic()
            try:
                await asyncio.wait_for(ev.wait(), HEARTBEAT_S / 2)
            except TimeoutError:
                pass
    finally:
        manager.notifier.unsubscribe(job.id, ev)


#: Longest silence of a running job's event stream (s): the latest progress is repeated then.
HEARTBEAT_S = 1.0


def _times(at: datetime, started: datetime | None, f: float) -> tuple[float | None, float | None]:
    """(elapsed_s, eta_s) at ``at`` for progress ``f`` of a job started at ``started``."""
    if started is None:
        return None, None
    elapsed = max(0.0, (at - started).total_seconds())
    eta = elapsed * (1.0 - f) / f if f >= 0.02 else None
    return elapsed, (max(0.0, eta) if eta is not None else None)


def _event(r: EventRecord, started: datetime | None, heartbeat: bool = False) -> JobEvent:
    """The JobEvent of a stored event (progress: its phase and times)."""
    progress = r.type == "progress"
    elapsed, eta = _times(r.at, started, r.progress) if progress else (None, None)
    return JobEvent(
        seq=r.seq,
        job_id=r.job_id,
        type=r.type,
        state=r.state,
        progress=r.progress,
        message=r.message,
        at=r.at,
        phase=r.message if progress else None,
        elapsed_s=elapsed,
        eta_s=eta,
        heartbeat=heartbeat,
    )


def _heartbeat(last: JobEvent | None, cur: JobRecord, seq: int) -> JobEvent:
    """The latest progress again, with the times of now."""
    phase = last.phase if last is not None else None
    now = EventRecord(cur.id, max(seq, 1), "progress", cur.state, cur.progress, phase, _utcnow())
    return _event(now, cur.started_at, heartbeat=True)


def _utcnow() -> datetime:
    return datetime.now(UTC)


ReportFormat = Annotated[
    Literal["html", "pdf"],
    Query(
        description="Report format: html (one self-contained page) or pdf.",
        examples=["pdf"],
    ),
]

_REPORT_MEDIA = {
    "text/html": {
        "schema": {
            "type": "string",
            "description": "A self-contained HTML page (figures embedded as PNG, 200 dpi).",
        }
    },
    "application/pdf": {
        "schema": {
            "type": "string",
            "format": "binary",
            "description": "A PDF (A4; figures as 200 dpi images with captions).",
        }
    },
}
_REPORT_RESPONSES: dict[int | str, dict[str, Any]] = {
    200: {"content": _REPORT_MEDIA, "description": "The design-review report."},
    404: E404,
    409: E409,
    422: E422,
}
_REPORT_DOC = (
    "The design-review report of a finished analysis or recommendation job: the vehicle "
    "variant (every parameter that differs from its preset), the model and its spec version, "
    "per adhesion case the bifurcation diagrams before and after, the fold curves with the "
    "design points, the amplitude curves and the table of recommended values with margins, "
    "coexistence intervals and max swing, the robust-design audit and calibration fit when "
    "present, the assumptions and known departures from the papers, the software version, job "
    "id and date. 409 until the job is done, or for a kind without a report."
)


async def _report(job: JobRecord, store: JobStore, fmt: str) -> Response:
    from app.report import FORMATS, REPORT_KINDS, render

    if job.state != "done":
        raise Conflict(f"job {job.id} is {job.state}; its report exists once it is done")
    if job.kind not in REPORT_KINDS:
        raise Conflict(f"{job.kind} jobs have no design-review report ({', '.join(REPORT_KINDS)})")
    result = await run_in_threadpool(store.get_result, job.id)
    if result is None:
        raise Conflict(f"job {job.id} has no stored result")
    cal_id = (job.request or {}).get("calibration_job_id")  # the caller could see it to name it
    cal = await run_in_threadpool(store.get_result, cal_id) if cal_id else None
    body = await run_in_threadpool(
        render, fmt, job.kind, job.request, result, job.id, job.finished_at, cal
    )
    name = f"shimmy-{job.kind}-{job.id}.{fmt}"
    return Response(
        body,
        media_type=FORMATS[fmt],
        headers={"Content-Disposition": f'attachment; filename="{name}"'},
    )


@router.get(
    JOB_REPORT,
    name="get_job_report",
    response_class=Response,
    responses=_REPORT_RESPONSES,
    summary="Design-review report (HTML or PDF)",
    description=_REPORT_DOC,
)
async def get_job_report(job: JobDep, store: StoreDep, format: ReportFormat = "html") -> Response:
    return await _report(job, store, format)


@router.get(
    JOB_REPORT + ".{fmt}",
    name="get_job_report_file",
    response_class=Response,
    responses=_REPORT_RESPONSES,
    summary="Design-review report as a file name (.html or .pdf)",
    description=_REPORT_DOC,
)
async def get_job_report_file(
    job: JobDep,
    store: StoreDep,
    fmt: Annotated[
        Literal["html", "pdf"],
        Path(description="File type: html or pdf.", examples=["pdf"]),
    ],
) -> Response:
    return await _report(job, store, fmt)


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
        Query(description="Only jobs of this kind.", examples=["sweep"]),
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
