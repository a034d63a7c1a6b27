"""Waiting in tests: one polling loop, and the job-status waits built on it.

A wait's timeout is a bound on a hang, not a measurement: nothing asserts how long a wait took.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Collection
from typing import Any, TypeVar

from app.service.store import TERMINAL_STATES

__all__ = ["TERMINAL_STATES", "finished", "poll", "started", "wait_state"]

T = TypeVar("T")


def poll(
    probe: Callable[[], T],
    until: Callable[[T], Any] = bool,
    *,
    timeout: float = 60.0,
    interval: float = 0.05,
    what: str = "the condition",
) -> T:
    """Call ``probe()`` every ``interval`` s until ``until(value)`` is true; that value.

    Raises AssertionError naming ``what`` and the last value after ``timeout`` s.
    """
    deadline = time.monotonic() + timeout
    while True:
        value = probe()
        if until(value):
            return value
        if time.monotonic() >= deadline:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}: {value!r}")
        time.sleep(interval)


def finished(status: dict) -> bool:
    """The job status is terminal (done, failed, cancelled or interrupted)."""
    return status["state"] in TERMINAL_STATES


def started(status: dict) -> bool:
    """The job is running and has reported progress."""
    return status["state"] == "running" and status["progress"] > 0


def wait_state(
    c: Any,
    job_id: str,
    until: Collection[str] | Callable[[dict], bool] = TERMINAL_STATES,
    *,
    timeout: float = 120.0,
    headers: dict[str, str] | None = None,
) -> dict:
    """The status of job ``job_id`` (GET /v1/jobs/{id} on client ``c``, a TestClient or an
    httpx.Client) once its state is in ``until`` (a collection of states) or ``until(status)``
    holds (a predicate such as :func:`started`). ``headers``: sent with every poll."""
    pred = until if callable(until) else (lambda st: st["state"] in until)
    return poll(
        lambda: c.get(f"/v1/jobs/{job_id}", headers=headers).json(),
        pred,
        timeout=timeout,
        what=f"job {job_id}",
    )
