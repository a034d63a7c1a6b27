"""``shimmy serve``: the HTTP service with embedded defaults (SQLite under ./data, local worker
processes). Settings come from the environment: DATABASE_URL, SHIMMY_DATA_DIR, SHIMMY_WORKERS,
SHIMMY_SYNC_LIMITS, ... (see app/service/settings.py)."""

from __future__ import annotations

import argparse

__all__ = ["register", "cmd_serve"]


def register(subparsers, add_common) -> None:  # noqa: ARG001  (no model options here)
    p = subparsers.add_parser(
        "serve",
        help="run the HTTP service (OpenAPI at /docs and /openapi.json)",
        description="Run the shimmy HTTP service with uvicorn.",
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
        "--log-level", default="info", choices=["critical", "error", "warning", "info", "debug"]
    )
    p.set_defaults(func=cmd_serve)


def cmd_serve(args: argparse.Namespace) -> int:
    import logging

    import uvicorn

    from app.service import Settings, create_app

    logging.basicConfig(level=args.log_level.upper(), format="%(levelname)s %(name)s: %(message)s")
    overrides = {} if args.workers is None else {"workers": args.workers}
    settings = Settings.from_env(**overrides)
    app = create_app(settings)
    uvicorn.run(
        app, host=args.host, port=args.port, log_level=args.log_level, timeout_graceful_shutdown=5
    )
    return 0
