"""``shimmy serve``: the HTTP service with embedded defaults (SQLite under ./data, local worker
processes). Settings come from the environment: DATABASE_URL, SHIMMY_DATA_DIR, SHIMMY_WORKERS,
SHIMMY_SYNC_LIMITS, ... (see app/service/settings.py).

Safe default: with no users (``shimmy users add NAME``) the server runs in single-user mode
without keys, and then binds loopback addresses only; a non-loopback ``--host`` needs users or
``--allow-unauthenticated`` (else: ``shimmy: error: ...``, exit 2). The start-up log says which
mode is in force. uvicorn's limits (connections, keep-alive, the request-read timeout) come from
the settings (:mod:`app.service.http_server`)."""

from __future__ import annotations

import argparse
import logging

__all__ = ["register", "cmd_serve", "auth_mode_line"]

log = logging.getLogger("shimmy.service")


def register(subparsers, add_common) -> None:  # noqa: ARG001  (no model options here)
    p = subparsers.add_parser(
        "serve",
        help="run the HTTP service (OpenAPI at /docs and /openapi.json)",
        description=(
            "Run the shimmy HTTP service with uvicorn. Without users (shimmy users add) it "
            "serves loopback only, unless --allow-unauthenticated."
        ),
    )
    p.add_argument("--host", default="127.0.0.1", help="interface to bind (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8000, help="TCP port (default 8000)")
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="job worker processes (default SHIMMY_WORKERS or 1)",
    )
    p.add_argument(
        "--allow-unauthenticated",
        action="store_true",
        default=None,
        help=(
            "with no users defined, serve a non-loopback address without API keys (anyone who "
            "reaches the port can read, cancel and submit every job); also "
            "SHIMMY_ALLOW_UNAUTHENTICATED=1"
        ),
    )
    p.add_argument(
        "--log-level", default="info", choices=["critical", "error", "warning", "info", "debug"]
    )
    p.set_defaults(func=cmd_serve)


def auth_mode_line(mode: str, users: int, host: str, port: int, loopback: bool) -> str:
    """The start-up log line that says which access mode is in force."""
    where = f"{host}:{port}"
    if mode == "keys":
        return f"access: API keys required ({users} active users); serving {where}"
    if loopback:
        return (
            f"access: single-user mode, no API keys (no users defined); serving loopback "
            f"{where} only. `shimmy users add NAME` turns keys on"
        )
    return (
        f"access: UNAUTHENTICATED on {where} (--allow-unauthenticated, no users defined): "
        "anyone who can reach this port can read, cancel and submit every job"
    )


def cmd_serve(args: argparse.Namespace) -> int:
    import uvicorn

    from app.service import Settings, create_app
    from app.service.http_server import is_loopback, uvicorn_options
    from app.service.settings import ConfigError

    logging.basicConfig(level=args.log_level.upper(), format="%(levelname)s %(name)s: %(message)s")
    overrides: dict = {} if args.workers is None else {"workers": args.workers}
    if args.allow_unauthenticated:
        overrides["allow_unauthenticated"] = True
    settings = Settings.from_env(**overrides)
    loopback = is_loopback(args.host)
    app = create_app(settings, open_without_users=loopback or settings.allow_unauthenticated)
    auth = app.state.service.auth
    mode, users = auth.mode(), auth.users.active_count()
    if mode == "locked":
        app.state.service.store.dispose()
        raise ConfigError(
            f"refusing to serve {args.host} without users: anyone who could reach it could read, "
            "cancel and submit every job. Add a user (`shimmy users add NAME [--admin]`, same "
            "SHIMMY_DATA_DIR / DATABASE_URL; it prints the API key), bind 127.0.0.1, or pass "
            "--allow-unauthenticated (SHIMMY_ALLOW_UNAUTHENTICATED=1) to run open on purpose"
        )
    log.warning(auth_mode_line(mode, users, args.host, args.port, loopback))
    server = uvicorn_options(settings)
    log.info(
        "http: limit_concurrency %s, keep-alive %g s, request-read timeout %g s, CORS %s",
        server["limit_concurrency"],
        server["timeout_keep_alive"],
        settings.header_timeout_s,
        ", ".join(settings.cors_origins) or "closed",
    )
    uvicorn.run(
        app,
        host=args.host,
        port=args.port,
        log_level=args.log_level,
        timeout_graceful_shutdown=5,
        **server,
    )
    return 0
