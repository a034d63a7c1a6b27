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
the server over pipes, :mod:`.processes`) and :class:`ThreadExecutor` (in-process threads; for
tests and tiny deployments, :mod:`.threads`); the contract's types are in :mod:`.base`. A Dask
executor implements the same four methods on a ``distributed.Client`` (progress through a
``distributed.Queue``/pub-sub, cancellation through a ``Variable``).
"""

from __future__ import annotations

from .base import Executor, JobSink, Task
from .processes import LocalProcessExecutor
from .threads import ThreadExecutor

__all__ = ["Task", "JobSink", "Executor", "LocalProcessExecutor", "ThreadExecutor"]
