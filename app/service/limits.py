"""Limits of the HTTP API: request body size, bounded synchronous computations, run options.

* :class:`BodyLimit` (ASGI middleware): bodies larger than ``max_bytes`` are answered 413 with a
  JSON error, at once when ``Content-Length`` says so, else as soon as the streamed body passes
  the limit (chunked uploads).
* :class:`SyncRunner`: synchronous computations run in ``slots`` threads; at most ``queue``
  more wait for a thread (beyond: :class:`SyncBusy`, answered 503 with Retry-After at once);
  every answer comes within ``timeout_s`` of admission, waiting included (past it:
  :class:`SyncTimeout`, answered 504 with the reason). A computation past its deadline sees
  its ``cancel_check()`` turn True and stops at its next progress check; its thread stays
  counted as busy until it has stopped, so overload cannot pile up computations.
* :func:`bind_options`: the job function with the server's run options (the per-case
  wall-time cap) bound, for those options its signature accepts.
"""

from __future__ import annotations

import asyncio
import functools
import json
import math
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from starlette.exceptions import HTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from dynamics.errors import Cancelled

__all__ = ["BodyLimit", "SyncRunner", "SyncBusy", "SyncTimeout", "bind_options"]


def _size(n: int) -> str:
    return (
        f"{n} bytes"
        if n < 1024
        else f"{n / 1024:.0f} KiB"
        if n < 1024**2
        else f"{n / 1024**2:.1f} MiB"
    )


class BodyLimit:
    """413 (JSON ``{"detail": ...}``) for request bodies over ``max_bytes``."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = int(max_bytes)

    def _detail(self, n: int | None) -> str:
        what = f"of {_size(n)} " if n is not None else ""
        return (
            f"the request body {what}exceeds the limit of {_size(self.max_bytes)} "
            "(SHIMMY_MAX_BODY_BYTES)"
        )

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        length = None
        for k, v in scope.get("headers", ()):
            if k == b"content-length":
                try:
                    length = int(v)
                except ValueError:
                    length = None
        if length is not None and length > self.max_bytes:
            body = json.dumps({"detail": self._detail(length)}).encode()
            await send(
                {
                    "type": "http.response.start",
                    "status": 413,
                    "headers": [
                        (b"content-type", b"application/json"),
                        (b"content-length", str(len(body)).encode()),
                        (b"connection", b"close"),
                    ],
                }
            )
            await send({"type": "http.response.body", "body": body})
            return
        seen = 0

        async def limited() -> Message:
            nonlocal seen
            msg = await receive()
            if msg["type"] == "http.request":
                seen += len(msg.get("body", b""))
                if seen > self.max_bytes:  # answered by the app's HTTPException handler
                    raise HTTPException(413, self._detail(None))
            return msg

        await self.app(scope, limited, send)


class SyncBusy(Exception):  # noqa: N818
    """Every synchronous slot is busy and the waiting line is full (503, Retry-After)."""


class SyncTimeout(Exception):  # noqa: N818
    """A synchronous computation did not finish within the time limit (504)."""


class SyncRunner:
    """Bounded synchronous computations; see the module docstring. slots, queue and timeout_s
    (s; 0: none) come from the settings (SHIMMY_SYNC_SLOTS, _QUEUE, _TIMEOUT_S)."""

    def __init__(self, slots: int, queue: int, timeout_s: float) -> None:
        self.slots = max(1, int(slots))
        self.queue = max(0, int(queue))
        self.timeout_s = float(timeout_s)
        self._pool: ThreadPoolExecutor | None = None
        self._lock = threading.Lock()
        self._admitted = 0
        self._running = 0
        self.rejected = 0
        self.timed_out = 0

    def info(self) -> dict[str, int]:
        with self._lock:
            return {
                "slots": self.slots,
                "running": self._running,
                "waiting": self._admitted - self._running,
                "rejected": self.rejected,
                "timed_out": self.timed_out,
            }

    def _release(self, _fut: Any = None) -> None:
        with self._lock:
            self._admitted -= 1

    async def run(self, fn: Callable[[Callable[[], bool]], Any]) -> Any:
        """``fn(cancel_check)`` in a slot thread; its result, or SyncBusy / SyncTimeout."""
        with self._lock:
            if self._admitted >= self.slots + self.queue:
                self.rejected += 1
                raise SyncBusy(
                    f"{self.slots} synchronous computations are running and {self.queue} are "
                    "waiting; retry later, or send the request with 'Prefer: respond-async' "
                    "to queue it as a job"
                )
            self._admitted += 1
        stop = threading.Event()
        limit = self.timeout_s if self.timeout_s > 0 else math.inf
        deadline = time.monotonic() + limit

        def cancel_check() -> bool:
            return stop.is_set() or time.monotonic() > deadline

        def call() -> Any:
            if cancel_check():  # waited past the deadline: do not start
                raise Cancelled
            with self._lock:
                self._running += 1
            try:
                return fn(cancel_check)
            finally:
                with self._lock:
                    self._running -= 1

        try:
            fut = self._threads().submit(call)
        except RuntimeError:  # shutting down
            self._release()
            raise SyncBusy("the server is shutting down; retry later") from None
        fut.add_done_callback(self._release)
        try:
            timeout = None if math.isinf(limit) else max(0.0, deadline - time.monotonic())
            return await asyncio.wait_for(asyncio.wrap_future(fut), timeout)
        except (TimeoutError, Cancelled):
            stop.set()
            with self._lock:
                self.timed_out += 1
            raise SyncTimeout(
                f"the synchronous computation did not finish within {limit:g} s "
                "(SHIMMY_SYNC_TIMEOUT_S) and was stopped; send the request with "
                "'Prefer: respond-async' to run it as a job"
            ) from None
        except BaseException:
            stop.set()  # client gone or server stopping: stop the work too
            raise

    def _threads(self) -> ThreadPoolExecutor:
        with self._lock:
            if self._pool is None:  # first use, or again after a shutdown (a new lifespan)
                self._pool = ThreadPoolExecutor(self.slots, thread_name_prefix="shimmy-sync")
            return self._pool

    def shutdown(self) -> None:
        """Stop waiting computations (running ones stop at their next check); reusable."""
        with self._lock:
            pool, self._pool = self._pool, None
        if pool is not None:
            pool.shutdown(wait=False, cancel_futures=True)


def bind_options(fn: Callable, names: tuple[str, ...], options: dict[str, Any]) -> Callable:
    """fn with the run options it declares (``JobKind.run_options``) bound: a picklable
    functools.partial, or fn itself when it declares none."""
    kw = {k: options[k] for k in names if k in options}
    return functools.partial(fn, **kw) if kw else fn
