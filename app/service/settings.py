"""Service settings, read from the environment (12-factor), with embedded defaults.

* ``SHIMMY_DATA_DIR`` (``./data``): data directory; the SQLite job store lives here.
* ``DATABASE_URL`` (``sqlite:///$SHIMMY_DATA_DIR/shimmy.db``): SQLAlchemy URL of the job
  store; ``postgresql://user:pass@host/db`` works (psycopg 3).
* ``SHIMMY_WORKERS`` (``1``): worker processes of the local process pool.
* ``SHIMMY_SYNC_LIMITS`` (kind defaults: sweep=32 cases, analysis=1 continuation):
  ``kind=N,...``, the largest cost answered synchronously; larger requests become jobs.
* ``SHIMMY_MAX_PENDING_JOBS`` (``200``): queued + running jobs accepted before 503.
* ``SHIMMY_CANCEL_GRACE_S`` (``10``): seconds a worker may take to stop on cancel before it
  is killed.
* ``SHIMMY_SYNC_SLOTS`` (``2``): synchronous computations run at once in the server process.
* ``SHIMMY_SYNC_QUEUE`` (``32``): synchronous requests that may wait for a slot; beyond
  slots + queue a synchronous request is answered 503 with Retry-After at once.
* ``SHIMMY_SYNC_TIMEOUT_S`` (``30``): bound on a synchronous answer (waiting for a slot
  included); past it the request is answered 504 with the reason and the computation stops at
  its next progress check.
* ``SHIMMY_JOB_TIMEOUT_S`` (``14400``): wall-time limit of one running job (0: none); a job
  past it is stopped (its worker process killed) and fails with type ``JobTimeout``. Applies to
  the default local process pool; an executor passed to ``create_app`` brings its own.
* ``SHIMMY_CASE_MAX_SECONDS`` (``20``): per-case wall-time cap handed to the simulator (each
  simulated stage of one case); a case past it is reported as a failed case with its reason.
* ``SHIMMY_MAX_BODY_BYTES`` (``4194304``): largest request body; larger ones are answered 413.
* ``SHIMMY_MIN_FREE_BYTES`` (``1048576``): free space the data directory must have at start-up.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from dynamics.errors import ShimmyError

__all__ = ["Settings", "ConfigError"]


class ConfigError(ShimmyError):
    """A setting of the environment or the data directory is unusable (``shimmy serve`` prints
    it as ``shimmy: error: ...`` and exits 2, no traceback)."""


def _num(e, name: str, default: str, conv: type) -> int | float:
    text = e.get(name, default)
    try:
        value = conv(text)
    except ValueError:
        kind = "an integer" if conv is int else "a number"
        raise ConfigError(f"{name} must be {kind}, got {text!r}") from None
    if not (value >= 0 and value < float("inf")):
        raise ConfigError(f"{name} must be a finite number >= 0, got {text!r}")
    return value


def _sync_limits(text: str | None) -> dict[str, int]:
    out: dict[str, int] = {}
    for item in (text or "").split(","):
        if not item.strip():
            continue
        name, _, value = item.partition("=")
        try:
            out[name.strip()] = int(value)
        except ValueError:
            raise ConfigError(f"SHIMMY_SYNC_LIMITS: use kind=N,..., got {item!r}") from None
    return out


@dataclass
class Settings:
    """Settings of one service instance; :meth:`from_env` reads the environment."""

    data_dir: Path = field(default_factory=lambda: Path("data"))
    database_url: str | None = None
    workers: int = 1
    sync_limits: dict[str, int] = field(default_factory=dict)
    max_pending_jobs: int = 200
    cancel_grace_s: float = 10.0
    sync_slots: int = 2
    max_body_bytes: int = 4 * 1024 * 1024
    sync_queue: int = 32
    sync_timeout_s: float = 30.0
    job_timeout_s: float = 4 * 3600.0
    case_max_seconds: float = 20.0
    min_free_bytes: int = 1024 * 1024

    def __post_init__(self) -> None:
        self.data_dir = Path(self.data_dir)

    @classmethod
    def from_env(cls, env: dict[str, str] | None = None, **overrides) -> Settings:
        e = os.environ if env is None else env
        kw: dict = {
            "data_dir": Path(e.get("SHIMMY_DATA_DIR", "data")),
            "database_url": e.get("DATABASE_URL") or None,
            "workers": _num(e, "SHIMMY_WORKERS", "1", int),
            "sync_limits": _sync_limits(e.get("SHIMMY_SYNC_LIMITS")),
            "max_pending_jobs": _num(e, "SHIMMY_MAX_PENDING_JOBS", "200", int),
            "cancel_grace_s": _num(e, "SHIMMY_CANCEL_GRACE_S", "10", float),
            "sync_slots": _num(e, "SHIMMY_SYNC_SLOTS", "2", int),
            "sync_queue": _num(e, "SHIMMY_SYNC_QUEUE", "32", int),
            "sync_timeout_s": _num(e, "SHIMMY_SYNC_TIMEOUT_S", "30", float),
            "job_timeout_s": _num(e, "SHIMMY_JOB_TIMEOUT_S", "14400", float),
            "case_max_seconds": _num(e, "SHIMMY_CASE_MAX_SECONDS", "20", float),
            "max_body_bytes": _num(e, "SHIMMY_MAX_BODY_BYTES", str(4 * 1024 * 1024), int),
            "min_free_bytes": _num(e, "SHIMMY_MIN_FREE_BYTES", str(1024 * 1024), int),
        }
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
        return self.sync_limits.get(kind, default)
