"""The FastAPI application: ``create_app(settings=None, executor=None, kinds=None)``.

Routes (all under /v1 except /healthz; every operation has a named id and a tag), one router
per resource in :mod:`app.service.routes`:

========  ================================  ====================  ===========
method    path                              operation id          tag
========  ================================  ====================  ===========
GET       /v1/models                        list_models           models
GET       /v1/models/{model_name}           get_model             models
POST      /v1/sweeps                        create_sweep          sweeps
POST      /v1/analyses                      create_analysis       analyses
POST      /v1/recommendations               create_recommendation recommendations
POST      /v1/maps                          create_map            maps
GET       /v1/jobs                          list_jobs             jobs
GET       /v1/jobs/{job_id}                 get_job               jobs
GET       /v1/jobs/{job_id}/result          get_job_result        jobs
GET       /v1/jobs/{job_id}/events          stream_job_events     jobs
DELETE    /v1/jobs/{job_id}                 cancel_job            jobs
POST      /v1/jobs/{job_id}/resubmit        resubmit_job          jobs
GET       /healthz                          get_health            health
GET       /v1/jobs/{job_id}/report          get_job_report        jobs
POST      /v1/exports/fmu                   create_fmu_export     exports
GET       /v1/jobs/{job_id}/fmu             get_job_fmu           exports
GET       /v1/jobs/{job_id}/export.zip      get_job_export_zip    exports
========  ================================  ====================  ===========

``/docs`` (Swagger UI) and ``/redoc`` are served from vendored assets (no CDN).

The POST routes are generated from the job kind registry: a kind appears when it is
registered (analysis and recommendation once their numerics exist). The web form
(:mod:`app.web`) adds ``GET /`` and ``/static/...`` outside the OpenAPI document.

Limits (settings in app/service/settings.py): request bodies over ``max_body_bytes`` answer
413; a synchronous request answers within ``sync_timeout_s`` (else 504, the computation is
stopped) and is refused with 503 + Retry-After when ``sync_slots`` computations run and
``sync_queue`` wait; job submissions beyond ``max_pending_jobs`` queued or running answer 503
+ Retry-After; a job running longer than ``job_timeout_s`` is stopped and fails (JobTimeout);
each simulated case has a wall-time cap of ``case_max_seconds``; a job store error answers 503
with its reason (never a bare 500). Start-up problems of the job store (read-only or full data
directory, damaged SQLite file, a schema newer than the code) stop ``create_app`` with a
:class:`ConfigError`; an older schema is migrated (:mod:`app.service.migrate`).

Access (:mod:`app.service.auth`): the job routes and the job kinds' POST routes need an API key
(``Authorization: Bearer KEY``) once users exist; jobs belong to their submitter, another user's
job answers 404, admins see every job. ``/v1/models``, ``/healthz``, the form and the docs are
public. A key's submissions are rate limited and a user's queued + running jobs bounded (429 +
Retry-After). CORS is closed unless ``cors_origins`` lists origins.
"""

from __future__ import annotations

import asyncio
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.concurrency import run_in_threadpool
from fastapi.middleware.cors import CORSMiddleware

from . import kinds as builtin_kinds
from .auth import Authenticator
from .deps import Service
from .executors import Executor, LocalProcessExecutor
from .handlers import FieldProblem, install_exception_handlers
from .kind_registry import KindRegistry
from .limits import BodyLimit, SyncRunner
from .manager import JobManager
from .openapi import TAGS, TITLE, description, install_openapi
from .preflight import check_store
from .quotas import SubmissionRate
from .routes import calibrations, docs, exports, health, jobs, models, tyres
from .routes import kinds as kind_routes
from .settings import Settings
from .store import JobStore
from .users import Users

__all__ = ["create_app", "FieldProblem"]


@asynccontextmanager
async def lifespan(app: FastAPI):
    """Start the job manager (jobs left by a previous run are recovered); stop it on exit."""
    service: Service = app.state.service
    service.manager.notifier.bind(asyncio.get_running_loop())
    await run_in_threadpool(service.manager.start)
    try:
        yield
    finally:
        service.sync.shutdown()
        await run_in_threadpool(service.manager.stop)
        service.manager.notifier.bind(None)
        service.store.dispose()


def _include_web(app: FastAPI) -> None:
    """The engineers' form (:mod:`app.web`): its router, outside the OpenAPI document."""
    from app.web import router

    app.include_router(router, include_in_schema=False)


def _cors(app: FastAPI, origins: tuple[str, ...]) -> None:
    """CORS for ``origins`` (none: no CORS headers at all, browsers keep other origins out)."""
    if origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=list(origins),
            allow_methods=["GET", "POST", "DELETE"],
            allow_headers=["Authorization", "Content-Type", "Prefer", "Last-Event-ID"],
            expose_headers=["Location", "Retry-After", "WWW-Authenticate"],
            allow_credentials=False,
            max_age=600,
        )


def create_app(
    settings: Settings | None = None,
    executor: Executor | None = None,
    kinds: KindRegistry | None = None,
    open_without_users: bool = True,
) -> FastAPI:
    """Build the service. settings: default from the environment. executor: where jobs run
    (default a :class:`LocalProcessExecutor` with ``settings.workers`` processes). kinds: job
    kind registry (default the built-in kinds that are available). open_without_users: with no
    users, serve the local user without keys (``shimmy serve`` passes False for a non-loopback
    bind without ``--allow-unauthenticated``; such an app answers 401 until a user exists)."""
    settings = settings or Settings.from_env()
    registry = (kinds if kinds is not None else builtin_kinds.load()).copy()
    store = JobStore(settings.effective_database_url)
    check_store(settings, store)  # ConfigError (a clear message) before anything starts
    executor = executor or LocalProcessExecutor(
        settings.workers, settings.cancel_grace_s, job_timeout_s=settings.job_timeout_s
    )
    run_options = {"case_max_seconds": settings.case_max_seconds}
    sync_limits = {
        k.name: settings.sync_limit(k.name, k.sync_max_cost) for k in registry if not k.always_job
    }
    service = Service(
        settings=settings,
        manager=JobManager(
            store,
            executor,
            registry,
            settings.max_pending_jobs,
            run_options=run_options,
            max_user_jobs=settings.max_user_jobs,
        ),
        kinds=registry,
        sync=SyncRunner(settings.sync_slots, settings.sync_queue, settings.sync_timeout_s),
        sync_limits=sync_limits,
        run_options=run_options,
        auth=Authenticator(Users(store.engine), open_without_users),
        rate=SubmissionRate(settings.rate_limit_per_min, settings.rate_limit_burst),
    )
    app = FastAPI(
        title=TITLE,
        version=health.version(),
        description=description(registry, sync_limits),
        lifespan=lifespan,
        generate_unique_id_function=lambda route: route.name,
        separate_input_output_schemas=False,
        openapi_tags=TAGS,
        docs_url=None,  # /docs and /redoc from vendored assets (routes/docs.py)
        redoc_url=None,
    )
    app.state.service = service
    app.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)
    _cors(app, settings.cors_origins)
    install_exception_handlers(app)
    app.include_router(models.router)
    app.include_router(jobs.registry_router(registry))
    app.include_router(jobs.router)
    app.include_router(kind_routes.kind_router(registry, sync_limits))
    app.include_router(calibrations.csv_router(registry))
    app.include_router(tyres.router)
    app.include_router(exports.router)
    app.include_router(health.router)
    app.include_router(docs.router)
    _include_web(app)
    install_openapi(app, registry)
    return app
