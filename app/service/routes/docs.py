"""``/docs`` (Swagger UI) and ``/redoc`` (ReDoc) from vendored assets: no CDN, so the API
reference renders without internet (FastAPI's "self-hosting JavaScript and CSS for docs"
recipe). The assets are under ``app/static/vendor/swagger-ui`` (swagger-ui-dist from npm) and
``app/static/vendor/redoc`` (redoc from npm), served by :mod:`app.web`'s static route."""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.openapi.docs import (
    get_redoc_html,
    get_swagger_ui_html,
    get_swagger_ui_oauth2_redirect_html,
)
from fastapi.responses import HTMLResponse

__all__ = ["router", "SWAGGER_JS", "SWAGGER_CSS", "REDOC_JS"]

router = APIRouter(include_in_schema=False)

_VENDOR = "/static/vendor"
SWAGGER_JS = f"{_VENDOR}/swagger-ui/swagger-ui-bundle.js"
SWAGGER_CSS = f"{_VENDOR}/swagger-ui/swagger-ui.css"
FAVICON = f"{_VENDOR}/swagger-ui/favicon-32x32.png"
REDOC_JS = f"{_VENDOR}/redoc/redoc.standalone.js"
OAUTH2_REDIRECT = "/docs/oauth2-redirect"
#: The docs pages load nothing from elsewhere (ReDoc's "powered by" logo points at a CDN).
CSP = (
    "default-src 'self'; script-src 'self' 'unsafe-inline'; style-src 'self' 'unsafe-inline'; "
    "img-src 'self' data:; worker-src 'self' blob:; connect-src 'self'; font-src 'self' data:"
)


def _local(resp: HTMLResponse) -> HTMLResponse:
    resp.headers["Content-Security-Policy"] = CSP
    return resp


@router.get("/docs", name="swagger_ui")
def swagger_ui(request: Request) -> HTMLResponse:
    """Swagger UI for the OpenAPI document, from local assets."""
    return _local(
        get_swagger_ui_html(
            openapi_url=request.app.openapi_url,
            title=f"{request.app.title} — API reference",
            oauth2_redirect_url=OAUTH2_REDIRECT,
            swagger_js_url=SWAGGER_JS,
            swagger_css_url=SWAGGER_CSS,
            swagger_favicon_url=FAVICON,
        )
    )


@router.get(OAUTH2_REDIRECT, name="swagger_ui_redirect")
def swagger_ui_redirect() -> HTMLResponse:
    return get_swagger_ui_oauth2_redirect_html()


@router.get("/redoc", name="redoc")
def redoc(request: Request) -> HTMLResponse:
    """ReDoc for the OpenAPI document, from local assets (no web fonts)."""
    return _local(
        get_redoc_html(
            openapi_url=request.app.openapi_url,
            title=f"{request.app.title} — ReDoc",
            redoc_js_url=REDOC_JS,
            redoc_favicon_url=FAVICON,
            with_google_fonts=False,
        )
    )
