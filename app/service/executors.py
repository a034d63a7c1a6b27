"""Executors: where job functions run. Injectable, like httpx transports.

``create_app(executor=...)`` takes any :class:`Executor`. The service hands it :class:`Task`
objects and learns what happens through the :class:`JobSink` it was started with. Contract:

* ``submit(task)`` queues the task; the executor later calls, from any thread,
  ``sink.job_started(id)``, any number of ``sink.job_progress(id, fraction, phase)`` (phase:
  what is being done, or None), and exactly one of ``job_succeeded(id, result)`` /
  ``job_failed(id, reason, error_type)`` / ``job_cancelled(id)`` — unless it is shut down first.
* ``cancel(id)`` must reach the running function: its ``cancel_check()`` turns True, and an
  executor may stop a function that ignores it (the local pool kills the worker process after a
  grace period). A task still queued is dropped and reported cancelled.
* a job time limit (``job_timeout_s`` > 0): a task running longer is stopped and reported
  ``job_failed(id, reason, "JobTimeout")`` (the local pool kills its worker process; threads
  are stopped cooperatively through ``cancel_check()``).
* ``shutdown()`` stops everything and returns the ids of the tasks that were running; the
  service marks them ``interrupted`` (tasks never started stay ``queued`` in the store and are
  queued again at the next start-up).

Provided: :class:`LocalProcessExecutor` (default; a pool of spawned worker processes talking to
the server over pipes) and :class:`ThreadExecutor` (in-process threads; for tests and tiny
deployments). A Dask executor implements the same four methods on a ``distributed.Client``
(progress through a ``distributed.Queue``/pub-sub, cancellation through a ``Variable``).
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import threading
import time
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from typing import Any, Protocol

from .worker import run_task, worker_main

__all__ = ["Task", "JobSink", "Executor", "LocalProcessExecutor", "ThreadExecutor"]

log = logging.getLogger("shimmy.executor")

#: Time a job may wait in a (re)starting worker process before its time limit starts (s).
BOOT_ALLOWANCE_S = 120.0


@dataclass(frozen=True)
class Task:
    """One job to run: ``fn(request, progress_cb, cancel_check) -> result dict``.

    fn must be a module-level function (pickled by reference for worker processes).
    """

    job_id: str
    kind: str
    fn: Callable[..., dict]
    request: dict = field(hash=False)


class JobSink(Protocol):
    """What an executor reports to (the service's job manager). Thread-safe."""

    def job_started(self, job_id: str) -> None: ...

    def job_progress(self, job_id: str, fraction: float, phase: str | None = None) -> None: ...

    def job_succeeded(self, job_id: str, result: dict | str) -> None: ...

    def job_failed(self, job_id: str, reason: str, error_type: str) -> None: ...

    def job_cancelled(self, job_id: str) -> None: ...


class Executor(ABC):
    """Interface of an executor; see the module docstring for the contract."""

    name = "executor"

    @abstractmethod
    def start(self, sink: JobSink) -> None: ...

    @abstractmethod
    def submit(self, task: Task) -> None: ...

    @abstractmethod
    def cancel(self, job_id: str) -> None: ...

    @abstractmethod
    def shutdown(self) -> list[str]: ...

    def info(self) -> dict[str, Any]:
        """Plain description for /healthz: name, workers, running, pending."""
        return {"name": self.name}


def timeout_reason(limit_s: float) -> str:
    return (
        f"the job ran longer than its time limit of {limit_s:g} s (SHIMMY_JOB_TIMEOUT_S) "
        "and was stopped"
    )


def _report(sink: JobSink, job_id: str, outcome: tuple) -> None:
    kind = outcome[0]
    if kind == "done":
        sink.job_succeeded(job_id, outcome[1])
    elif kind == "failed":
        sink.job_failed(job_id, outcome[1], outcome[2])
    else:
        sink.job_cancelled(job_id)


# --------------------------------------------------------------------------- threads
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
                _report(sink, task.job_id, outcome)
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


# --------------------------------------------------------------------------- processes
@dataclass
class _Worker:
    proc: Any
    conn: Connection
    task: Task | None = None
    cancel_deadline: float | None = None
    run_deadline: float | None = None


class LocalProcessExecutor(Executor):
    """A pool of worker processes (spawned, so they share no state with the server).

    Each worker has its own pipe: the dispatcher thread sends ``run``/``cancel``/``stop`` and
    receives ``started``/``progress``/``done``/``failed``/``cancelled``. A worker that does not
    stop within ``cancel_grace_s`` of a cancel is killed and replaced; a job running longer than
    ``job_timeout_s`` (0: no limit) has its worker killed and fails with type ``JobTimeout``; a
    worker that dies (crash in native code, out of memory, kill -9) fails its job with the
    reason (type ``WorkerDied``) and is replaced. Workers exit
    by themselves when the server process dies (parent-death signal on Linux, and a parent-pid
    check between work units).
    """

    name = "local-processes"

    def __init__(
        self,
        workers: int = 1,
        cancel_grace_s: float = 10.0,
        start_method: str = "spawn",
        progress_interval_s: float = 0.1,
        job_timeout_s: float = 0.0,
    ) -> None:
        self.workers = max(1, int(workers))
        self.cancel_grace_s = cancel_grace_s
        self.job_timeout_s = float(job_timeout_s)
        self.progress_interval_s = progress_interval_s
        self._ctx = mp.get_context(start_method)
        self._sink: JobSink | None = None
        self._pending: deque[Task] = deque()
        self._pool: list[_Worker] = []
        self._lock = threading.Lock()
        self._stopping = threading.Event()
        self._thread: threading.Thread | None = None
        self._wake_r: Connection | None = None
        self._wake_w: Connection | None = None
        self._ready = threading.Event()
        self._broken: str | None = None

    # ---------------------------------------------------------------- public
    def start(self, sink: JobSink) -> None:
        self._sink = sink
        self._stopping.clear()
        self._wake_r, self._wake_w = self._ctx.Pipe(duplex=False)
        self._thread = threading.Thread(target=self._loop, name="shimmy-dispatcher", daemon=True)
        self._thread.start()

    def submit(self, task: Task) -> None:
        with self._lock:
            self._pending.append(task)
        self._wake()

    def cancel(self, job_id: str) -> None:
        dropped = None
        with self._lock:
            for t in self._pending:
                if t.job_id == job_id:
                    dropped = t
                    break
            if dropped is not None:
                self._pending.remove(dropped)
            else:
                for w in self._pool:
                    if w.task is not None and w.task.job_id == job_id:
                        try:
                            w.conn.send(("cancel", job_id))
                        except OSError:
                            pass
                        if w.cancel_deadline is None:
                            w.cancel_deadline = time.monotonic() + self.cancel_grace_s
        if dropped is not None:
            assert self._sink is not None
            self._sink.job_cancelled(job_id)
        self._wake()

    def shutdown(self) -> list[str]:
        self._stopping.set()
        self._wake()
        if self._thread is not None:
            self._thread.join(15.0)
        with self._lock:
            running = [w.task.job_id for w in self._pool if w.task is not None]
            pool, self._pool = self._pool, []
        for w in pool:
            try:
                w.conn.send(("stop",))
            except OSError:
                pass
        for w in pool:
            w.proc.join(0.5 if w.task is None else 0.0)
            if w.proc.is_alive():
                w.proc.kill()
                w.proc.join(5.0)
            w.conn.close()
        return running

    def info(self) -> dict[str, Any]:
        with self._lock:
            busy = sum(1 for w in self._pool if w.task is not None)
            return {
                "name": self.name,
                "workers": len(self._pool),
                "running": busy,
                "pending": len(self._pending),
            }

    def worker_pids(self) -> list[int]:
        """Pids of the worker processes (fault-injection tests)."""
        with self._lock:
            return [w.proc.pid for w in self._pool if w.proc.pid is not None]

    def wait_ready(self, timeout: float = 60.0) -> bool:
        """Block until the worker processes are spawned (tests, benchmarks)."""
        return self._ready.wait(timeout)

    # ---------------------------------------------------------------- internals
    def _wake(self) -> None:
        w = self._wake_w
        if w is not None:
            try:
                w.send_bytes(b"x")
            except OSError:
                pass

    def _spawn(self) -> _Worker:
        parent, child = self._ctx.Pipe(duplex=True)
        proc = self._ctx.Process(
            target=worker_main,
            args=(child, os.getpid(), self.progress_interval_s),
            name="shimmy-worker",
            daemon=True,
        )
        proc.start()
        child.close()
        return _Worker(proc, parent)

    def _assign(self) -> None:
        failed: list[tuple[str, str]] = []
        with self._lock:
            if self._broken and not self._pool:
                failed = [(t.job_id, self._broken) for t in self._pending]
                self._pending.clear()
            for w in self._pool:
                if w.task is not None or not self._pending:
                    continue
                task = self._pending.popleft()
                try:
                    w.conn.send(("run", task.job_id, task.fn, task.request))
                except Exception as exc:  # unpicklable function or request, dead pipe
                    failed.append((task.job_id, f"could not start the job: {exc}"))
                    continue
                w.task, w.cancel_deadline = task, None
                limit = self.job_timeout_s  # from "started"; a fresh worker may still boot
                w.run_deadline = time.monotonic() + limit + BOOT_ALLOWANCE_S if limit else None
        for job_id, reason in failed:
            assert self._sink is not None
            self._sink.job_failed(job_id, reason, "ExecutorError")

    def _replace(self, w: _Worker) -> None:
        with self._lock:
            try:
                idx = self._pool.index(w)
            except ValueError:
                return
            try:
                w.conn.close()
            except OSError:
                pass
            if self._stopping.is_set():
                del self._pool[idx]
                return
            try:
                self._pool[idx] = self._spawn()
            except Exception as exc:
                log.exception("cannot restart a worker process")
                del self._pool[idx]
                self._broken = f"cannot start worker processes: {type(exc).__name__}: {exc}"

    def _lost(self, w: _Worker, reason: str, error_type: str = "WorkerDied") -> None:
        """Worker w is gone (died or killed): settle its job and replace it."""
        if w.cancel_deadline is None:
            try:  # messages it sent before dying still count (a "done" wins)
                while w.conn.poll():
                    self._handle(w, w.conn.recv())
            except (EOFError, OSError):
                pass
        task = w.task
        w.task = None
        if w.proc.is_alive():
            w.proc.kill()
        w.proc.join(5.0)
        if task is not None and not self._stopping.is_set():
            assert self._sink is not None
            if w.cancel_deadline is not None:
                self._sink.job_cancelled(task.job_id)
            elif error_type == "JobTimeout":
                self._sink.job_failed(task.job_id, reason, error_type)
            else:
                code = w.proc.exitcode
                self._sink.job_failed(task.job_id, f"{reason} (exit code {code})", error_type)
        self._replace(w)

    def _handle(self, w: _Worker, msg: tuple) -> None:
        sink = self._sink
        assert sink is not None
        op, job_id = msg[0], msg[1]
        if w.task is None or w.task.job_id != job_id:
            return  # stale message of a job this worker no longer runs
        if op == "started":
            if self.job_timeout_s > 0:
                w.run_deadline = time.monotonic() + self.job_timeout_s
            sink.job_started(job_id)
        elif op == "progress":
            sink.job_progress(job_id, msg[2], msg[3] if len(msg) > 3 else None)
        else:
            w.task, w.cancel_deadline, w.run_deadline = None, None, None
            _report(sink, job_id, (op, *msg[2:]))

    def _loop(self) -> None:
        try:
            with self._lock:
                self._pool = [self._spawn() for _ in range(self.workers)]
        except Exception as exc:
            log.exception("cannot start worker processes")
            self._broken = f"cannot start worker processes: {type(exc).__name__}: {exc}"
        finally:
            self._ready.set()
        assert self._wake_r is not None
        while not self._stopping.is_set():
            try:
                self._assign()
                with self._lock:
                    by_conn = {w.conn: w for w in self._pool}
                ready = wait([*by_conn, self._wake_r], timeout=0.5)
                for c in ready:
                    if c is self._wake_r:
                        while self._wake_r.poll():
                            self._wake_r.recv_bytes()
                        continue
                    w = by_conn[c]
                    try:
                        msg = c.recv()
                    except (EOFError, OSError):
                        if not self._stopping.is_set():
                            self._lost(w, "worker process exited unexpectedly")
                        continue
                    try:
                        self._handle(w, msg)
                    except Exception:
                        log.exception("handling %r failed", msg[:2])
                now = time.monotonic()
                with self._lock:
                    pool = list(self._pool)
                for w in pool:
                    if (
                        w.task is not None
                        and w.cancel_deadline is not None
                        and now > w.cancel_deadline
                    ):
                        log.warning(
                            "job %s ignored cancel for %.0f s: killing its worker",
                            w.task.job_id,
                            self.cancel_grace_s,
                        )
                        self._lost(w, "cancelled: worker killed")
                    elif w.task is not None and w.run_deadline is not None and now > w.run_deadline:
                        log.warning(
                            "job %s exceeded the job time limit of %g s: killing its worker",
                            w.task.job_id,
                            self.job_timeout_s,
                        )
                        self._lost(w, timeout_reason(self.job_timeout_s), "JobTimeout")
                    elif not w.proc.is_alive() and not self._stopping.is_set():
                        self._lost(w, "worker process exited unexpectedly")
            except Exception:
                log.exception("dispatcher loop error")
                time.sleep(0.5)
