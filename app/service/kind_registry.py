"""Job kinds: what the service can run, and the registry that maps a kind name to it.

A :class:`JobKind` bundles everything the service needs to offer one computation over HTTP:

* ``request_model``: the pydantic type of the POST body (validated strictly on arrival),
* ``run(request_dict, progress_cb, cancel_check) -> result_dict``: the computation, a
  module-level (picklable) function run by an executor, possibly in another process or host,
* ``result_schema``: the type of the result dict (a stdlib dataclass such as
  :class:`dynamics.sweep.SweepReport`, or a pydantic model), from which the response model is
  derived,
* route metadata (path, operation id, tag) and a cost estimate that decides between answering
  synchronously (200) and queueing a job (202).

Kinds register themselves in :data:`REGISTRY` (``register_kind(JobKind(...))``) when the module
that implements their numerics exists; see :mod:`app.service.kinds`.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

from dynamics.errors import Cancelled

__all__ = [
    "JobKind",
    "KindRegistry",
    "REGISTRY",
    "register_kind",
    "ProgressCallback",
    "CancelCheck",
    "cancellable",
]

#: Progress callback given to a job function: ``progress(fraction, phase=None)``, fraction of
#: the work done 0..1 and, optionally, what is being done in words ("sampling 32 designs").
ProgressCallback = Callable[..., None]
#: Cancel check given to a job function: True once cancellation was requested.
CancelCheck = Callable[[], bool]


@dataclass(frozen=True)
class JobKind:
    """One kind of computation offered by the service.

    name: kind name stored with each job ("sweep"). request_model: pydantic type of the body.
    run: ``run(request_dict, progress_cb, cancel_check) -> dict``; request_dict is the JSON form
    of a validated request; the function raises :class:`Cancelled` when cancel_check() turns
    True, :class:`dynamics.ShimmyError` for numerical failures. result_schema: type of the
    result dict. path/operation_id/tag/summary/description: the POST route.
    cost(request) -> work units (``cost_unit``) decides sync vs job; ``sync_max_cost`` is the
    default threshold (requests of cost <= it are answered synchronously with 200; 0 or
    ``cost=None``: always a job). check(request): semantic validation before anything runs
    (raise :class:`dynamics.ParameterError`, answered 422 naming the field). run_options: the
    server's run options (``case_max_seconds``, ...) that ``run`` takes as keyword-only
    arguments; the service binds exactly these. prepare(request_dict, store): completes a
    checked request from stored jobs before it is queued (a recommendation naming a finished
    calibration job takes its fitted values); raise :class:`dynamics.ParameterError` (422).
    responses: further documented answers of the POST route (status -> OpenAPI response), for
    the errors ``prepare`` raises besides 422 (404 for a job the caller cannot see, 409).
    """

    name: str
    request_model: Any
    run: Callable[[dict, ProgressCallback, CancelCheck], dict]
    result_schema: Any
    path: str
    operation_id: str
    tag: str
    summary: str
    description: str = ""
    cost: Callable[[Any], int] | None = None
    sync_max_cost: int = 0
    cost_unit: str = "cases"
    check: Callable[[Any], None] | None = None
    run_options: tuple[str, ...] = ()
    prepare: Callable[[dict, Any], dict] | None = None
    responses: dict[int, Any] | None = None

    @property
    def always_job(self) -> bool:
        return self.cost is None


class KindRegistry:
    """Kind name -> :class:`JobKind`; thread-safe, iteration in registration order."""

    def __init__(self, kinds: list[JobKind] | None = None) -> None:
        self._kinds: dict[str, JobKind] = {}
        self._lock = threading.Lock()
        for k in kinds or []:
            self.register(k)

    def register(self, kind: JobKind, replace: bool = False) -> JobKind:
        with self._lock:
            if kind.name in self._kinds and not replace and self._kinds[kind.name] != kind:
                raise ValueError(f"job kind {kind.name!r} is already registered")
            self._kinds[kind.name] = kind
        return kind

    def unregister(self, name: str) -> None:
        with self._lock:
            self._kinds.pop(name, None)

    def get(self, name: str) -> JobKind | None:
        return self._kinds.get(name)

    def __getitem__(self, name: str) -> JobKind:
        return self._kinds[name]

    def __contains__(self, name: object) -> bool:
        return name in self._kinds

    def __iter__(self) -> Iterator[JobKind]:
        return iter(list(self._kinds.values()))

    def __len__(self) -> int:
        return len(self._kinds)

    def names(self) -> list[str]:
        return list(self._kinds)

    def copy(self) -> KindRegistry:
        return KindRegistry(list(self))


#: The process-wide registry; built-in kinds are added by :func:`app.service.kinds.load`.
REGISTRY = KindRegistry()


def register_kind(kind: JobKind, replace: bool = False) -> JobKind:
    """Add a kind to :data:`REGISTRY` (the call the analysis and recommendation modules make)."""
    return REGISTRY.register(kind, replace=replace)


def cancellable(progress: ProgressCallback, cancel_check: CancelCheck) -> ProgressCallback:
    """Progress callback for the numerics that also stops them on cancel.

    Reports the fraction, then raises :class:`Cancelled` if cancellation was requested;
    the numerics call their progress callback between work units (sweep chunks), so this is
    where a job notices a cancel. Raises at once if the job was cancelled before it started.
    """
    if cancel_check():
        raise Cancelled

    def cb(fraction: float, phase: str | None = None) -> None:
        progress(fraction, phase)
        if cancel_check():
            raise Cancelled

    return cb
