"""The shimmy HTTP service (FastAPI): models, sweeps, analyses, recommendations and jobs.

Entry points: :func:`create_app` (``create_app(settings=None, executor=None, kinds=None)``),
:class:`Settings`, the executor interface in :mod:`app.service.executors` and the job kind
registry in :mod:`app.service.kind_registry`. ``shimmy serve`` (app/commands/serve.py) runs it
with uvicorn.
HTTP and pydantic live here only; :mod:`dynamics` and :mod:`optimizer` know nothing of them.

Layout: :mod:`.app` (create_app), :mod:`.routes` (one router per resource), :mod:`.deps` (what
the handlers share, through ``Depends``), :mod:`.handlers` (exception handlers),
:mod:`.responses` (documented error answers, job status bodies), :mod:`.openapi` (the
document), :mod:`.schemas` (pydantic models, and the published docs of the result
dataclasses), :mod:`.settings`, :mod:`.validation_errors` (422 messages), the job machinery
(:mod:`.kind_registry`, :mod:`.kinds`, :mod:`.manager`, :mod:`.executors`, :mod:`.worker`,
:mod:`.store`, :mod:`.limits`, :mod:`.preflight`), access and limits (:mod:`.auth`,
:mod:`.users`, :mod:`.quotas`, :mod:`.http_server`) and the schema (:mod:`.tables`,
:mod:`.migrate` with ``migrations/``, :mod:`.backup`).
The names below are imported on first use, so that
``python -m app.service.settings`` does not load the app.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .app import create_app
    from .settings import Settings

__all__ = ["create_app", "Settings"]


def __getattr__(name: str) -> Any:
    if name == "create_app":
        from .app import create_app

        return create_app
    if name == "Settings":
        from .settings import Settings

        return Settings
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
