"""The job manager: store + executor + kinds. It is the executors' :class:`JobSink`."""

from __future__ import annotations

import asyncio
import logging
import threading
import time
from typing import Any

from .executors import Executor, Task
from .kind_registry import KindRegistry
from .limits import bind_options
from .quotas import TooManyJobs
from .store import TERMINAL_STATES, AlreadyResubmitted, JobRecord, JobStore, NonFiniteResult

__all__ = ["JobManager", "Notifier", "Busy", "Conflict", "NotFound"]

log = logging.getLogger("shimmy.jobs")


class NotFound(Exception):  # noqa: N818
    pass


class Conflict(Exception):  # noqa: N818
    pass


class Busy(Exception):  # noqa: N818
    pass


class Notifier:
    """Wakes event streams (asyncio) when a job changes (called from any thread)."""

    def __init__(self) -> None:
        self._loop: asyncio.AbstractEventLoop | None = None
        self._subs: dict[str, set[asyncio.Event]] = {}

    def bind(self, loop: asyncio.AbstractEventLoop | None) -> None:
        self._loop = loop

    def subscribe(self, job_id: str) -> asyncio.Event:
        ev = asyncio.Event()
        self._subs.setdefault(job_id, set()).add(ev)
        return ev

    def unsubscribe(self, job_id: str, ev: asyncio.Event) -> None:
        subs = self._subs.get(job_id)
        if subs is not None:
            subs.discard(ev)
            if not subs:
                self._subs.pop(job_id, None)

    def notify(self, job_id: str) -> None:
        loop = self._loop
        if loop is None:
            return
        try:
            loop.call_soon_threadsafe(self._wake, job_id)
        except RuntimeError:  # loop closed (shutting down)
            pass

    def _wake(self, job_id: str) -> None:
        for ev in list(self._subs.get(job_id, ())):
            ev.set()


class JobManager:
    """Submits, cancels and resubmits jobs; records what executors report.

    run_options: keyword-only options bound to each kind's job function where the kind declares
    them in ``JobKind.run_options`` (``case_max_seconds``: the simulator's per-case time cap).
    max_user_jobs: queued + running jobs one owner may have (0: no limit; jobs without an owner,
    single-user mode, only count towards ``max_pending``).
    """

    def __init__(
        self,
        store: JobStore,
        executor: Executor,
        kinds: KindRegistry,
        max_pending: int = 200,
        notifier: Notifier | None = None,
        run_options: dict[str, Any] | None = None,
        max_user_jobs: int = 0,
    ) -> None:
        self.store = store
        self.max_user_jobs = max_user_jobs
        self.run_options = dict(run_options or {})
        self.executor = executor
        self.kinds = kinds
        self.max_pending = max_pending
        self.notifier = notifier or Notifier()
        self._submit_lock = threading.Lock()
        self.started = False

    # ---------------------------------------------------------------- lifecycle
    def start(self) -> None:
        self.store.create_schema()
        interrupted, queued = self.store.recover(
            "the server stopped while the job was running; resubmit it with "
            "POST /v1/jobs/{id}/resubmit"
        )
        if interrupted:
            log.warning("marked %d job(s) interrupted: %s", len(interrupted), interrupted)
        self.executor.start(self)
        self.started = True
        for rec in queued:
            self._dispatch(rec)

    def stop(self) -> None:
        if not self.started:
            return
        self.started = False
        running = self.executor.shutdown()
        for job_id in running:
            self.store.interrupt(
                job_id,
                "the server shut down while the job was running; "
                "resubmit it with POST /v1/jobs/{id}/resubmit",
            )
            self.notifier.notify(job_id)

    # ---------------------------------------------------------------- commands
    def _dispatch(self, rec: JobRecord) -> None:
        kind = self.kinds.get(rec.kind)
        if kind is None:
            self.job_failed(
                rec.id, f"job kind {rec.kind!r} is not available in this server", "UnknownKind"
            )
            return
        fn = bind_options(kind.run, kind.run_options, self.run_options)
        self.executor.submit(Task(rec.id, rec.kind, fn, rec.request))

    def submit(
        self,
        kind_name: str,
        request: dict,
        resubmitted_from: str | None = None,
        owner: str | None = None,
    ) -> JobRecord:
        """Queue a job of ``owner``; :class:`Busy` when the server's queue is full,
        :class:`~app.service.quotas.TooManyJobs` when the owner's is."""
        with self._submit_lock:
            if self.store.count_active() >= self.max_pending:
                raise Busy(f"{self.max_pending} jobs are queued or running; try again later")
            limit = self.max_user_jobs
            if owner is not None and limit > 0 and self.store.count_active(owner) >= limit:
                raise TooManyJobs(
                    f"user {owner!r} has {limit} jobs queued or running, the most allowed "
                    "(SHIMMY_MAX_USER_JOBS); wait for one to finish or cancel one",
                    30,
                )
            rec = self.store.create(
                kind_name, request, resubmitted_from=resubmitted_from, owner=owner
            )
        self._dispatch(rec)
        return rec

    def get(self, job_id: str) -> JobRecord:
        rec = self.store.get(job_id)
        if rec is None:
            raise NotFound(f"job {job_id} not found")
        return rec

    def cancel(self, job_id: str) -> JobRecord:
        rec = self.get(job_id)
        if rec.state in TERMINAL_STATES:
            raise Conflict(f"job {job_id} is {rec.state}: nothing to cancel")
        self.store.request_cancel(job_id)
        self.executor.cancel(job_id)
        self.notifier.notify(job_id)
        return self.get(job_id)

    def resubmit(self, job_id: str) -> tuple[JobRecord, bool]:
        """New job with the same kind, request and owner; (job, created). Idempotent."""
        rec = self.get(job_id)
        if rec.resubmitted_as is not None:
            return self.get(rec.resubmitted_as), False
        if rec.state not in ("interrupted", "failed", "cancelled"):
            raise Conflict(
                f"job {job_id} is {rec.state}: only interrupted, failed or cancelled "
                "jobs can be resubmitted"
            )
        if rec.kind not in self.kinds:
            raise Conflict(f"job kind {rec.kind!r} is not available in this server")
        try:
            new = self.submit(rec.kind, rec.request, resubmitted_from=job_id, owner=rec.owner)
            return new, True
        except AlreadyResubmitted:
            return self.get(self.get(job_id).resubmitted_as or ""), False

    def executor_info(self) -> dict[str, Any]:
        try:
            return self.executor.info()
        except Exception as exc:  # pragma: no cover - informational only
            return {"name": f"{type(self.executor).__name__} ({exc})"}

    # ---------------------------------------------------------------- JobSink
    def job_started(self, job_id: str) -> None:
        if self.store.mark_running(job_id):
            self.notifier.notify(job_id)

    def job_progress(self, job_id: str, fraction: float, phase: str | None = None) -> None:
        if self.store.set_progress(job_id, fraction, phase):
            self.notifier.notify(job_id)

    def job_succeeded(self, job_id: str, result: dict | str) -> None:
        for attempt in range(5):
            try:
                self.store.complete(job_id, result)
                break
            except NonFiniteResult as exc:
                self.store.fail(job_id, str(exc), "InvalidResult")
                break
            except Exception:
                if attempt == 4:
                    log.exception("job %s: could not store its result", job_id)
                    self.store.fail(job_id, "the result could not be stored", "StoreError")
                    break
                time.sleep(0.2 * 2**attempt)
        self.notifier.notify(job_id)

    def job_failed(self, job_id: str, reason: str, error_type: str) -> None:
        self.store.fail(job_id, reason, error_type)
        self.notifier.notify(job_id)

    def job_cancelled(self, job_id: str) -> None:
        self.store.cancel(job_id)
        self.notifier.notify(job_id)
