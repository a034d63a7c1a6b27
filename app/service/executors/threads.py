"""An executor of in-process threads (cooperative cancellation only): for tests and tiny
deployments."""

from __future__ import annotations

import logging
import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

from ..worker import run_task
from .base import Executor, JobSink, Task, report_outcome, timeout_reason

__all__ = ["ThreadExecutor"]

log = logging.getLogger("shimmy.executor")


class ThreadExecutor(Executor):
    """Runs job functions in threads of this process (cooperative cancellation only)."""

    name = "threads"

    def __init__(self, workers: int = 1, job_timeout_s: float = 0.0) -> None:
        self.workers = workers
        self.job_timeout_s = float(job_timeout_s)
        self._sink: JobSink | None = None
        self._pool: ThreadPoolExecutor | None = None
        self._flags: dict[str, threading.Event] = {}
        self._futures: dict[str, Future] = {}
        self._running: set[str] = set()
        self._stopping = False
        self._lock = threading.Lock()

    def start(self, sink: JobSink) -> None:
        self._sink = sink
        self._stopping = False
        self._pool = ThreadPoolExecutor(self.workers, thread_name_prefix="shimmy-job")

    def submit(self, task: Task) -> None:
        assert self._pool is not None, "executor not started"
        flag = threading.Event()
        with self._lock:
            self._flags[task.job_id] = flag
            self._futures[task.job_id] = self._pool.submit(self._run, task, flag)

    def _run(self, task: Task, flag: threading.Event) -> None:
        sink = self._sink
        assert sink is not None
        try:
            if flag.is_set():
                sink.job_cancelled(task.job_id)
                return
            with self._lock:
                self._running.add(task.job_id)
            sink.job_started(task.job_id)

            def progress(f: float, phase: str | None = None) -> None:
                sink.job_progress(task.job_id, f, phase)

            limit = self.job_timeout_s
            deadline = time.monotonic() + limit if limit > 0 else None

            def late() -> bool:
                return deadline is not None and time.monotonic() > deadline

            def cancel_check() -> bool:
                return flag.is_set() or late()

            outcome = run_task(task.fn, task.request, progress, cancel_check)
            if outcome[0] == "cancelled" and not flag.is_set() and late():
                outcome = ("failed", timeout_reason(limit), "JobTimeout")
            if not self._stopping:
                report_outcome(sink, task.job_id, outcome)
        except Exception:  # a sink failure must not kill the pool thread silently
            log.exception("job %s: reporting failed", task.job_id)
        finally:
            with self._lock:
                self._running.discard(task.job_id)
                self._flags.pop(task.job_id, None)
                self._futures.pop(task.job_id, None)

    def cancel(self, job_id: str) -> None:
        with self._lock:
            flag = self._flags.get(job_id)
            fut = self._futures.get(job_id)
        if flag is not None:
            flag.set()
        if fut is not None and fut.cancel():
            with self._lock:
                self._flags.pop(job_id, None)
                self._futures.pop(job_id, None)
            assert self._sink is not None
            self._sink.job_cancelled(job_id)

    def shutdown(self) -> list[str]:
        self._stopping = True
        with self._lock:
            running = sorted(self._running)
            for flag in self._flags.values():
                flag.set()
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            deadline = time.monotonic() + 10.0
            for t in list(getattr(self._pool, "_threads", ())):
                t.join(max(0.0, deadline - time.monotonic()))
        return running

    def info(self) -> dict[str, Any]:
        with self._lock:
            return {
                "name": self.name,
                "workers": self.workers,
                "running": len(self._running),
                "pending": len(self._futures) - len(self._running),
            }
