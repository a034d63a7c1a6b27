"""Exception handlers: every error answers JSON ``{"detail": ...}`` with its status, never a
bare 500.

* 422: pydantic's validation errors in the user's terms (each names its field as sent, ranges
  carry units, unknown names get "did you mean", :mod:`.validation_errors`) and
  :class:`FieldProblem` (the service's own semantic checks);
* 401 + ``WWW-Authenticate`` :class:`Unauthorized` (no, a wrong or a revoked key);
* 404 :class:`NotFound`, 409 :class:`Conflict`, 503 + Retry-After :class:`Busy` (job queue
  full) and :class:`SyncBusy` (synchronous slots full), 504 :class:`SyncTimeout`;
* 429 + Retry-After :class:`RateLimited` (a key's submission rate) and its subclass
  ``TooManyJobs`` (a user's queued and running jobs);
* 503 + Retry-After for a job store error (with its first line as the reason);
* Starlette's HTTP errors as JSON, 405 with ``Allow`` listing every method of the path.
"""

from __future__ import annotations

import logging

import sqlalchemy as sa
from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from fastapi.routing import iter_route_contexts
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import compile_path

from dynamics import ParameterError

from .auth import Unauthorized
from .limits import SyncBusy, SyncTimeout
from .manager import Busy, Conflict, NotFound
from .quotas import RateLimited
from .validation_errors import explain_errors, json_error, request_schema

__all__ = ["FieldProblem", "param_problem", "install_exception_handlers"]

log = logging.getLogger("shimmy.service")


class FieldProblem(Exception):  # noqa: N818
    """A 422 raised by the service itself (semantic checks after pydantic)."""

    def __init__(self, loc: list, msg: str, type_: str) -> None:
        super().__init__(msg)
        self.loc, self.msg, self.type = loc, msg, type_


def param_problem(exc: ParameterError, model_fields: set[str]) -> FieldProblem:
    """The 422 of a :class:`ParameterError`: a request field, else a parameter override."""
    field = exc.field
    if field in model_fields or "." in field:
        loc = ["body", *field.split(".")]
    else:
        loc = ["body", "parameters", field]
    return FieldProblem(loc, exc.reason, "parameter")


def _field_name(loc: list) -> str:
    where = ("body", "query", "path", "header")
    parts = [str(p) for p in (loc[1:] if loc and loc[0] in where else loc)]
    return ".".join(parts) or (str(loc[0]) if loc else "")


def _entry(loc: list, msg: str, type_: str) -> dict:
    return {"loc": loc, "field": _field_name(loc), "msg": msg, "type": type_}


def _allowed_methods(request: Request) -> list[str]:
    """Every method of the request's path, over all routes (included routers' too)."""
    methods: set[str] = set()
    for route in iter_route_contexts(request.app.routes):
        regex, _, _ = compile_path(route.path)
        if regex.match(request.scope["path"]) and getattr(route, "methods", None):
            methods |= set(route.methods)
    return sorted(methods)


def _detail(status: int, text: str, retry_after: int | None = None) -> JSONResponse:
    headers = {"Retry-After": str(retry_after)} if retry_after is not None else None
    return JSONResponse(status_code=status, content={"detail": text}, headers=headers)


async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
    errors = list(exc.errors())
    bad_json = next((e for e in errors if e.get("type") == "json_invalid"), None)
    if bad_json is not None:
        loc = list(bad_json.get("loc", ()))
        pos = loc[1] if len(loc) > 1 and isinstance(loc[1], int) else None
        reason = str((bad_json.get("ctx") or {}).get("error", ""))
        detail = [json_error(await request.body(), pos, reason)]
        return JSONResponse(status_code=422, content={"detail": detail})
    route = request.scope.get("route")
    path = getattr(route, "path", request.url.path)
    doc = request.app.openapi()
    root = request_schema(doc, path, request.method)
    body = getattr(exc, "body", None)
    detail = explain_errors(errors, doc, root, body)
    return JSONResponse(status_code=422, content={"detail": detail})


async def _problem(request: Request, exc: FieldProblem) -> JSONResponse:
    return JSONResponse(status_code=422, content={"detail": [_entry(exc.loc, exc.msg, exc.type)]})


async def _unauthorized(request: Request, exc: Unauthorized) -> JSONResponse:
    return JSONResponse(
        status_code=401,
        content={"detail": exc.reason},
        headers={"WWW-Authenticate": exc.challenge},
    )


async def _rate_limited(request: Request, exc: RateLimited) -> JSONResponse:
    return _detail(429, str(exc), retry_after=exc.retry_after)


async def _not_found(request: Request, exc: NotFound) -> JSONResponse:
    return _detail(404, str(exc))


async def _conflict(request: Request, exc: Conflict) -> JSONResponse:
    return _detail(409, str(exc))


async def _busy(request: Request, exc: Busy) -> JSONResponse:
    return _detail(503, str(exc), retry_after=30)


async def _sync_busy(request: Request, exc: SyncBusy) -> JSONResponse:
    return _detail(503, str(exc), retry_after=2)


async def _sync_timeout(request: Request, exc: SyncTimeout) -> JSONResponse:
    return _detail(504, str(exc))


async def _store_error(request: Request, exc: sa.exc.SQLAlchemyError) -> JSONResponse:
    reason = str(getattr(exc, "orig", None) or exc).splitlines()[0][:300]
    log.error("job store error on %s %s: %s", request.method, request.url.path, reason)
    return _detail(503, f"the job store is unavailable: {reason}", retry_after=10)


async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
    headers = dict(getattr(exc, "headers", None) or {})
    if exc.status_code == 405:  # Allow: every method of the path, not only one route's
        headers["Allow"] = ", ".join(_allowed_methods(request))
    return JSONResponse(
        status_code=exc.status_code, content={"detail": str(exc.detail)}, headers=headers or None
    )


HANDLERS = {
    RequestValidationError: _validation,
    FieldProblem: _problem,
    Unauthorized: _unauthorized,
    RateLimited: _rate_limited,
    NotFound: _not_found,
    Conflict: _conflict,
    Busy: _busy,
    SyncBusy: _sync_busy,
    SyncTimeout: _sync_timeout,
    sa.exc.SQLAlchemyError: _store_error,
    StarletteHTTPException: _http,
}


def install_exception_handlers(app: FastAPI) -> None:
    """Register the handlers above on ``app``."""
    for exc_class, handler in HANDLERS.items():
        app.add_exception_handler(exc_class, handler)
