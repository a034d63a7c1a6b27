"""Who is asking: API keys (``Authorization: Bearer KEY``) checked against the job store's users.

Modes (:meth:`Authenticator.mode`, decided per request from the store, so ``shimmy users add``
on a running server takes effect at once):

* ``keys``: at least one active user. Every protected request needs a valid key of an active
  user; no key, a malformed, unknown, wrong or revoked key answers 401 with
  ``WWW-Authenticate: Bearer``.
* ``single-user``: no users, and the server may run open (bound to loopback, or started with
  ``--allow-unauthenticated``): requests without a key act as the one local user, who sees every
  job (jobs get no owner). A request that sends a key still has it checked.
* ``locked``: no users, and the server may not run open (a non-loopback bind whose users were
  all revoked): every protected request answers 401 until a user is added.

A verified key is remembered (SHA-256 of the key, per key id) so scrypt runs once per key and
process; the key row is still read on every request, so a revocation applies to the next one.
"""

from __future__ import annotations

import hashlib
import hmac
import threading
from dataclasses import dataclass

from .users import Users, split_key, verify_secret

__all__ = ["User", "Unauthorized", "Authenticator", "LOCAL_USER", "REALM"]

REALM = "shimmy"


@dataclass(frozen=True)
class User:
    """The caller. name: the user's name (None: the local user of single-user mode); role:
    ``engineer`` or ``admin``; key_id: the key used (None without one)."""

    name: str | None
    role: str
    key_id: str | None = None

    @property
    def admin(self) -> bool:
        return self.role == "admin"

    @property
    def bucket(self) -> str | None:
        """Rate-limit bucket: the key used (None: the local user, not rate limited)."""
        return self.key_id

    def sees(self, owner: str | None) -> bool:
        """Whether this caller may see a job of ``owner``: admins (and the local user) see all,
        an engineer only their own."""
        return self.admin or (owner is not None and owner == self.name)


#: The caller in single-user mode.
LOCAL_USER = User(name=None, role="admin")


class Unauthorized(Exception):  # noqa: N818
    """401: ``reason`` for the body; ``error`` (RFC 6750: ``invalid_token``) when a key was
    sent but not accepted."""

    def __init__(self, reason: str, error: str | None = None) -> None:
        super().__init__(reason)
        self.reason, self.error = reason, error

    @property
    def challenge(self) -> str:
        """The ``WWW-Authenticate`` header value."""
        c = f'Bearer realm="{REALM}"'
        return c + f', error="{self.error}"' if self.error else c


_HINT = "send `Authorization: Bearer KEY` with the key from `shimmy users add NAME`"


class Authenticator:
    """Checks keys against ``users``; ``open_without_users``: single-user mode is allowed when
    no users exist (else ``locked``)."""

    def __init__(self, users: Users, open_without_users: bool = True) -> None:
        self.users = users
        self.open_without_users = open_without_users
        self._verified: dict[str, bytes] = {}
        self._lock = threading.Lock()

    def mode(self) -> str:
        """``keys``, ``single-user`` or ``locked`` (see the module docstring)."""
        if self.users.active_count() > 0:
            return "keys"
        return "single-user" if self.open_without_users else "locked"

    def authenticate(self, key: str | None) -> User:
        """The caller of a request with bearer token ``key`` (None: no Authorization header of
        the Bearer scheme). Raises :class:`Unauthorized`. Blocking (store reads, scrypt)."""
        if key is None:
            mode = self.mode()
            if mode == "single-user":
                return LOCAL_USER
            if mode == "locked":
                raise Unauthorized(
                    "this server has no users and serves a non-loopback address: add one with "
                    "`shimmy users add NAME`, then " + _HINT
                )
            raise Unauthorized(f"an API key is required: {_HINT}")
        parts = split_key(key)
        row = self.users.lookup(parts[0]) if parts else None
        if parts is None or row is None:
            raise Unauthorized("the API key is not valid or was revoked", "invalid_token")
        digest = hashlib.sha256(key.strip().encode()).digest()
        with self._lock:
            known = self._verified.get(row.key_id)
        if known is None or not hmac.compare_digest(known, digest):
            if not verify_secret(parts[1], row.hash):
                raise Unauthorized("the API key is not valid or was revoked", "invalid_token")
            with self._lock:
                if len(self._verified) > 10_000:  # bounded: forget everything, re-verify
                    self._verified.clear()
                self._verified[row.key_id] = digest
        return User(name=row.user, role=row.role, key_id=row.key_id)
