"""``shimmy db status|upgrade|backup|restore``: the job store's schema revision, its migration,
and backups (see :mod:`app.service.backup`). Uses the server's settings (``SHIMMY_DATA_DIR``,
``DATABASE_URL``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from app.commands.users import open_store

__all__ = ["register"]


def _store_without_migrating():
    from app.service.settings import Settings
    from app.service.store import JobStore

    return JobStore(Settings.from_env().effective_database_url)


def cmd_status(args: argparse.Namespace) -> int:  # noqa: ARG001
    import sqlalchemy as sa

    from app.service.backup import counts
    from app.service.migrate import current_revision, head_revision

    store = _store_without_migrating()
    try:
        with store.engine.connect() as conn:
            rev, rows = current_revision(conn), counts(conn)
    finally:
        store.dispose()
    head = head_revision()
    print(f"job store: {sa.engine.make_url(store.url).render_as_string(hide_password=True)}")
    print(f"schema revision: {rev or '(none)'}; this shimmy's newest: {head}")
    print("rows: " + (", ".join(f"{t}={n}" for t, n in rows.items()) or "(no tables)"))
    return 0


def cmd_upgrade(args: argparse.Namespace) -> int:  # noqa: ARG001
    from app.service.migrate import head_revision

    open_store().dispose()  # the start-up checks migrate (or refuse a newer schema)
    print(f"job store at schema revision {head_revision()}")
    return 0


def cmd_backup(args: argparse.Namespace) -> int:
    from app.service.backup import backup

    store = open_store()
    try:
        print("backup: " + backup(store, Path(args.file)).summary())
    finally:
        store.dispose()
    return 0


def cmd_restore(args: argparse.Namespace) -> int:
    from app.service.backup import restore

    store = open_store()
    try:
        print("restored: " + restore(store, Path(args.file), replace=args.replace).summary())
    finally:
        store.dispose()
    return 0


def register(subparsers, add_common) -> None:  # noqa: ARG001  (no model options here)
    p = subparsers.add_parser(
        "db",
        help="job store: schema revision, migration, backup and restore",
        description="The job store of SHIMMY_DATA_DIR / DATABASE_URL.",
    )
    sub = p.add_subparsers(dest="db_command", required=True)
    sub.add_parser("status", help="schema revision and rows per table").set_defaults(
        func=cmd_status
    )
    sub.add_parser(
        "upgrade", help="migrate the schema to this shimmy's newest revision"
    ).set_defaults(func=cmd_upgrade)
    b = sub.add_parser(
        "backup",
        help="online, consistent copy into a new SQLite file (safe while the server runs)",
    )
    b.add_argument("file", help="the backup file to write (must not exist)")
    b.set_defaults(func=cmd_backup)
    r = sub.add_parser("restore", help="copy a backup into the job store (stop the server first)")
    r.add_argument("file", help="a file written by shimmy db backup")
    r.add_argument("--replace", action="store_true", help="delete the store's jobs and users first")
    r.set_defaults(func=cmd_restore)
