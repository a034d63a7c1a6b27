"""Routes of the web form: ``GET /`` (the page) and ``GET /static/{path}`` (local assets).

The page is rendered from the body of the service's own ``GET /v1/models`` (requested
in-process through the ASGI app, so the form shows exactly what the API publishes), from the
request schemas of ``app.openapi()``, and from the app's routes (the paths the browser script
calls) and :data:`app.service.store.TERMINAL_STATES`. Everything the page loads is served here:
no CDN.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import httpx
from fastapi import APIRouter, FastAPI, Query, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import FileResponse, HTMLResponse
from fastapi.templating import Jinja2Templates
from starlette.exceptions import HTTPException as StarletteHTTPException

from app.service.deps import ServiceDep
from app.service.kind_registry import KindRegistry
from app.service.store import JOB_STATES, TERMINAL_STATES

from .forms import build_page

__all__ = ["router", "STATIC_DIR", "TEMPLATE_DIR", "CSP", "script_api"]

APP_DIR = Path(__file__).resolve().parent.parent
STATIC_DIR = APP_DIR / "static"
TEMPLATE_DIR = APP_DIR / "templates"

#: Only this origin: scripts, styles, data. Plotly sets inline styles on its SVG.
CSP = (
    "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
    "img-src 'self' data: blob:; font-src 'self'; connect-src 'self'; object-src 'none'; "
    "base-uri 'self'; form-action 'self'; frame-ancestors 'self'"
)

templates = Jinja2Templates(directory=str(TEMPLATE_DIR))
templates.env.filters["tojson_attr"] = lambda v: json.dumps(v, ensure_ascii=False)

router = APIRouter()


async def catalogue(request: Request) -> dict[str, Any]:
    """The body of ``GET /v1/models`` of this app (cached per app: models are fixed)."""
    app = request.app
    cached = getattr(app.state, "web_catalogue", None)
    if cached is not None:
        return cached
    transport = httpx.ASGITransport(app=app)
    async with httpx.AsyncClient(transport=transport, base_url="http://shimmy.local") as c:
        r = await c.get("/v1/models", headers={"accept": "application/json"})
    r.raise_for_status()
    body = r.json()
    app.state.web_catalogue = body
    return body


def script_api(app: FastAPI, kinds: KindRegistry) -> dict[str, Any]:
    """What the browser script calls, from the app's own routes: kind -> POST path, the job
    routes (``{job_id}`` standing for the id), the form's path, and the terminal job states."""

    def job(route: str) -> str:
        return app.url_path_for(route, job_id="{job_id}")

    return {
        "kinds": {k.name: app.url_path_for(k.operation_id) for k in kinds},
        "jobs": {
            "status": job("get_job"),
            "result": job("get_job_result"),
            "events": job("stream_job_events"),
            "cancel": job("cancel_job"),
            "report": job("get_job_report"),
            "fmu": job("get_job_fmu"),
        },
        "form": app.url_path_for("web_form"),
        "tyre": app.url_path_for("reduce_tyre"),
        "terminal_states": [s for s in JOB_STATES if s in TERMINAL_STATES],
    }


@router.get("/", response_class=HTMLResponse, name="web_form")
async def index(
    request: Request,
    service: ServiceDep,
    model: Annotated[str | None, Query(max_length=100)] = None,
    job: Annotated[str | None, Query(max_length=64)] = None,
) -> HTMLResponse:
    """The engineers' form. ``?job=ID`` loads that job (its result once finished)."""
    api = script_api(request.app, service.kinds)
    page = build_page(await catalogue(request), request.app.openapi(), api, model)
    page["job"] = job if job and job.isalnum() else None
    page["auth_mode"] = await run_in_threadpool(service.auth.mode)  # the key field's hint
    resp = templates.TemplateResponse(request, "index.html", page)
    resp.headers["Content-Security-Policy"] = CSP
    resp.headers["X-Content-Type-Options"] = "nosniff"
    resp.headers["Referrer-Policy"] = "same-origin"
    resp.headers["Cache-Control"] = "no-cache"
    return resp


_TYPES = {
    ".js": "text/javascript; charset=utf-8",
    ".css": "text/css; charset=utf-8",
    ".txt": "text/plain; charset=utf-8",
    ".svg": "image/svg+xml",
    ".png": "image/png",
    ".ico": "image/x-icon",
}


@router.get("/static/{path:path}", name="web_static")
def static(path: str) -> FileResponse:
    """A file under app/static (no directory listing, no path outside it)."""
    target = (STATIC_DIR / path).resolve()
    if not target.is_relative_to(STATIC_DIR) or not target.is_file() or path.startswith("."):
        raise StarletteHTTPException(status_code=404, detail=f"no static file {path!r}")
    media = _TYPES.get(target.suffix.lower(), "application/octet-stream")
    cache = "public, max-age=31536000, immutable" if "vendor" in target.parts else "no-cache"
    return FileResponse(
        target,
        media_type=media,
        headers={"Cache-Control": cache, "X-Content-Type-Options": "nosniff"},
    )
