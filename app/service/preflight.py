"""Start-up checks of the job store: a clear :class:`ConfigError` instead of a traceback.

:func:`check_store` runs in :func:`~app.service.create_app`, before the server accepts
anything (``shimmy serve`` prints ``shimmy: error: <reason>`` and exits 2):

* the data directory can be created, is a directory, is writable (a probe file is written,
  fsynced and removed: catches read-only mounts, permissions, and a full disk) and has at least
  ``min_free_bytes`` free;
* an existing SQLite file is a SQLite database and passes ``PRAGMA quick_check``; it is opened
  **read-only** for that (immutable when there is no write-ahead log to replay), so a damaged
  file is left exactly as it was (never reset, never "repaired", no -wal/-shm files created
  beside it): the message says so and what to do;
* the schema is created or migrated to the newest revision (:mod:`app.service.migrate`; a
  database written by a newer shimmy is refused and left untouched); ``database or disk is
  full``, ``readonly database``, an unreachable PostgreSQL server ... are reported with the URL,
  without the password.
"""

from __future__ import annotations

import errno
import logging
import os
import sqlite3
from pathlib import Path

import sqlalchemy as sa

from .migrate import upgrade
from .settings import ConfigError, Settings
from .store import JobStore

__all__ = ["check_store", "sqlite_path"]

log = logging.getLogger("shimmy.service")

SQLITE_HEADER = b"SQLite format 3\x00"


def _size(n: int) -> str:
    return f"{n / 1024:.0f} KiB" if n < 1024**2 else f"{n / 1024**2:.1f} MiB"


def sqlite_path(url: str) -> Path | None:
    """File of a SQLite URL (None for other databases and in-memory SQLite)."""
    u = sa.engine.make_url(url)
    if u.get_backend_name() != "sqlite" or not u.database or u.database == ":memory:":
        return None
    return Path(u.database)


def _why(exc: OSError) -> str:
    if exc.errno == errno.EROFS:
        return "it is on a read-only file system"
    if exc.errno in (errno.EACCES, errno.EPERM):
        return "permission denied"
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return "no space left on the device (disk full)"
    return exc.strerror or str(exc)


def _check_dir(d: Path, min_free: int) -> None:
    hint = "set SHIMMY_DATA_DIR (or DATABASE_URL) to a writable directory"
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"cannot create the data directory {d}: {_why(exc)}; {hint}") from None
    if not d.is_dir():
        raise ConfigError(f"the data directory {d} is not a directory; {hint}")
    probe = d / f".shimmy-write-probe-{os.getpid()}"
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        try:
            os.write(fd, b"\0" * 4096)
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError as exc:
        raise ConfigError(f"the data directory {d} is not writable: {_why(exc)}; {hint}") from None
    finally:
        try:
            probe.unlink()
        except OSError:
            pass
    st = os.statvfs(d)
    free = st.f_bavail * st.f_frsize
    if free < min_free:
        raise ConfigError(
            f"the data directory {d} has only {_size(free)} free, less than the "
            f"{_size(min_free)} the job store needs (disk full?); free some space or set "
            "SHIMMY_DATA_DIR to another disk (SHIMMY_MIN_FREE_BYTES sets the minimum)"
        )


def _check_sqlite_file(db: Path) -> None:
    if not db.exists():
        return
    keep = (
        f"{db} was left untouched: move it away (the server then starts with an empty "
        "job store) or restore it from a backup, then start again"
    )
    try:
        with open(db, "rb") as f:
            head = f.read(len(SQLITE_HEADER))
    except OSError as exc:
        raise ConfigError(f"cannot read the job store {db}: {_why(exc)}") from None
    if head and head != SQLITE_HEADER:
        raise ConfigError(f"the job store {db} is not a SQLite database (bad header); {keep}")
    if not head:
        return  # an empty file is an empty database
    # Read-only. Without a write-ahead log to replay, also immutable: SQLite then creates no
    # -wal/-shm files beside it either. With one (after a crash), the log is part of the data.
    wal = db.with_name(db.name + "-wal")
    mode = "mode=ro" if wal.exists() and wal.stat().st_size > 0 else "mode=ro&immutable=1"
    try:
        conn = sqlite3.connect(f"{db.resolve().as_uri()}?{mode}", uri=True, timeout=30)
        try:
            rows = conn.execute("PRAGMA quick_check").fetchall()
        finally:
            conn.close()
    except sqlite3.DatabaseError as exc:
        raise ConfigError(f"the job store {db} is damaged ({exc}); {keep}") from None
    problems = [
        " ".join(r[0].replace("*** in database main ***", "").split()) for r in rows if r[0] != "ok"
    ]
    if problems:
        raise ConfigError(
            f"the job store {db} is damaged (SQLite quick_check: {'; '.join(problems[:3])}); {keep}"
        )


def check_store(settings: Settings, store: JobStore) -> None:
    """Run the checks above and create or migrate the schema; raise :class:`ConfigError` on a
    problem."""
    db = sqlite_path(store.url)
    if db is not None:
        _check_dir(db.parent, settings.min_free_bytes)
        _check_sqlite_file(db)
    try:
        done = upgrade(store.engine)
    except sa.exc.SQLAlchemyError as exc:
        where = db if db is not None else sa.engine.make_url(store.url).render_as_string(True)
        msg = str(getattr(exc, "orig", None) or exc).splitlines()[0]
        raise ConfigError(f"cannot open the job store {where}: {msg}") from None
    if done.changed:
        was = "empty" if done.before is None else f"at revision {done.before}"
        legacy = " (made before migrations existed)" if done.legacy else ""
        level = logging.INFO if done.before is None else logging.WARNING
        log.log(level, "job store schema migrated: it was %s%s, now %s", was, legacy, done.after)
