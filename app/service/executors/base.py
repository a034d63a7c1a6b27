"""The executor contract (see :mod:`app.service.executors`): the :class:`Task` an executor runs,
the :class:`JobSink` it reports to, the :class:`Executor` interface, and the two helpers every
executor uses to report."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

__all__ = ["Task", "JobSink", "Executor", "timeout_reason", "report_outcome"]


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
    """The failure reason of a job stopped at its time limit ``limit_s`` (s)."""
    return (
        f"the job ran longer than its time limit of {limit_s:g} s (SHIMMY_JOB_TIMEOUT_S) "
        "and was stopped"
    )


def report_outcome(sink: JobSink, job_id: str, outcome: tuple) -> None:
    """Hand a job function's outcome (``("done", result)``, ``("failed", reason, type)`` or
    ``("cancelled",)``, as :func:`app.service.worker.run_task` returns it) to ``sink``."""
    kind = outcome[0]
    if kind == "done":
        sink.job_succeeded(job_id, outcome[1])
    elif kind == "failed":
        sink.job_failed(job_id, outcome[1], outcome[2])
    else:
        sink.job_cancelled(job_id)
