"""Chunk runners: where chunks of ensemble cases run.

The same :class:`Chunk` objects go to an in-process runner (the C kernel's own threads), a local
process pool (the embedded default for long studies), or a Dask distributed cluster
(``DASK_SCHEDULER_ADDRESS`` or an explicit address). Nothing else changes between them, and a
case gives bit-identical numbers on each: every case is integrated sequentially by the same
compiled kernel. Kernels are compiled once per machine (disk cache keyed by source hash) and
loaded once per worker process, never per task.
"""

from __future__ import annotations

import math
import os
import uuid
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from .errors import Cancelled, ShimmyError

__all__ = [
    "Chunk",
    "ChunkResult",
    "Cancelled",
    "ChunkRunner",
    "InlineRunner",
    "ProcessPoolRunner",
    "DaskRunner",
    "get_runner",
    "run_chunk",
    "make_chunks",
    "merge",
    "chunk_size",
]


@dataclass
class Chunk:
    """A slice of an ensemble: model name, initial states (k, nx), parameters (k, np_full)."""

    model: str
    x0: np.ndarray
    p: np.ndarray
    options: dict = field(default_factory=dict)
    start: int = 0


@dataclass
class ChunkResult:
    """Steady-state outcome of a chunk (see dynamics.simulate.SteadyState)."""

    start: int
    amplitude: np.ndarray
    half_p2p: np.ndarray
    converged: np.ndarray
    failed: np.ndarray
    message: list[str]
    t_end: np.ndarray


def run_chunk(chunk: Chunk) -> ChunkResult:
    """Run one chunk to steady state in this process (top-level: picklable for pools/Dask)."""
    from .registry import get_model
    from .simulate import steady_state

    st = steady_state(get_model(chunk.model), chunk.x0, chunk.p, **chunk.options)
    return ChunkResult(
        chunk.start, st.amplitude, st.half_p2p, st.converged, st.failed, st.message, st.t_end
    )


def make_chunks(model: str, x0: np.ndarray, p: np.ndarray, size: int, **options) -> list[Chunk]:
    """Split an ensemble into chunks of at most ``size`` cases."""
    n = x0.shape[0]
    return [
        Chunk(model, x0[k : k + size], p[k : k + size], dict(options), k) for k in range(0, n, size)
    ]


def merge(results: Sequence[ChunkResult]) -> ChunkResult:
    """Concatenate chunk results in case order."""
    rs = sorted(results, key=lambda r: r.start)
    return ChunkResult(
        0,
        np.concatenate([r.amplitude for r in rs]),
        np.concatenate([r.half_p2p for r in rs]),
        np.concatenate([r.converged for r in rs]),
        np.concatenate([r.failed for r in rs]),
        [m for r in rs for m in r.message],
        np.concatenate([r.t_end for r in rs]),
    )


Progress = Callable[[float], None]
CancelCheck = Callable[[], bool]


class ChunkRunner(Protocol):
    """Runs ``fn`` over items and returns the results in item order."""

    def map(
        self,
        fn: Callable,
        items: Sequence,
        progress: Progress | None = None,
        cancel: CancelCheck | None = None,
    ) -> list: ...

    def close(self) -> None: ...


class InlineRunner:
    """Run in this process, one item after another (the C kernel uses all cores itself)."""

    def map(self, fn, items, progress=None, cancel=None):
        out = []
        for k, item in enumerate(items):
            if cancel is not None and cancel():
                raise Cancelled("cancelled")
            out.append(fn(item))
            if progress is not None:
                progress((k + 1) / len(items))
        return out

    def close(self) -> None:
        pass


def _single_thread_worker() -> None:
    os.environ["SHIMMY_THREADS"] = "1"
    os.environ["OMP_NUM_THREADS"] = "1"


class ProcessPoolRunner:
    """Local process pool; each worker runs the C kernel single-threaded."""

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or os.cpu_count() or 1
        self._pool: ProcessPoolExecutor | None = None

    def _get(self) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(self.workers, initializer=_single_thread_worker)
        return self._pool

    def map(self, fn, items, progress=None, cancel=None):
        pool = self._get()
        futs = {pool.submit(fn, it): k for k, it in enumerate(items)}
        out: list = [None] * len(items)
        pending = set(futs)
        done_n = 0
        while pending:
            done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
            for f in done:
                out[futs[f]] = f.result()
                done_n += 1
            if done and progress is not None:
                progress(done_n / len(items))
            if cancel is not None and cancel():
                for f in pending:
                    f.cancel()
                raise Cancelled("cancelled")
        return out

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self._pool = None


class DaskRunner:
    """Dask distributed: the same chunks as tasks; lost workers' tasks are re-run elsewhere.

    Give a scheduler address (``tcp://host:8786``) or an existing ``distributed.Client``.
    """

    def __init__(self, address: str | None = None, client=None, retries: int = 3) -> None:
        from distributed import Client

        self._own = client is None
        self.client = client if client is not None else Client(address)
        self.retries = retries

    def map(self, fn, items, progress=None, cancel=None):
        from distributed import as_completed

        tag = uuid.uuid4().hex[:8]
        keys = [f"shimmy-{tag}-{k}" for k in range(len(items))]
        futs = self.client.map(fn, items, key=keys, retries=self.retries, pure=False)
        index = {f.key: k for k, f in enumerate(futs)}
        out: list = [None] * len(items)
        done_n = 0
        try:
            for f in as_completed(futs):
                out[index[f.key]] = f.result()
                done_n += 1
                if progress is not None:
                    progress(done_n / len(items))
                if cancel is not None and cancel():
                    raise Cancelled("cancelled")
        except Cancelled:
            self.client.cancel(futs)
            raise
        return out

    def close(self) -> None:
        if self._own:
            self.client.close()


def get_runner(kind: str | None = None, scheduler: str | None = None) -> ChunkRunner:
    """Chunk runner by name: "inline", "local" (process pool), or Dask when a scheduler address is
    given or ``DASK_SCHEDULER_ADDRESS`` is set."""
    address = scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS")
    if address:
        return DaskRunner(address)
    if kind in (None, "local"):
        return ProcessPoolRunner()
    if kind == "inline":
        return InlineRunner()
    raise ShimmyError(f"unknown runner {kind!r}: use inline, local or a Dask scheduler address")


def chunk_size(n_cases: int, workers: int, target_chunks_per_worker: int = 4) -> int:
    """A chunk size that keeps every worker busy with a few chunks each (>= 8 cases)."""
    return max(8, int(math.ceil(n_cases / max(1, workers * target_chunks_per_worker))))
