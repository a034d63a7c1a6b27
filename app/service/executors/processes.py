"""The default executor: a pool of spawned worker processes talking to the server over pipes
(:class:`LocalProcessExecutor`)."""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import threading
import time
from collections import deque
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any

from ..worker import worker_main
from .base import Executor, JobSink, Task, report_outcome, timeout_reason

__all__ = ["LocalProcessExecutor"]

log = logging.getLogger("shimmy.executor")

#: Time a job may wait in a (re)starting worker process before its time limit starts (s).
BOOT_ALLOWANCE_S = 120.0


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
            report_outcome(sink, job_id, (op, *msg[2:]))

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
