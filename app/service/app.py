"""The FastAPI application: ``create_app(settings=None, executor=None, kinds=None)``.

Routes (all under /v1 except /healthz; every operation has a named id and a tag):

========  ================================  ====================  ===========
method    path                              operation id          tag
========  ================================  ====================  ===========
GET       /v1/models                        list_models           models
GET       /v1/models/{model_name}           get_model             models
POST      /v1/sweeps                        create_sweep          sweeps
POST      /v1/analyses                      create_analysis       analyses
POST      /v1/recommendations               create_recommendation recommendations
GET       /v1/jobs                          list_jobs             jobs
GET       /v1/jobs/{job_id}                 get_job               jobs
GET       /v1/jobs/{job_id}/result          get_job_result        jobs
GET       /v1/jobs/{job_id}/events          stream_job_events     jobs
DELETE    /v1/jobs/{job_id}                 cancel_job            jobs
POST      /v1/jobs/{job_id}/resubmit        resubmit_job          jobs
GET       /healthz                          get_health            health
========  ================================  ====================  ===========

The POST routes are generated from the job kind registry: a kind appears when it is
registered (analysis and recommendation once their numerics exist).

Limits (settings in app/service/settings.py): request bodies over ``max_body_bytes`` answer
413; a synchronous request answers within ``sync_timeout_s`` (else 504, the computation is
stopped) and is refused with 503 + Retry-After when ``sync_slots`` computations run and
``sync_queue`` wait; job submissions beyond ``max_pending_jobs`` queued or running answer 503
+ Retry-After; a job running longer than ``job_timeout_s`` is stopped and fails (JobTimeout);
each simulated case has a wall-time cap of ``case_max_seconds``; a job store error answers 503
with its reason (never a bare 500). Start-up problems of the job store (read-only or full data
directory, damaged SQLite file) stop ``create_app`` with a :class:`ConfigError`.
"""

import asyncio
import importlib
import logging
from collections.abc import AsyncIterable
from contextlib import asynccontextmanager
from importlib import metadata
from typing import Annotated, Any, Literal, Union

import numpy as np
import sqlalchemy as sa
from fastapi import APIRouter, Body, Depends, FastAPI, Header, Path, Query, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.utils import get_openapi
from fastapi.responses import JSONResponse
from fastapi.sse import EventSourceResponse, ServerSentEvent
from pydantic import Field, create_model
from starlette.exceptions import HTTPException as StarletteHTTPException

from dynamics import ParameterError, ShimmyError, get_model, list_models

from . import kinds as builtin_kinds
from .executors import Executor, LocalProcessExecutor
from .jobs import JOB_STATES, TERMINAL_STATES, JobKind, KindRegistry
from .limits import BodyLimit, SyncBusy, SyncRunner, SyncTimeout, bind_options
from .manager import Busy, Conflict, JobManager, NotFound
from .preflight import check_store
from .results import apply_field_docs
from .schemas import (
    MAX_CASES,
    MAX_EXCITATIONS,
    OUT,
    ErrorResponse,
    Health,
    JobError,
    JobEvent,
    JobLinks,
    JobPage,
    JobStatus,
    Limits,
    ModelInfo,
    ModelList,
    ValidationErrorResponse,
    camel,
    dump_request,
)
from .settings import Settings
from .store import JobRecord, JobStore, NonFiniteResult, encode_json

__all__ = ["create_app", "FieldProblem"]

log = logging.getLogger("shimmy.service")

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

E404 = {"model": ErrorResponse, "description": "No such job or model."}
E409 = {"model": ErrorResponse, "description": "The job is not in a state that allows this."}
E422 = {
    "model": ValidationErrorResponse,
    "description": "Invalid request; each entry names its field.",
}
RETRY_AFTER = {
    "Retry-After": {
        "description": "Seconds to wait (integer). Example: 30.",
        "schema": {"type": "integer"},
    }
}
E503 = {
    "model": ErrorResponse,
    "headers": RETRY_AFTER,
    "description": (
        "Busy: too many jobs queued or running (max_pending_jobs), every synchronous slot busy "
        "with its waiting line full, or the job store unavailable; retry after Retry-After s."
    ),
}
E503_JOBS = {
    "model": ErrorResponse,
    "headers": RETRY_AFTER,
    "description": (
        "Too many jobs queued or running (max_pending_jobs), or the job store unavailable; retry "
        "after Retry-After s."
    ),
}
E504 = {
    "model": ErrorResponse,
    "description": (
        "The synchronous computation did not finish within sync_timeout_s and was stopped; send "
        "'Prefer: respond-async' to run it as a job."
    ),
}
E400 = {"model": ErrorResponse, "description": "The body could not be read (not UTF-8 JSON)."}
E413 = {
    "model": ErrorResponse,
    "description": "The body exceeds the size limit (max_body_bytes, default 4 MiB).",
}
LOCATION = {
    "Location": {
        "description": "URL of the job status: /v1/jobs/{id}.",
        "schema": {"type": "string"},
    }
}


class FieldProblem(Exception):  # noqa: N818
    """A 422 raised by the service itself (semantic checks after pydantic)."""

    def __init__(self, loc: list, msg: str, type_: str) -> None:
        super().__init__(msg)
        self.loc, self.msg, self.type = loc, msg, type_


def _field_name(loc: list) -> str:
    where = ("body", "query", "path", "header")
    parts = [str(p) for p in (loc[1:] if loc and loc[0] in where else loc)]
    return ".".join(parts) or (str(loc[0]) if loc else "")


def _clean_errors(errors: list[dict], model_names: set[str]) -> list[dict]:
    out = []
    for e in errors:
        loc = list(e.get("loc", ()))
        # drop the discriminator tag pydantic puts after "body" (the model name)
        if len(loc) > 1 and loc[0] == "body" and loc[1] in model_names:
            loc = [loc[0], *loc[2:]]
        if e.get("type") in ("union_tag_not_found", "union_tag_invalid") and "ctx" in e:
            disc = str(e["ctx"].get("discriminator", "")).strip("'")
            if disc:
                loc = [*loc, disc]
        out.append(
            {
                "loc": loc,
                "field": _field_name(loc),
                "msg": str(e.get("msg", "")),
                "type": str(e.get("type", "")),
            }
        )
    return out


def _param_problem(exc: ParameterError, model_fields: set[str]) -> FieldProblem:
    field = exc.field
    if field in model_fields or "." in field:
        loc = ["body", *field.split(".")]
    else:
        loc = ["body", "parameters", field]
    return FieldProblem(loc, exc.reason, "parameter")


def _links(job_id: str) -> JobLinks:
    base = f"/v1/jobs/{job_id}"
    return JobLinks(
        self=base, result=f"{base}/result", events=f"{base}/events", resubmit=f"{base}/resubmit"
    )


def job_status(rec: JobRecord) -> JobStatus:
    err = (
        JobError(type=rec.error_type or "Error", reason=rec.error_reason or "")
        if rec.error_reason
        else None
    )
    return JobStatus(
        id=rec.id,
        kind=rec.kind,
        state=rec.state,
        progress=rec.progress,
        cancel_requested=rec.cancel_requested,
        created_at=rec.created_at,
        started_at=rec.started_at,
        finished_at=rec.finished_at,
        updated_at=rec.updated_at,
        error=err,
        resubmitted_from=rec.resubmitted_from,
        resubmitted_as=rec.resubmitted_as,
        links=_links(rec.id),
    )


def _accepted(rec: JobRecord) -> JSONResponse:
    return JSONResponse(
        status_code=202,
        content=job_status(rec).model_dump(mode="json"),
        headers={"Location": f"/v1/jobs/{rec.id}"},
    )


def _version() -> str:
    try:
        return metadata.version("shimmy")
    except metadata.PackageNotFoundError:  # pragma: no cover
        return "0.0.0"


def _job_result_type(kinds: KindRegistry) -> Any:
    variants = []
    for k in kinds:
        variants.append(
            create_model(
                f"{camel(k.name)}JobResult",
                __config__=OUT,
                __doc__=f"Result of a finished {k.name} job, with the request it answers.",
                kind=(
                    Literal[k.name],
                    Field(description=f"Job kind. Example: {k.name!r}.", examples=[k.name]),
                ),
                job_id=(
                    str,
                    Field(
                        description="Job id (32 hex digits). Example: "
                        "3f2a9c0e1b2d4c5f8a6b7c8d9e0f1a2b."
                    ),
                ),
                request=(k.request_model, Field(description="The request the job ran.")),
                result=(k.result_schema, Field(description=f"The {k.name} result.")),
            )
        )
    if len(variants) == 1:
        return variants[0]
    return Annotated[Union[tuple(variants)], Field(discriminator="kind")]  # noqa: UP007


def _allowed_methods(app: FastAPI, request: Request) -> list[str]:
    from starlette.routing import Match

    methods: set[str] = set()
    for route in app.router.routes:
        match, _ = route.matches(request.scope)
        if match != Match.NONE and getattr(route, "methods", None):
            methods |= set(route.methods)
    return sorted(methods)


def _json_errors(schema: dict) -> None:
    """Error bodies are JSON on every route, also on the event stream route."""
    for ops in schema.get("paths", {}).values():
        for op in ops.values():
            for code, resp in op.get("responses", {}).items():
                content = resp.get("content", {})
                if code[:1] in "45" and "text/event-stream" in content:
                    content["application/json"] = content.pop("text/event-stream")


def _load_web(app: FastAPI) -> None:
    """The HTML form (a later issue) lives in app.web: its router, outside the OpenAPI."""
    try:
        mod = importlib.import_module("app.web")
    except ModuleNotFoundError as exc:
        if exc.name != "app.web":
            raise
        return
    router = getattr(mod, "router", None)
    if router is not None:
        app.include_router(router, include_in_schema=False)


def create_app(
    settings: Settings | None = None,
    executor: Executor | None = None,
    kinds: KindRegistry | None = None,
) -> FastAPI:
    """Build the service. settings: default from the environment. executor: where jobs run
    (default a :class:`LocalProcessExecutor` with ``settings.workers`` processes). kinds: job
    kind registry (default the built-in kinds that are available)."""
    settings = settings or Settings.from_env()
    kinds = (kinds if kinds is not None else builtin_kinds.load()).copy()
    store = JobStore(settings.effective_database_url)
    check_store(settings, store)  # ConfigError (a clear message) before anything starts
    executor = executor or LocalProcessExecutor(
        settings.workers, settings.cancel_grace_s, job_timeout_s=settings.job_timeout_s
    )
    run_options = {"case_max_seconds": settings.case_max_seconds}
    manager = JobManager(store, executor, kinds, settings.max_pending_jobs, run_options=run_options)
    sync = SyncRunner(settings.sync_slots, settings.sync_queue, settings.sync_timeout_s)
    model_names = set(list_models())
    sync_limits = {
        k.name: settings.sync_limit(k.name, k.sync_max_cost) for k in kinds if not k.always_job
    }

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        manager.notifier.bind(asyncio.get_running_loop())
        await run_in_threadpool(manager.start)
        try:
            yield
        finally:
            sync.shutdown()
            await run_in_threadpool(manager.stop)
            manager.notifier.bind(None)
            store.dispose()

    lines = "\n".join(
        f"* `{k.path}` ({k.name}): "
        + (
            "always a job (202)."
            if k.always_job
            else f"synchronous (200) up to {sync_limits[k.name]} {k.cost_unit}, else a job (202)."
        )
        for k in kinds
    )
    app = FastAPI(
        title="Shimmy design service",
        version=_version(),
        description=(
            "Shimmy (steering oscillation) analysis and steering design for vehicle engineers."
            "\n\nUnits at the edge: speeds in km/h, angles in degrees (parameters with an angle "
            "unit carry the suffix `_deg`, e.g. `caster_deg`), everything else SI. Parameter "
            "names, units, defaults and ranges: `GET /v1/models`.\n\nSynchronous or job:\n"
            f"{lines}\n\nAny request with the header `Prefer: respond-async` is queued as a "
            "job. A job answers `202 Accepted` with `Location: /v1/jobs/{id}`; follow it with "
            "`GET /v1/jobs/{id}/events` (server-sent events, resumable with `Last-Event-ID`) "
            "and fetch `GET /v1/jobs/{id}/result`. Jobs survive server restarts; a job that was "
            "running when the server stopped is `interrupted` and can be run again with "
            f"`POST /v1/jobs/{{id}}/resubmit`. Work cap: {MAX_CASES} cases per request."
        ),
        lifespan=lifespan,
        generate_unique_id_function=lambda route: route.name,
        separate_input_output_schemas=False,
        openapi_tags=[
            {
                "name": "models",
                "description": "Models, their parameters (units, ranges) and presets.",
            },
            {"name": "sweeps", "description": "Speed sweeps (amplitude vs speed)."},
            {"name": "analyses", "description": "Stability reports (bifurcation analysis)."},
            {"name": "recommendations", "description": "Design recommendations (optimizer)."},
            {"name": "jobs", "description": "Long computations: status, progress, results."},
            {"name": "health", "description": "Liveness and readiness."},
        ],
    )
    app.state.shimmy = manager
    app.state.settings = settings
    app.state.kinds = kinds
    app.state.sync = sync
    app.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)

    # ------------------------------------------------------------------ errors
    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        return JSONResponse(
            status_code=422, content={"detail": _clean_errors(list(exc.errors()), model_names)}
        )

    @app.exception_handler(FieldProblem)
    async def _problem(request: Request, exc: FieldProblem) -> JSONResponse:
        return JSONResponse(
            status_code=422,
            content={
                "detail": [
                    {
                        "loc": exc.loc,
                        "field": _field_name(exc.loc),
                        "msg": exc.msg,
                        "type": exc.type,
                    }
                ]
            },
        )

    @app.exception_handler(NotFound)
    async def _not_found(request: Request, exc: NotFound) -> JSONResponse:
        return JSONResponse(status_code=404, content={"detail": str(exc)})

    @app.exception_handler(Conflict)
    async def _conflict(request: Request, exc: Conflict) -> JSONResponse:
        return JSONResponse(status_code=409, content={"detail": str(exc)})

    @app.exception_handler(Busy)
    async def _busy(request: Request, exc: Busy) -> JSONResponse:
        return JSONResponse(
            status_code=503, content={"detail": str(exc)}, headers={"Retry-After": "30"}
        )

    @app.exception_handler(SyncBusy)
    async def _sync_busy(request: Request, exc: SyncBusy) -> JSONResponse:
        return JSONResponse(
            status_code=503, content={"detail": str(exc)}, headers={"Retry-After": "2"}
        )

    @app.exception_handler(SyncTimeout)
    async def _sync_timeout(request: Request, exc: SyncTimeout) -> JSONResponse:
        return JSONResponse(status_code=504, content={"detail": str(exc)})

    @app.exception_handler(sa.exc.SQLAlchemyError)
    async def _store_error(request: Request, exc: sa.exc.SQLAlchemyError) -> JSONResponse:
        reason = str(getattr(exc, "orig", None) or exc).splitlines()[0][:300]
        log.error("job store error on %s %s: %s", request.method, request.url.path, reason)
        return JSONResponse(
            status_code=503,
            headers={"Retry-After": "10"},
            content={"detail": f"the job store is unavailable: {reason}"},
        )

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        headers = dict(getattr(exc, "headers", None) or {})
        if exc.status_code == 405:  # Allow: every method of the path, not only one route's
            headers["Allow"] = ", ".join(_allowed_methods(app, request))
        return JSONResponse(
            status_code=exc.status_code,
            content={"detail": str(exc.detail)},
            headers=headers or None,
        )

    # ------------------------------------------------------------------ models
    v1 = APIRouter(prefix="/v1")

    case_cap = settings.case_max_seconds

    def _limits() -> Limits:
        return Limits(
            max_cases=MAX_CASES,
            max_excitations=MAX_EXCITATIONS,
            sync_max_cost=sync_limits,
            max_body_bytes=settings.max_body_bytes,
            max_pending_jobs=settings.max_pending_jobs,
            sync_timeout_s=settings.sync_timeout_s,
            job_timeout_s=settings.job_timeout_s,
            case_max_seconds=case_cap,
        )

    @v1.get(
        "/models",
        tags=["models"],
        name="list_models",
        response_model=ModelList,
        summary="List the models with their parameter schema and presets",
    )
    def list_models_route() -> ModelList:
        """Every model with its parameters (edge name, unit, default, range, description,
        group), presets, wheels and axles, and the work limits of this instance."""
        models = [ModelInfo.model_validate(get_model(n).info()) for n in sorted(model_names)]
        return ModelList(models=models, limits=_limits())

    @v1.get(
        "/models/{model_name}",
        tags=["models"],
        name="get_model",
        response_model=ModelInfo,
        responses={404: E404, 422: E422},
        summary="One model with its parameter schema",
    )
    def get_model_route(
        model_name: Annotated[
            str,
            Path(description="Model name. Example: dual_axle_9dof.", examples=["dual_axle_9dof"]),
        ],
    ) -> ModelInfo:
        if model_name not in model_names:
            raise NotFound(
                f"model {model_name!r} not found; available: {', '.join(sorted(model_names))}"
            )
        return ModelInfo.model_validate(get_model(model_name).info())

    # ------------------------------------------------------------------ kinds
    kind_router = APIRouter()
    for kind in kinds:
        _add_kind_route(kind_router, kind, manager, sync_limits, sync, run_options)

    # ------------------------------------------------------------------ jobs
    def existing_job(job_id: JobIdPath) -> JobRecord:
        return manager.get(job_id)

    JobResult = _job_result_type(kinds)
    kind_names = tuple(kinds.names())

    @v1.get(
        "/jobs",
        tags=["jobs"],
        name="list_jobs",
        response_model=JobPage,
        responses={422: E422},
        summary="List jobs, newest first (paginated)",
    )
    def list_jobs(
        limit: Annotated[
            int,
            Query(
                ge=1, le=200, description="Page size (count), 1 to 200. Example: 20.", examples=[20]
            ),
        ] = 20,
        offset: Annotated[
            int,
            Query(
                ge=0,
                le=10**9,
                description="Index of the first job (count). Example: 0.",
                examples=[0],
            ),
        ] = 0,
        state: Annotated[
            Literal[JOB_STATES] | None,
            Query(
                description=(  # type: ignore[valid-type]
                    "Only jobs in this state. Example: running."
                ),
                examples=["running"],
            ),
        ] = None,
        kind: Annotated[
            Literal[kind_names] | None,
            Query(
                description=(  # type: ignore[valid-type]
                    "Only jobs of this kind. Example: sweep."
                ),
                examples=["sweep"],
            ),
        ] = None,
    ) -> JobPage:
        """Jobs of every state; filter by state and kind; page with limit and offset."""
        recs, total = store.list(limit, offset, state, kind)
        nxt = offset + len(recs) if offset + len(recs) < total else None
        return JobPage(
            items=[job_status(r) for r in recs],
            total=total,
            limit=limit,
            offset=offset,
            next_offset=nxt,
        )

    @v1.get(
        "/jobs/{job_id}",
        tags=["jobs"],
        name="get_job",
        response_model=JobStatus,
        responses={404: E404, 422: E422},
        summary="Job status: state, progress, times, error",
    )
    def get_job(job: Annotated[JobRecord, Depends(existing_job)]) -> JobStatus:
        """State (queued, running, done, failed, cancelled, interrupted), progress 0–1,
        timestamps and, for failed/cancelled/interrupted jobs, the error with its reason."""
        return job_status(job)

    @v1.get(
        "/jobs/{job_id}/result",
        tags=["jobs"],
        name="get_job_result",
        response_model=JobResult,
        response_model_exclude_unset=True,
        responses={404: E404, 409: E409, 422: E422},
        summary="Result of a finished job",
    )
    def get_job_result(job: Annotated[JobRecord, Depends(existing_job)]) -> Any:
        """The result with the request it answers (409 until the job is done)."""
        if job.state != "done":
            why = f": {job.error_reason}" if job.error_reason else ""
            raise Conflict(
                f"job {job.id} is {job.state} (progress {job.progress:.0%}){why}; no result"
            )
        if job.kind not in kinds:
            raise Conflict(f"job kind {job.kind!r} is not available in this server")
        result = store.get_result(job.id)
        if result is None:  # cannot happen: result and state are written together
            raise Conflict(f"job {job.id} has no stored result")
        return {"kind": job.kind, "job_id": job.id, "request": job.request, "result": result}

    @v1.get(
        "/jobs/{job_id}/events",
        tags=["jobs"],
        name="stream_job_events",
        response_class=EventSourceResponse,
        responses={404: E404, 422: E422},
        summary="Progress as server-sent events (resumable)",
    )
    async def stream_job_events(
        job: Annotated[JobRecord, Depends(existing_job)],
        last_event_id: Annotated[
            int | None,
            Header(
                alias="Last-Event-ID",
                ge=0,
                description=(
                    "Resume after this event id (sent automatically by EventSource on reconnect). "
                    "Example: 7."
                ),
            ),
        ] = None,
        after: Annotated[
            int | None,
            Query(
                ge=0,
                description=(
                    "Same as Last-Event-ID, for clients that cannot set headers. Example: 7."
                ),
                examples=[7],
            ),
        ] = None,
    ) -> AsyncIterable[JobEvent]:
        """Events `state` and `progress`, each with `id:` = its per-job sequence number and
        data = a JobEvent (JSON). The history is replayed first (after Last-Event-ID), then new
        events as they happen; the stream ends after the terminal state event (done, failed,
        cancelled, interrupted). Idle streams get a comment ping every 15 s."""
        seq = max(last_event_id or 0, after or 0)
        ev = manager.notifier.subscribe(job.id)
        try:
            while True:
                ev.clear()
                rows = await run_in_threadpool(store.events_after, job.id, seq)
                for r in rows:
                    seq = r.seq
                    yield ServerSentEvent(
                        data=JobEvent(
                            seq=r.seq,
                            job_id=r.job_id,
                            type=r.type,
                            state=r.state,
                            progress=r.progress,
                            message=r.message,
                            at=r.at,
                        ),
                        event=r.type,
                        id=str(r.seq),
                    )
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

    @v1.delete(
        "/jobs/{job_id}",
        tags=["jobs"],
        name="cancel_job",
        status_code=202,
        response_model=JobStatus,
        responses={404: E404, 409: E409, 422: E422},
        summary="Cancel a queued or running job",
    )
    def cancel_job(job: Annotated[JobRecord, Depends(existing_job)]) -> JobStatus:
        """A queued job is cancelled at once; a running one stops at its next progress check
        (the worker is killed if it does not stop within the grace period). 409 if the job
        already finished."""
        return job_status(manager.cancel(job.id))

    @v1.post(
        "/jobs/{job_id}/resubmit",
        tags=["jobs"],
        name="resubmit_job",
        status_code=202,
        response_model=JobStatus,
        responses={202: {"headers": LOCATION}, 404: E404, 409: E409, 422: E422, 503: E503_JOBS},
        summary="Run an interrupted (or failed/cancelled) job again",
    )
    def resubmit_job(job: Annotated[JobRecord, Depends(existing_job)]) -> JSONResponse:
        """Queues a new job with the same kind and request and links the two
        (resubmitted_from / resubmitted_as). Idempotent: a job already resubmitted answers with
        the job that re-runs it."""
        rec, _created = manager.resubmit(job.id)
        return _accepted(rec)

    app.include_router(v1)
    app.include_router(kind_router)

    # ------------------------------------------------------------------ health
    @app.get(
        "/healthz",
        tags=["health"],
        name="get_health",
        response_model=Health,
        responses={503: {"model": Health, "description": "Database unreachable."}},
        summary="Liveness and readiness",
    )
    def get_health() -> Any:
        """ok with the executor state, or 503 when the database cannot be reached."""
        try:
            store.ping()
            db = "ok"
        except Exception as exc:
            db = f"error: {type(exc).__name__}: {exc}"[:500]
        body = Health(
            status="ok" if db == "ok" else "degraded",
            database=db,
            executor=manager.executor_info(),
            sync=sync.info(),
            kinds=kinds.names(),
            version=_version(),
        )
        if db != "ok":
            return JSONResponse(status_code=503, content=body.model_dump(mode="json"))
        return body

    _load_web(app)

    # ------------------------------------------------------------------ OpenAPI
    def custom_openapi() -> dict:
        if app.openapi_schema is None:
            schema = get_openapi(
                title=app.title,
                version=app.version,
                description=app.description,
                routes=app.routes,
                tags=app.openapi_tags,
                separate_input_output_schemas=False,
            )
            apply_field_docs(schema, [k.result_schema for k in kinds])
            _json_errors(schema)
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = custom_openapi  # type: ignore[method-assign]
    return app


def _add_kind_route(
    router: APIRouter,
    kind: JobKind,
    manager: JobManager,
    sync_limits: dict[str, int],
    sync: SyncRunner,
    run_options: dict[str, Any],
) -> None:
    RequestT = kind.request_model
    body_desc = f"The {kind.name} request; see the schema for units and ranges."

    def checked(body: Any) -> dict:
        if kind.check is not None:
            try:
                kind.check(body)
            except ParameterError as exc:
                raise _param_problem(exc, set(type(body).model_fields)) from None
        return dump_request(body)

    if kind.always_job:

        def submit_job(body: Annotated[RequestT, Body(description=body_desc)]) -> JSONResponse:
            return _accepted(manager.submit(kind.name, checked(body)))

        submit_job.__doc__ = kind.description + (
            "\n\nAlways a job: 202 Accepted, `Location: /v1/jobs/{id}`, body: the job status."
        )
        router.add_api_route(
            kind.path,
            submit_job,
            methods=["POST"],
            name=kind.operation_id,
            tags=[kind.tag],
            summary=kind.summary,
            status_code=202,
            response_model=JobStatus,
            responses={
                202: {"headers": LOCATION, "description": "Job queued."},
                400: E400,
                413: E413,
                422: E422,
                503: E503_JOBS,
            },
        )
        return

    limit = sync_limits[kind.name]
    run = bind_options(kind.run, run_options)

    def compute(request: dict, fields: set[str], cancel_check: Any) -> Any:
        """The synchronous computation (in a SyncRunner thread)."""
        try:
            result = run(request, lambda f: None, cancel_check)
            encode_json(result)  # NaN/inf never reach a response
            return result
        except ParameterError as exc:
            raise _param_problem(exc, fields) from None
        except NonFiniteResult as exc:
            raise FieldProblem(
                ["body"], f"computation failed: {exc}", "computation_failed"
            ) from None
        except (ShimmyError, ArithmeticError, np.linalg.LinAlgError) as exc:
            raise FieldProblem(
                ["body"], f"computation failed: {exc}", "computation_failed"
            ) from None

    async def submit(
        body: Annotated[RequestT, Body(description=body_desc)],
        prefer: Annotated[
            str | None,
            Header(
                description=(
                    "RFC 7240 preferences; `respond-async` queues a job whatever the size. "
                    "Example: respond-async."
                )
            ),
        ] = None,
    ) -> Any:
        request = checked(body)
        wants_async = prefer is not None and "respond-async" in prefer.lower()
        if kind.cost is not None and kind.cost(body) <= limit and not wants_async:
            fields = set(type(body).model_fields)
            return await sync.run(lambda cancel_check: compute(request, fields, cancel_check))
        return _accepted(await run_in_threadpool(manager.submit, kind.name, request))

    submit.__doc__ = kind.description + (
        f"\n\n**Synchronous or job:** requests of at most {limit} {kind.cost_unit} are answered "
        "synchronously: 200 with the result. Larger ones, or any request with "
        "`Prefer: respond-async`, are queued as a job: 202 Accepted, `Location: /v1/jobs/{id}`, "
        "body: the job status; the result is then at `GET /v1/jobs/{id}/result`. A synchronous "
        "answer takes at most the server's sync_timeout_s (see `GET /v1/models`, limits): past "
        "it, 504; when every synchronous slot is busy and the waiting line is full, 503 with "
        "Retry-After."
    )
    router.add_api_route(
        kind.path,
        submit,
        methods=["POST"],
        name=kind.operation_id,
        tags=[kind.tag],
        summary=kind.summary,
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
            503: E503,
            504: E504,
        },
    )
