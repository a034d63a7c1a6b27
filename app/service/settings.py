"""Service settings, read from the environment (12-factor), with embedded defaults.

Each setting is declared once, as a field of :class:`Settings` made with :func:`setting`: its
name, environment variable, type, default and description. :meth:`Settings.from_env`, the list
below and README's settings table (``python -m app.service.settings --markdown``) are generated
from those fields.

Settings:

"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dynamics.errors import ShimmyError

__all__ = ["Settings", "ConfigError", "setting", "settings_table", "markdown_table"]


class ConfigError(ShimmyError):
    """A setting of the environment or the data directory is unusable (``shimmy serve`` prints
    it as ``shimmy: error: ...`` and exits 2, no traceback)."""


def _number(conv: type) -> Callable[[str, str], int | float]:
    """Parser of a finite number >= 0 of type ``conv`` (int or float)."""
    kind = "an integer" if conv is int else "a number"

    def parse(env: str, text: str) -> int | float:
        try:
            value = conv(text)
        except ValueError:
            raise ConfigError(f"{env} must be {kind}, got {text!r}") from None
        if not (value >= 0 and value < float("inf")):
            raise ConfigError(f"{env} must be a finite number >= 0, got {text!r}")
        return value

    return parse


def _sync_limits(env: str, text: str) -> dict[str, int]:
    """``kind=N,...`` -> {kind: N}."""
    out: dict[str, int] = {}
    for item in text.split(","):
        if not item.strip():
            continue
        name, _, value = item.partition("=")
        try:
            out[name.strip()] = int(value)
        except ValueError:
            raise ConfigError(f"{env}: use kind=N,..., got {item!r}") from None
    return out


def _flag(env: str, text: str) -> bool:
    """``1/true/yes/on`` or ``0/false/no/off`` (any case)."""
    t = text.strip().lower()
    if t in ("1", "true", "yes", "on"):
        return True
    if t in ("0", "false", "no", "off", ""):
        return False
    raise ConfigError(f"{env} must be 1 or 0 (true/false, yes/no), got {text!r}")


def _origins(env: str, text: str) -> tuple[str, ...]:
    """``https://a.example,http://localhost:3000`` (or ``*``) -> the tuple of origins."""
    out = tuple(o.strip().rstrip("/") for o in text.split(",") if o.strip())
    for o in out:
        scheme, sep, host = o.partition("://")
        if o != "*" and not (scheme in ("http", "https") and sep and host and "/" not in host):
            raise ConfigError(
                f"{env}: each origin is scheme://host[:port] (or *), got {o!r}; "
                "e.g. https://tools.example.org"
            )
    return out


def _text_or_none(env: str, text: str) -> str | None:  # noqa: ARG001
    return text or None


def _path(env: str, text: str) -> Path:  # noqa: ARG001
    return Path(text)


def _kind_defaults() -> str:
    """The built-in kinds' own sync/async lines (the default of SHIMMY_SYNC_LIMITS)."""
    from .kinds import load

    lines = [k for k in load() if not k.always_job]
    return ", ".join(f"{k.name}={k.sync_max_cost} {k.cost_unit.split(' ')[0]}" for k in lines)


def setting(
    env: str,
    default: Any,
    description: str,
    parse: Callable[[str, str], Any],
    shown: str | Callable[[], str] | None = None,
) -> Any:
    """A :class:`Settings` field read from environment variable ``env``.

    default: the value when ``env`` is unset (a dict or Path is copied per instance).
    parse(env, text) -> value, raising :class:`ConfigError`. shown: the default as documented
    when it is not the value itself (text, or a function giving the text).
    """
    meta = {"env": env, "description": description, "parse": parse, "shown": shown}
    if isinstance(default, (dict, Path)):
        return dataclasses.field(default_factory=lambda: type(default)(default), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


@dataclass
class Settings:
    """Settings of one service instance; :meth:`from_env` reads the environment."""

    data_dir: Path = setting(
        "SHIMMY_DATA_DIR", Path("data"), "data directory; the SQLite job store lives here", _path
    )
    database_url: str | None = setting(
        "DATABASE_URL",
        None,
        "SQLAlchemy URL of the job store; `postgresql://user:pass@host/db` works (psycopg 3)",
        _text_or_none,
        shown="sqlite:///$SHIMMY_DATA_DIR/shimmy.db",
    )
    workers: int = setting(
        "SHIMMY_WORKERS", 1, "worker processes of the local process pool", _number(int)
    )
    sync_limits: dict[str, int] = setting(
        "SHIMMY_SYNC_LIMITS",
        {},
        "`kind=N,...`: the largest cost answered synchronously; larger requests become jobs",
        _sync_limits,
        shown=_kind_defaults,
    )
    max_pending_jobs: int = setting(
        "SHIMMY_MAX_PENDING_JOBS",
        200,
        "queued + running jobs accepted before submissions answer 503",
        _number(int),
    )
    cancel_grace_s: float = setting(
        "SHIMMY_CANCEL_GRACE_S",
        10.0,
        "seconds a worker may take to stop on cancel before it is killed",
        _number(float),
    )
    sync_slots: int = setting(
        "SHIMMY_SYNC_SLOTS",
        2,
        "synchronous computations run at once in the server process",
        _number(int),
    )
    max_body_bytes: int = setting(
        "SHIMMY_MAX_BODY_BYTES",
        4 * 1024 * 1024,
        "largest request body (bytes); larger ones are answered 413",
        _number(int),
    )
    sync_queue: int = setting(
        "SHIMMY_SYNC_QUEUE",
        32,
        "synchronous requests that may wait for a slot; beyond slots + queue a synchronous "
        "request is answered 503 with Retry-After at once",
        _number(int),
    )
    sync_timeout_s: float = setting(
        "SHIMMY_SYNC_TIMEOUT_S",
        30.0,
        "bound on a synchronous answer (s, waiting for a slot included); past it the request is "
        "answered 504 with the reason and the computation stops at its next progress check",
        _number(float),
    )
    job_timeout_s: float = setting(
        "SHIMMY_JOB_TIMEOUT_S",
        4 * 3600.0,
        "wall-time limit of one running job (s; 0: none); a job past it is stopped (its worker "
        "process killed) and fails with type `JobTimeout`. Applies to the default local process "
        "pool; an executor passed to `create_app` brings its own",
        _number(float),
    )
    case_max_seconds: float = setting(
        "SHIMMY_CASE_MAX_SECONDS",
        20.0,
        "per-case wall-time cap handed to the simulator (s, each simulated stage of one case); a "
        "case past it is reported as a failed case with its reason",
        _number(float),
    )
    min_free_bytes: int = setting(
        "SHIMMY_MIN_FREE_BYTES",
        1024 * 1024,
        "free space (bytes) the data directory must have at start-up",
        _number(int),
    )
    allow_unauthenticated: bool = setting(
        "SHIMMY_ALLOW_UNAUTHENTICATED",
        False,
        "with no users defined, serve without API keys even on a non-loopback address (as "
        "`shimmy serve --allow-unauthenticated`); without it such a server refuses to start",
        _flag,
        shown="0",
    )
    max_user_jobs: int = setting(
        "SHIMMY_MAX_USER_JOBS",
        50,
        "queued + running jobs one user may have (0: no limit); beyond, submissions answer 429 "
        "with Retry-After",
        _number(int),
    )
    rate_limit_per_min: float = setting(
        "SHIMMY_RATE_LIMIT_PER_MIN",
        120.0,
        "submissions (POSTs that compute or queue work) per minute and API key, on average "
        "(0: no limit); beyond, 429 with Retry-After",
        _number(float),
    )
    rate_limit_burst: int = setting(
        "SHIMMY_RATE_LIMIT_BURST",
        30,
        "submissions one API key may make at once before the per-minute rate applies",
        _number(int),
    )
    cors_origins: tuple[str, ...] = setting(
        "SHIMMY_CORS_ORIGINS",
        (),
        "comma-separated origins (`https://host[:port]`, or `*`) whose pages may call the API "
        "from a browser; empty: CORS closed (only the service's own form)",
        _origins,
        shown="(none)",
    )
    limit_concurrency: int = setting(
        "SHIMMY_LIMIT_CONCURRENCY",
        100,
        "connections + requests in progress beyond which uvicorn answers 503 at once (0: no "
        "limit; every open event stream counts)",
        _number(int),
    )
    timeout_keep_alive_s: float = setting(
        "SHIMMY_TIMEOUT_KEEP_ALIVE_S",
        5.0,
        "seconds an idle keep-alive connection stays open",
        _number(float),
    )
    header_timeout_s: float = setting(
        "SHIMMY_HEADER_TIMEOUT_S",
        10.0,
        "seconds a client has to send a whole request (headers and body) from its first byte, "
        "or from connecting; past it the connection is answered 408 and closed (slowloris; 0: "
        "no limit)",
        _number(float),
    )

    def __post_init__(self) -> None:
        self.data_dir = Path(self.data_dir)

    @classmethod
    def from_env(cls, env: Mapping[str, str] | None = None, **overrides: Any) -> Settings:
        """Settings from ``env`` (default ``os.environ``); unset variables keep the defaults,
        ``overrides`` (field name -> value) win over both. Raises :class:`ConfigError`."""
        e = os.environ if env is None else env
        kw: dict[str, Any] = {}
        for f in dataclasses.fields(cls):
            text = e.get(f.metadata["env"])
            if text is not None:
                kw[f.name] = f.metadata["parse"](f.metadata["env"], text)
        kw.update(overrides)
        return cls(**kw)

    @property
    def effective_database_url(self) -> str:
        """``database_url`` or the SQLite file under ``data_dir`` (the directory is created by
        the start-up checks, :func:`app.service.preflight.check_store`)."""
        if self.database_url:
            url = self.database_url
            # Plain postgresql:// means psycopg 3 here (SQLAlchemy's default would be psycopg2).
            if url.startswith("postgresql://") or url.startswith("postgres://"):
                url = "postgresql+psycopg://" + url.split("://", 1)[1]
            return url
        return f"sqlite:///{(self.data_dir / 'shimmy.db').resolve()}"

    def sync_limit(self, kind: str, default: int) -> int:
        """The sync/async line of ``kind``: SHIMMY_SYNC_LIMITS, else the kind's ``default``."""
        return self.sync_limits.get(kind, default)


def _shown_default(f: dataclasses.Field, resolve: bool) -> str:
    shown = f.metadata["shown"]
    if callable(shown):
        return shown() if resolve else "the kinds' own (see `GET /v1/models`, limits)"
    if shown is not None:
        return shown
    value = f.default_factory() if f.default is dataclasses.MISSING else f.default  # type: ignore[misc]
    return f"{value:g}" if isinstance(value, float) else str(value)


def settings_table(resolve: bool = True) -> list[tuple[str, str, str, str]]:
    """(environment variable, field, default as text, description) per setting. resolve: ask the
    kind registry for defaults that come from it (else a pointer to where they are published)."""
    return [
        (f.metadata["env"], f.name, _shown_default(f, resolve), f.metadata["description"])
        for f in dataclasses.fields(Settings)
    ]


def markdown_table() -> str:
    """README's settings table."""
    rows = ["| variable | setting | default | meaning |", "| --- | --- | --- | --- |"]
    rows += [f"| `{e}` | `{n}` | `{d}` | {t} |" for e, n, d, t in settings_table()]
    return "\n".join(rows) + "\n"


__doc__ += "\n".join(  # the list of settings, generated from the fields
    f"* ``{e}`` (``{d}``): {t}." for e, _n, d, t in settings_table(resolve=False)
)


def main(argv: list[str] | None = None) -> int:
    """``python -m app.service.settings --markdown``: print README's settings table."""
    p = argparse.ArgumentParser(prog="python -m app.service.settings", description=main.__doc__)
    p.add_argument("--markdown", action="store_true", help="print the Markdown table")
    p.parse_args(argv)
    sys.stdout.write(markdown_table())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
