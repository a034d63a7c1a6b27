"""``shimmy users add|key|list|revoke``: the users of the service and their API keys, in the job
store the server uses (the same settings: ``SHIMMY_DATA_DIR``, ``DATABASE_URL``). Changes apply to
a running server at its next request."""

from __future__ import annotations

import argparse
import json
import sys

__all__ = ["register", "open_store"]


def open_store():
    """The configured job store, checked and migrated like the server's (ConfigError)."""
    from app.service.preflight import check_store
    from app.service.settings import Settings
    from app.service.store import JobStore

    settings = Settings.from_env()
    store = JobStore(settings.effective_database_url)
    check_store(settings, store)
    return store


def _users():
    from app.service.users import Users

    return Users(open_store().engine)


def _print_key(name: str, key: str, what: str) -> None:
    print(key)  # alone on stdout, for scripts: KEY=$(shimmy users add alice)
    print(
        f"shimmy: {what} for {name!r}; it is shown only now and stored only as a hash: keep it. "
        "Send it as `Authorization: Bearer KEY`.",
        file=sys.stderr,
    )


def cmd_add(args: argparse.Namespace) -> int:
    role = "admin" if args.admin else "engineer"
    _print_key(args.name, _users().add(args.name, role), f"{role} API key")
    return 0


def cmd_key(args: argparse.Namespace) -> int:
    _print_key(args.name, _users().new_key(args.name), "another API key")
    return 0


def cmd_list(args: argparse.Namespace) -> int:
    rows = _users().list()
    if args.json:
        out = [
            {
                "name": u.name,
                "role": u.role,
                "active": u.active,
                "created_at": u.created_at.isoformat(),
                "revoked_at": u.revoked_at.isoformat() if u.revoked_at else None,
                "keys": list(u.keys),
            }
            for u in rows
        ]
        json.dump(out, sys.stdout)
        sys.stdout.write("\n")
        return 0
    if not rows:
        print("no users: the server runs in single-user mode (loopback only)")
    for u in rows:
        state = "active" if u.active else f"revoked {u.revoked_at:%Y-%m-%d %H:%M}"
        keys = ", ".join(u.keys) or "no active key"
        print(f"{u.name:<24} {u.role:<9} {state:<22} keys: {keys}")
    return 0


def cmd_revoke(args: argparse.Namespace) -> int:
    n = _users().revoke(args.name, args.key)
    what = f"key {args.key} of {args.name!r}" if args.key else f"user {args.name!r}"
    print(f"revoked {what} ({n} key{'s' if n != 1 else ''})")
    return 0


def register(subparsers, add_common) -> None:  # noqa: ARG001  (no model options here)
    p = subparsers.add_parser(
        "users",
        help="users of the service and their API keys",
        description=(
            "Manage the service's users (roles: engineer sees their own jobs, admin sees all) "
            "and API keys, in the job store of SHIMMY_DATA_DIR / DATABASE_URL. Without users "
            "the server runs in single-user mode, on loopback only."
        ),
    )
    sub = p.add_subparsers(dest="users_command", required=True)
    a = sub.add_parser("add", help="add a user and print their first API key (once)")
    a.add_argument("name", help="user name (letters, digits, . _ @ -)")
    a.add_argument("--admin", action="store_true", help="role admin (sees every job)")
    a.set_defaults(func=cmd_add)
    k = sub.add_parser("key", help="print another API key for an active user (key rotation)")
    k.add_argument("name")
    k.set_defaults(func=cmd_key)
    ls = sub.add_parser("list", help="users, roles and the ids of their active keys")
    ls.add_argument("--json", action="store_true", help="print one JSON list")
    ls.set_defaults(func=cmd_list)
    r = sub.add_parser("revoke", help="revoke a user (all keys) or one key")
    r.add_argument("name")
    r.add_argument("--key", metavar="ID", help="revoke only this key id (see users list)")
    r.set_defaults(func=cmd_revoke)
