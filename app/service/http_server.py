"""The HTTP server (uvicorn) of ``shimmy serve``: connection limits, a request-read timeout and
the bind policy.

uvicorn has ``limit_concurrency`` (beyond it: 503 at once) and ``timeout_keep_alive`` (idle
connections between requests), but no bound on the time a client may take to *send* a request:
its keep-alive timer is cancelled by every byte received, so a client that dribbles its headers
(slowloris) holds a connection, and a slot of ``limit_concurrency``, for as long as it likes.
:class:`RequestTimeoutProtocol` (uvicorn's h11 protocol with one timer more) closes a connection
whose request has not fully arrived (headers and body) within ``request_timeout_s`` of its first
byte, or of the connection's opening: it answers ``408 Request Timeout`` when no response has
started, then closes. Once a request has arrived the timer is off: long computations and event
streams are not affected.

:func:`is_loopback` decides the bind policy of ``shimmy serve``: without users, only a loopback
server may run open (single-user mode) unless ``--allow-unauthenticated`` is given.
"""

from __future__ import annotations

import asyncio
import ipaddress
import logging
import socket
from typing import Any

import h11
from uvicorn.protocols.http.h11_impl import H11Protocol

from .settings import Settings

__all__ = ["RequestTimeoutProtocol", "protocol_class", "uvicorn_options", "is_loopback"]

log = logging.getLogger("shimmy.http")

_408 = (
    b"HTTP/1.1 408 Request Timeout\r\ncontent-type: text/plain; charset=utf-8\r\n"
    b"connection: close\r\ncontent-length: 45\r\n\r\n"
    b"the request did not arrive in time; try again"
)
assert len(_408.split(b"\r\n\r\n", 1)[1]) == 45


class RequestTimeoutProtocol(H11Protocol):
    """h11 protocol that closes connections whose request takes longer than
    ``request_timeout_s`` (s) to arrive; see the module docstring."""

    request_timeout_s: float = 10.0

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._read_timer: asyncio.TimerHandle | None = None

    def _arm(self) -> None:
        if self._read_timer is None:
            self._read_timer = self.loop.call_later(self.request_timeout_s, self._timed_out)

    def _disarm(self) -> None:
        if self._read_timer is not None:
            self._read_timer.cancel()
            self._read_timer = None

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._arm()  # a connection that sends nothing at all is bounded too

    def data_received(self, data: bytes) -> None:
        super().data_received(data)
        # IDLE after receiving bytes: a request's head is incomplete; SEND_BODY: its body is.
        if self.conn.their_state in (h11.IDLE, h11.SEND_BODY):
            self._arm()
        else:
            self._disarm()

    def connection_lost(self, exc: Exception | None) -> None:
        self._disarm()
        super().connection_lost(exc)

    def _timed_out(self) -> None:
        self._read_timer = None
        if self.transport.is_closing():
            return
        if self.conn.their_state not in (h11.IDLE, h11.SEND_BODY):
            return  # the request arrived meanwhile
        who = f"{self.client[0]}:{self.client[1]}" if self.client else "a client"
        log.warning(
            "closed the connection of %s: no complete request within %g s "
            "(SHIMMY_HEADER_TIMEOUT_S)",
            who,
            self.request_timeout_s,
        )
        cycle = self.cycle  # the previous request's on a keep-alive connection
        if cycle is None or cycle.response_complete or not cycle.response_started:
            self.transport.write(_408)
        self.transport.close()


def protocol_class(request_timeout_s: float) -> type[asyncio.Protocol]:
    """The protocol class for uvicorn's ``http`` option (plain h11 when the timeout is 0)."""
    if request_timeout_s <= 0:
        return H11Protocol
    return type(
        "RequestTimeoutProtocol",
        (RequestTimeoutProtocol,),
        {"request_timeout_s": float(request_timeout_s)},
    )


def uvicorn_options(settings: Settings) -> dict[str, Any]:
    """``uvicorn.run`` keywords of the connection limits in ``settings``."""
    return {
        "http": protocol_class(settings.header_timeout_s),
        "limit_concurrency": settings.limit_concurrency or None,
        "timeout_keep_alive": settings.timeout_keep_alive_s,
    }


def is_loopback(host: str) -> bool:
    """Whether binding ``host`` listens on loopback addresses only (127.0.0.0/8, ::1; a name
    counts when every address it resolves to is loopback). ``0.0.0.0``, ``::`` and ``""``
    (every interface) are not."""
    h = host.strip().strip("[]")
    try:
        return ipaddress.ip_address(h).is_loopback
    except ValueError:
        pass
    if not h:
        return False
    try:
        infos = socket.getaddrinfo(h, None)
    except OSError:
        return False
    addrs = {info[4][0] for info in infos}
    return bool(addrs) and all(ipaddress.ip_address(a.split("%")[0]).is_loopback for a in addrs)
