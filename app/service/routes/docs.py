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


@router.get("/docs", name="swagger_ui")
def swagger_ui(request: Request) -> HTMLResponse:
    """Swagger UI for the OpenAPI document, from local assets."""
    return get_swagger_ui_html(
        openapi_url=request.app.openapi_url,
        title=f"{request.app.title} — API reference",
        oauth2_redirect_url=OAUTH2_REDIRECT,
        swagger_js_url=SWAGGER_JS,
        swagger_css_url=SWAGGER_CSS,
        swagger_favicon_url=FAVICON,
    )


@router.get(OAUTH2_REDIRECT, name="swagger_ui_redirect")
def swagger_ui_redirect() -> HTMLResponse:
    return get_swagger_ui_oauth2_redirect_html()


@router.get("/redoc", name="redoc")
def redoc(request: Request) -> HTMLResponse:
    """ReDoc for the OpenAPI document, from local assets (no web fonts)."""
    return get_redoc_html(
        openapi_url=request.app.openapi_url,
        title=f"{request.app.title} — ReDoc",
        redoc_js_url=REDOC_JS,
        redoc_favicon_url=FAVICON,
        with_google_fonts=False,
    )
