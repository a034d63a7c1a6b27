"""Backups of the job store: one format, a SQLite job store file at the store's schema revision.

* :func:`backup` of a SQLite store uses SQLite's online backup API (``sqlite3.Connection.backup``
  in one step: a consistent snapshot, taken while the server runs and writes; in WAL mode the
  writers are not blocked). A PostgreSQL store is copied table by table from one
  ``REPEATABLE READ`` read-only transaction (a consistent snapshot too) into a new SQLite file
  with the same schema revision. The copy is checked (``PRAGMA integrity_check``) and written
  under a temporary name, then renamed: ``FILE`` is either complete or absent.
* :func:`restore` copies a backup into the configured store (SQLite or PostgreSQL), migrating
  the backup's copy to the newest revision first. The store must have no jobs and no users
  (``replace=True`` deletes what it has); stop the server while restoring. A SQLite backup file
  can also be used directly as ``$SHIMMY_DATA_DIR/shimmy.db``.
"""

from __future__ import annotations

import os
import shutil
import sqlite3
import tempfile
import time
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

import sqlalchemy as sa

from .migrate import current_revision, target_metadata, upgrade
from .preflight import sqlite_path
from .settings import ConfigError
from .store import JobStore
from .tables import as_utc

__all__ = ["BackupInfo", "backup", "restore", "counts"]

_CHUNK = 1000


@dataclass(frozen=True)
class BackupInfo:
    """What a backup or restore copied: path, schema revision, rows per table, bytes, seconds."""

    path: Path
    revision: str | None
    rows: dict[str, int]
    size_bytes: int
    seconds: float

    def summary(self) -> str:
        rows = ", ".join(f"{n} {t.removeprefix('shimmy_')}" for t, n in self.rows.items())
        return (
            f"{self.path}: revision {self.revision}, {rows}; {self.size_bytes / 1024:.0f} KiB "
            f"in {self.seconds:.2f} s"
        )


def counts(conn: sa.Connection) -> dict[str, int]:
    """Rows per table of the schema (tables the database lacks are left out)."""
    have = set(sa.inspect(conn).get_table_names())
    return {
        t.name: int(conn.execute(sa.select(sa.func.count()).select_from(t)).scalar() or 0)
        for t in target_metadata().sorted_tables
        if t.name in have
    }


def _sqlite_engine(path: Path) -> sa.Engine:
    return sa.create_engine(f"sqlite:///{path}", connect_args={"timeout": 30})


def _check_file(path: Path) -> None:
    conn = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True)
    try:
        rows = conn.execute("PRAGMA integrity_check").fetchall()
    except sqlite3.DatabaseError as exc:
        raise ConfigError(f"{path} is not a usable SQLite job store: {exc}") from None
    finally:
        conn.close()
    if [r[0] for r in rows] != ["ok"]:
        raise ConfigError(f"{path} failed SQLite's integrity check: {rows[:3]}")


def _aware(row: dict) -> dict:
    """Naive datetimes (SQLite keeps no zone) as UTC, so PostgreSQL stores the same instant."""
    return {k: as_utc(v) if isinstance(v, datetime) else v for k, v in row.items()}


def _copy_rows(src: sa.Connection, dst: sa.Connection, tables: list[sa.Table]) -> dict[str, int]:
    """Copy every row of ``tables`` (in foreign-key order) from ``src`` to ``dst``."""
    out = {}
    for t in tables:
        n = 0
        result = src.execution_options(stream_results=True).execute(sa.select(t))
        while rows := result.fetchmany(_CHUNK):
            dst.execute(t.insert(), [_aware(dict(r._mapping)) for r in rows])
            n += len(rows)
        out[t.name] = n
    return out


def backup(store: JobStore, dest: Path) -> BackupInfo:
    """Write a consistent copy of ``store`` to ``dest`` (a new SQLite file; see the module
    docstring). Raises :class:`ConfigError` when ``dest`` exists or cannot be written."""
    t0 = time.monotonic()
    dest = Path(dest)
    if dest.exists():
        raise ConfigError(f"{dest} exists already: back up to a new file")
    dest.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        db = sqlite_path(store.url)
        if db is not None:
            src = sqlite3.connect(db, timeout=30)
            dst = sqlite3.connect(tmp)
            try:
                src.backup(dst)  # pages=-1: the whole database in one step, one snapshot
            finally:
                dst.close()
                src.close()
        else:
            _snapshot_into_sqlite(store, tmp)
        _check_file(tmp)
        eng = _sqlite_engine(tmp)
        try:
            with eng.connect() as conn:
                rev, rows = current_revision(conn), counts(conn)
        finally:
            eng.dispose()
        os.replace(tmp, dest)
    finally:
        tmp.unlink(missing_ok=True)
    return BackupInfo(dest, rev, rows, dest.stat().st_size, time.monotonic() - t0)


def _snapshot_into_sqlite(store: JobStore, tmp: Path) -> None:
    """A non-SQLite store: one read-only REPEATABLE READ transaction copied into ``tmp``."""
    eng = _sqlite_engine(tmp)
    try:
        with store.engine.connect() as probe:
            rev = current_revision(probe)
        if rev is None:
            raise ConfigError("the job store has no schema yet: nothing to back up")
        upgrade(eng, rev)  # the same schema revision as the source
        opts = {"isolation_level": "REPEATABLE READ", "postgresql_readonly": True}
        with store.engine.connect().execution_options(**opts) as src, eng.begin() as dst:
            with src.begin():
                if current_revision(src) != rev:
                    raise ConfigError("the job store was migrated during the backup; run it again")
                _copy_rows(src, dst, list(target_metadata().sorted_tables))
    finally:
        eng.dispose()


def restore(store: JobStore, source: Path, replace: bool = False) -> BackupInfo:
    """Copy the backup ``source`` into ``store`` (schema at head). Refuses a store that has
    jobs or users unless ``replace`` (then they are deleted first, in the same transaction)."""
    t0 = time.monotonic()
    source = Path(source)
    if not source.is_file():
        raise ConfigError(f"no backup file {source}")
    _check_file(source)
    with tempfile.TemporaryDirectory(prefix="shimmy-restore-") as d:
        work = Path(d) / "backup.db"
        shutil.copyfile(source, work)  # the backup itself stays as it was
        eng = _sqlite_engine(work)
        try:
            done = upgrade(eng)  # a backup of an older shimmy: migrated like a store
            tables = list(target_metadata().sorted_tables)
            with eng.connect() as src, store.engine.begin() as dst:
                have = {t: n for t, n in counts(dst).items() if n}
                if have and not replace:
                    raise ConfigError(
                        f"the job store is not empty ({have}); restore into an empty store, or "
                        "pass --replace to delete its contents first"
                    )
                for t in reversed(tables):
                    dst.execute(t.delete())
                rows = _copy_rows(src, dst, tables)
        finally:
            eng.dispose()
    return BackupInfo(source, done.after, rows, source.stat().st_size, time.monotonic() - t0)
