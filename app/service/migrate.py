"""Schema migrations of the job store with Alembic (SQLite and PostgreSQL).

:func:`upgrade` brings a database to the newest revision this code knows (``head``), in one
transaction: on SQLite under ``BEGIN IMMEDIATE`` (DDL included: a failed migration leaves the
file as it was, and two processes starting together migrate one after the other), on
PostgreSQL under a transaction-scoped advisory lock. It handles three cases:

* an empty database: every revision is applied;
* a database that shimmy created before migrations existed (the jobs tables, no
  ``alembic_version``): it is checked to be that schema (revision ``0001``), stamped, upgraded;
* a database at a revision this code does not know (written by a newer shimmy): nothing is
  touched and :class:`SchemaTooNew` (a :class:`ConfigError`) says so.

Revisions live in ``app/service/migrations/versions``; :func:`target_metadata` is the schema the
code expects at head (tests compare it with the migrated database).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import sqlalchemy as sa
from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory

from .settings import ConfigError
from .tables import metadata

__all__ = [
    "SchemaTooNew",
    "Migration",
    "MIGRATIONS_DIR",
    "LEGACY_REVISION",
    "alembic_config",
    "head_revision",
    "current_revision",
    "known_revisions",
    "target_metadata",
    "upgrade",
    "downgrade",
]

MIGRATIONS_DIR = Path(__file__).resolve().parent / "migrations"
#: The schema that ``metadata.create_all`` made before migrations existed.
LEGACY_REVISION = "0001"
_LEGACY_COLUMNS = {
    "shimmy_jobs": {
        "id",
        "kind",
        "state",
        "progress",
        "request",
        "created_at",
        "started_at",
        "finished_at",
        "updated_at",
        "cancel_requested",
        "error_reason",
        "error_type",
        "resubmitted_from",
        "resubmitted_as",
        "event_seq",
    },
    "shimmy_job_results": {"job_id", "result", "created_at"},
    "shimmy_job_events": {"job_id", "seq", "type", "state", "progress", "message", "at"},
}
# Alembic narrates every step at INFO; upgrade() logs one line of its own instead.
logging.getLogger("alembic").setLevel(logging.WARNING)
_PG_LOCK_ID = 0x5348494D4D59  # "SHIMMY": one migrator at a time per PostgreSQL database


class SchemaTooNew(ConfigError):
    """The database is at a schema revision this shimmy does not know (a newer version wrote
    it). Nothing was changed."""


@dataclass(frozen=True)
class Migration:
    """What :func:`upgrade` did: the revision before (None: empty database; ``legacy``: a
    pre-migration database stamped first) and after."""

    before: str | None
    after: str
    legacy: bool = False

    @property
    def changed(self) -> bool:
        return self.before != self.after


def alembic_config(connection: sa.Connection | None = None) -> Config:
    """Alembic's configuration for the migrations directory (no ini file); ``connection`` is
    the one the migrations run on."""
    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS_DIR))
    if connection is not None:
        cfg.attributes["connection"] = connection
    return cfg


def _script() -> ScriptDirectory:
    return ScriptDirectory.from_config(alembic_config())


def head_revision() -> str:
    """The newest revision this code knows."""
    head = _script().get_current_head()
    assert head is not None
    return head


def known_revisions() -> list[str]:
    """Every revision this code knows, oldest first."""
    return [s.revision for s in reversed(list(_script().walk_revisions()))]


def current_revision(connection: sa.Connection) -> str | None:
    """The database's revision (None: no ``alembic_version`` table or no row)."""
    return MigrationContext.configure(connection).get_current_revision()


def target_metadata() -> sa.MetaData:
    """The tables the code uses (:mod:`app.service.tables`): the schema at head."""
    return metadata


def _where(connection: sa.Connection) -> str:
    url = connection.engine.url
    return url.database if url.get_backend_name() == "sqlite" else url.render_as_string(True)


def _check_legacy(connection: sa.Connection, tables: set[str]) -> None:
    insp = sa.inspect(connection)
    for table, expected in _LEGACY_COLUMNS.items():
        if table not in tables:
            raise ConfigError(
                f"the job store {_where(connection)} has shimmy tables but no {table}; it is "
                "not a schema shimmy made: restore it from a backup"
            )
        have = {c["name"] for c in insp.get_columns(table)}
        if have != expected:
            extra, missing = sorted(have - expected), sorted(expected - have)
            raise ConfigError(
                f"the job store {_where(connection)} has no schema revision and its table "
                f"{table} does not match revision {LEGACY_REVISION} (extra columns {extra}, "
                f"missing {missing}); it was left untouched"
            )


def _lock(connection: sa.Connection) -> None:
    """Start the migration's transaction, exclusive against other migrators."""
    if connection.dialect.name == "sqlite":
        # pysqlite does not begin a transaction before DDL: begin one, taking the write lock.
        connection.exec_driver_sql("BEGIN IMMEDIATE")
    elif connection.dialect.name == "postgresql":
        connection.execute(sa.text("SELECT pg_advisory_xact_lock(:k)"), {"k": _PG_LOCK_ID})


def upgrade(engine: sa.Engine, to: str = "head") -> Migration:
    """Migrate the database of ``engine`` to revision ``to`` (see the module docstring).
    Raises :class:`SchemaTooNew` or :class:`ConfigError`; database errors propagate."""
    with engine.connect() as conn:
        _lock(conn)
        before = current_revision(conn)
        legacy = False
        if before is None:
            tables = set(sa.inspect(conn).get_table_names())
            if tables & set(_LEGACY_COLUMNS):
                _check_legacy(conn, tables)
                command.stamp(alembic_config(conn), LEGACY_REVISION)
                before, legacy = LEGACY_REVISION, True
        known = known_revisions()
        if before is not None and before not in known:
            raise SchemaTooNew(
                f"the job store {_where(conn)} is at schema revision {before!r}, newer than this "
                f"shimmy knows (its newest is {known[-1]!r}); it was left untouched: run the "
                "shimmy version that wrote it, or restore a backup made before that upgrade"
            )
        command.upgrade(alembic_config(conn), to)
        after = current_revision(conn)
        conn.commit()
    return Migration(before, after or "", legacy)


def downgrade(engine: sa.Engine, to: str) -> Migration:
    """Migrate back to revision ``to`` (for tests and for going back to an older shimmy after
    a backup; columns and tables of the newer revisions are dropped with their data)."""
    with engine.connect() as conn:
        _lock(conn)
        before = current_revision(conn)
        command.downgrade(alembic_config(conn), to)
        after = current_revision(conn)
        conn.commit()
    return Migration(before, after or "")
