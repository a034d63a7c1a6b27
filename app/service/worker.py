"""Worker side of the executors: run one job function and classify how it ended.

:func:`run_task` is shared by every executor: it calls ``fn(request, progress, cancel_check)``
and returns ``("done", result_json)``, ``("failed", reason, error_type)`` or
``("cancelled",)``. A numerical failure (:class:`dynamics.ShimmyError`, non-convergence, any
exception of the numerics) becomes a failed job with its reason, never an HTTP 500.

:func:`worker_main` is the loop of a :class:`~app.service.executors.LocalProcessExecutor`
worker process.
"""

from __future__ import annotations

import ctypes
import logging
import os
import signal
import sys
import time
import traceback
from collections.abc import Callable
from multiprocessing.connection import Connection

from dynamics.errors import Cancelled, ShimmyError

from .store import NonFiniteResult, encode_json

__all__ = ["run_task", "worker_main"]

log = logging.getLogger("shimmy.worker")


def run_task(
    fn: Callable[..., dict],
    request: dict,
    progress: Callable[[float], None],
    cancel_check: Callable[[], bool],
) -> tuple:
    """Run a job function; return its outcome as a plain (picklable) tuple."""
    try:
        result = fn(request, progress, cancel_check)
    except Cancelled:
        return ("cancelled",)
    except ShimmyError as exc:
        return ("failed", str(exc), type(exc).__name__)
    except Exception as exc:
        log.error(
            "job function %s failed:\n%s", getattr(fn, "__qualname__", fn), traceback.format_exc()
        )
        return ("failed", f"{type(exc).__name__}: {exc}", type(exc).__name__)
    try:
        return ("done", encode_json(result))
    except (NonFiniteResult, TypeError) as exc:
        return ("failed", str(exc), "InvalidResult")


def _die_with_parent() -> None:
    """Linux: get SIGKILL when the server process dies (best effort)."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL("libc.so.6", use_errno=True)
            libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except OSError:
            pass


def worker_main(conn: Connection, parent_pid: int, progress_interval: float = 0.1) -> None:
    """Loop of a worker process: receive ("run", id, fn, request), report over ``conn``."""
    _die_with_parent()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the server stops its workers itself
    if os.getppid() != parent_pid:
        return
    while True:
        try:
            if not conn.poll(1.0):
                if os.getppid() != parent_pid:
                    return
                continue
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg[0] == "stop":
            return
        if msg[0] == "run":
            if _run_one(conn, parent_pid, progress_interval, *msg[1:]):
                return


def _run_one(
    conn: Connection,
    parent_pid: int,
    interval: float,
    job_id: str,
    fn: Callable[..., dict],
    request: dict,
) -> bool:
    """Run one job; return True if the worker should exit afterwards."""
    state: dict = {"cancel": False, "stop": False, "last": 0.0, "phase": None}

    def send(msg: tuple) -> None:
        try:
            conn.send(msg)
        except (BrokenPipeError, OSError):
            os._exit(0)  # the server is gone: nobody wants this result

    def cancel_check() -> bool:
        if os.getppid() != parent_pid:
            os._exit(0)
        try:
            while conn.poll(0):
                m = conn.recv()
                if m[0] == "cancel" and m[1] == job_id:
                    state["cancel"] = True
                elif m[0] == "stop":
                    state["cancel"] = state["stop"] = True
        except (EOFError, OSError):
            os._exit(0)
        return state["cancel"]

    def progress(fraction: float, phase: str | None = None) -> None:
        now = time.monotonic()
        new_phase = phase is not None and phase != state["phase"]
        if fraction >= 1.0 or new_phase or now - state["last"] >= interval:
            state["last"] = now
            state["phase"] = phase if phase is not None else state["phase"]
            send(("progress", job_id, float(fraction), state["phase"]))
        cancel_check()

    send(("started", job_id))
    outcome = run_task(fn, request, progress, cancel_check)
    send((outcome[0], job_id, *outcome[1:]))
    return state["stop"]
