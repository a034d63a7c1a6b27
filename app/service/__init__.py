"""The shimmy HTTP service (FastAPI): models, sweeps, analyses, recommendations and jobs.

Entry points: :func:`create_app` (``create_app(settings=None, executor=None, kinds=None)``),
:class:`Settings`, the executor interface in :mod:`app.service.executors` and the job kind
registry in :mod:`app.service.jobs`. ``shimmy serve`` (app/commands/serve.py) runs it with uvicorn.
HTTP and pydantic live here only; :mod:`dynamics` and :mod:`optimizer` know nothing of them.
"""

from .app import create_app
from .settings import Settings

__all__ = ["create_app", "Settings"]
