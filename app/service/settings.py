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
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Settings"]


def _sync_limits(text: str | None) -> dict[str, int]:
    out: dict[str, int] = {}
    for item in (text or "").split(","):
        if not item.strip():
            continue
        name, _, value = item.partition("=")
        try:
            out[name.strip()] = int(value)
        except ValueError:
            raise ValueError(f"SHIMMY_SYNC_LIMITS: use kind=N,..., got {item!r}") from None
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

    def __post_init__(self) -> None:
        self.data_dir = Path(self.data_dir)

    @classmethod
    def from_env(cls, env: dict[str, str] | None = None, **overrides) -> Settings:
        e = os.environ if env is None else env
        kw: dict = {
            "data_dir": Path(e.get("SHIMMY_DATA_DIR", "data")),
            "database_url": e.get("DATABASE_URL") or None,
            "workers": int(e.get("SHIMMY_WORKERS", "1")),
            "sync_limits": _sync_limits(e.get("SHIMMY_SYNC_LIMITS")),
            "max_pending_jobs": int(e.get("SHIMMY_MAX_PENDING_JOBS", "200")),
            "cancel_grace_s": float(e.get("SHIMMY_CANCEL_GRACE_S", "10")),
            "sync_slots": int(e.get("SHIMMY_SYNC_SLOTS", "2")),
        }
        kw.update(overrides)
        return cls(**kw)

    @property
    def effective_database_url(self) -> str:
        """``database_url`` or the SQLite file under ``data_dir`` (created on demand)."""
        if self.database_url:
            url = self.database_url
            # Plain postgresql:// means psycopg 3 here (SQLAlchemy's default would be psycopg2).
            if url.startswith("postgresql://") or url.startswith("postgres://"):
                url = "postgresql+psycopg://" + url.split("://", 1)[1]
            return url
        self.data_dir.mkdir(parents=True, exist_ok=True)
        return f"sqlite:///{(self.data_dir / 'shimmy.db').resolve()}"

    def sync_limit(self, kind: str, default: int) -> int:
        return self.sync_limits.get(kind, default)
