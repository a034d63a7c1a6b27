"""Users and their API keys, in the job store (tables ``shimmy_users`` and ``shimmy_api_keys``).

A user has a unique name (kept after revocation, so a name never passes to someone else) and a
role: ``engineer`` (sees and manages their own jobs) or ``admin`` (every job). A key looks like
``shimmy_<id>_<secret>``: ``id`` (12 hex digits) names the key row, ``secret`` (32 random bytes,
URL-safe base64) is stored only as a salted scrypt hash (``scrypt$n$r$p$salt$hash``, per-key
random salt), so the store never holds a usable key. A key is shown once, when it is made.
"""

from __future__ import annotations

import base64
import hashlib
import hmac
import re
import secrets
from dataclasses import dataclass
from datetime import UTC, datetime

import sqlalchemy as sa
from sqlalchemy.engine import Engine

from dynamics.errors import ShimmyError

from .tables import api_keys, as_utc, users

__all__ = [
    "ROLES",
    "UserError",
    "UserRecord",
    "KeyRow",
    "Users",
    "make_key",
    "split_key",
    "hash_secret",
    "verify_secret",
]

ROLES = ("engineer", "admin")
NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._@-]{0,63}$")
KEY_RE = re.compile(r"^shimmy_([0-9a-f]{12})_([A-Za-z0-9_-]{43})$")
# scrypt cost: 16 MiB and about 0.05-0.2 s per hash here; verified keys are cached by the
# authenticator, so this is paid once per key and server process (and on every wrong secret).
SCRYPT_N, SCRYPT_R, SCRYPT_P = 2**14, 8, 1


class UserError(ShimmyError):
    """A user command that cannot be carried out (unknown or duplicate name, bad role)."""


@dataclass(frozen=True)
class UserRecord:
    """A user: name, role, when made and revoked (None: active), ids of the active keys."""

    name: str
    role: str
    created_at: datetime
    revoked_at: datetime | None
    keys: tuple[str, ...]

    @property
    def active(self) -> bool:
        return self.revoked_at is None


@dataclass(frozen=True)
class KeyRow:
    """An active key of an active user, as the authenticator needs it."""

    key_id: str
    user: str
    role: str
    hash: str


def _b64(b: bytes) -> str:
    return base64.urlsafe_b64encode(b).decode().rstrip("=")


def _unb64(s: str) -> bytes:
    return base64.urlsafe_b64decode(s + "=" * (-len(s) % 4))


def hash_secret(secret: str, salt: bytes | None = None) -> str:
    """``scrypt$n$r$p$salt$hash`` of ``secret`` (a fresh 16-byte salt unless given)."""
    salt = salt if salt is not None else secrets.token_bytes(16)
    dk = hashlib.scrypt(
        secret.encode(), salt=salt, n=SCRYPT_N, r=SCRYPT_R, p=SCRYPT_P, dklen=32, maxmem=64 << 20
    )
    return f"scrypt${SCRYPT_N}${SCRYPT_R}${SCRYPT_P}${_b64(salt)}${_b64(dk)}"


def verify_secret(secret: str, stored: str) -> bool:
    """Whether ``secret`` matches a :func:`hash_secret` string (constant-time comparison)."""
    try:
        algo, n, r, p, salt, want = stored.split("$")
        if algo != "scrypt":
            return False
        dk = hashlib.scrypt(
            secret.encode(),
            salt=_unb64(salt),
            n=int(n),
            r=int(r),
            p=int(p),
            dklen=len(_unb64(want)),
            maxmem=64 << 20,
        )
    except (ValueError, TypeError):
        return False
    return hmac.compare_digest(dk, _unb64(want))


def make_key() -> tuple[str, str, str]:
    """A new key: (key id, secret, the key as given to the user)."""
    key_id = secrets.token_hex(6)
    secret = secrets.token_urlsafe(32)
    return key_id, secret, f"shimmy_{key_id}_{secret}"


def split_key(key: str) -> tuple[str, str] | None:
    """(key id, secret) of a well-formed key, else None."""
    m = KEY_RE.match(key.strip())
    return (m.group(1), m.group(2)) if m else None


def _now() -> datetime:
    return datetime.now(UTC)


class Users:
    """Users and keys of one job store (``engine``: the store's engine, schema at head)."""

    def __init__(self, engine: Engine) -> None:
        self.engine = engine

    def _new_key(self, conn: sa.Connection, name: str) -> str:
        key_id, secret, key = make_key()
        conn.execute(
            api_keys.insert().values(
                id=key_id, user_name=name, hash=hash_secret(secret), created_at=_now()
            )
        )
        return key

    def add(self, name: str, role: str = "engineer") -> str:
        """Make user ``name`` with ``role`` and a first key; returns the key (shown once)."""
        if not NAME_RE.match(name):
            raise UserError(
                f"user name {name!r}: use 1 to 64 letters, digits and . _ @ -, starting with a "
                "letter or digit"
            )
        if role not in ROLES:
            raise UserError(f"role {role!r}: use one of {', '.join(ROLES)}")
        with self.engine.begin() as conn:
            if conn.execute(sa.select(users.c.name).where(users.c.name == name)).first():
                raise UserError(
                    f"user {name!r} exists already (names are never reused, revoked or not); "
                    f"`shimmy users key {name}` makes another key for an active user"
                )
            conn.execute(users.insert().values(name=name, role=role, created_at=_now()))
            return self._new_key(conn, name)

    def new_key(self, name: str) -> str:
        """Another key for the active user ``name`` (e.g. to rotate keys); returns it."""
        with self.engine.begin() as conn:
            row = conn.execute(sa.select(users).where(users.c.name == name)).first()
            if row is None or row.revoked_at is not None:
                raise UserError(f"no active user {name!r}")
            return self._new_key(conn, name)

    def revoke(self, name: str, key_id: str | None = None) -> int:
        """Revoke user ``name`` and all their keys, or only key ``key_id`` of theirs; the
        number of keys revoked. Requests with those keys answer 401 from then on."""
        now = _now()
        with self.engine.begin() as conn:
            row = conn.execute(sa.select(users).where(users.c.name == name)).first()
            if row is None:
                raise UserError(f"no user {name!r}")
            cond = [api_keys.c.user_name == name, api_keys.c.revoked_at.is_(None)]
            if key_id is not None:
                cond.append(api_keys.c.id == key_id)
            n = conn.execute(api_keys.update().where(*cond).values(revoked_at=now)).rowcount
            if key_id is not None and n == 0:
                raise UserError(f"user {name!r} has no active key {key_id!r}")
            if key_id is None and row.revoked_at is None:
                conn.execute(users.update().where(users.c.name == name).values(revoked_at=now))
            return int(n)

    def list(self) -> list[UserRecord]:
        """Every user, revoked ones too, by name."""
        with self.engine.connect() as conn:
            rows = conn.execute(sa.select(users).order_by(users.c.name)).all()
            keys = conn.execute(
                sa.select(api_keys.c.id, api_keys.c.user_name)
                .where(api_keys.c.revoked_at.is_(None))
                .order_by(api_keys.c.created_at)
            ).all()
        by_user: dict[str, list[str]] = {}
        for k in keys:
            by_user.setdefault(k.user_name, []).append(k.id)
        return [
            UserRecord(
                r.name,
                r.role,
                as_utc(r.created_at),
                as_utc(r.revoked_at),
                tuple(by_user.get(r.name, ())),
            )
            for r in rows
        ]

    def active_count(self) -> int:
        """Active users (with at least one active key): 0 means single-user mode."""
        with self.engine.connect() as conn:
            return int(
                conn.execute(
                    sa.select(sa.func.count(sa.distinct(users.c.name)))
                    .select_from(users.join(api_keys, api_keys.c.user_name == users.c.name))
                    .where(users.c.revoked_at.is_(None), api_keys.c.revoked_at.is_(None))
                ).scalar()
                or 0
            )

    def lookup(self, key_id: str) -> KeyRow | None:
        """The active key ``key_id`` of an active user, else None."""
        with self.engine.connect() as conn:
            row = conn.execute(
                sa.select(api_keys.c.id, api_keys.c.hash, users.c.name, users.c.role)
                .select_from(api_keys.join(users, api_keys.c.user_name == users.c.name))
                .where(
                    api_keys.c.id == key_id,
                    api_keys.c.revoked_at.is_(None),
                    users.c.revoked_at.is_(None),
                )
            ).first()
        return None if row is None else KeyRow(row.id, row.name, row.role, row.hash)
