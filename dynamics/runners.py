"""Chunk runners: where chunks of ensemble cases run.

The same :class:`Chunk` objects go to an in-process runner (the C kernel's own threads), a local
process pool (the embedded default for long studies), or a Dask distributed cluster
(``DASK_SCHEDULER_ADDRESS`` or an explicit address). Nothing else changes between them, and a
case gives bit-identical numbers on each: every case is integrated sequentially by the same
compiled kernel. Kernels are compiled once per machine (disk cache keyed by source hash, under a
file lock so that the cold workers of a node compile once) and loaded once per worker process,
never per task.

On Dask a map first checks that every worker runs the client's code (:mod:`dynamics.identity`:
project version and each model's equation fingerprint), and every task checks its worker again
(workers may join later); a worker that does not is refused with a
:class:`~dynamics.errors.VersionMismatchError` naming both versions. :func:`cluster_status` probes
a scheduler without raising (for health reports); :func:`get_runner` states when a caller falls
back to the local pool.
"""

from __future__ import annotations

import logging
import math
import os
import time
import uuid
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field
from typing import Literal, Protocol

import numpy as np

from .described import described
from .errors import Cancelled, ClusterError, ShimmyError, VersionMismatchError
from .identity import identity, identity_mismatch

__all__ = [
    "Chunk",
    "ChunkResult",
    "Cancelled",
    "ChunkRunner",
    "InlineRunner",
    "ProcessPoolRunner",
    "DaskRunner",
    "ClusterStatus",
    "cluster_status",
    "get_runner",
    "describe",
    "RunnerInfo",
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

    #: Set by :func:`get_runner` when this runner stands in for an unusable Dask cluster.
    fallback: ClusterStatus | None = None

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

    #: Set by :func:`get_runner` when this runner stands in for an unusable Dask cluster.
    fallback: ClusterStatus | None = None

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


def _worker_address() -> str:
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return "(not a Dask worker)"


def _guarded(item, fn: Callable, expect: dict):
    """Task body on Dask: run ``fn(item)`` only if this worker runs the client's code."""
    diff = identity_mismatch(expect, identity(expect["models"]))
    if diff:
        raise VersionMismatchError(f"worker {_worker_address()} {diff}")
    return fn(item)


class DaskRunner:
    """Dask distributed: the same chunks as tasks; lost workers' tasks are re-run elsewhere.

    Give a scheduler address (``tcp://host:8786``) or an existing ``distributed.Client``; an
    unreachable scheduler raises :class:`ClusterError` after ``timeout`` seconds (default: Dask's
    ``distributed.comm.timeouts.connect``). Workers whose code differs from this client's raise
    :class:`VersionMismatchError` (see module doc). If the scheduler itself is lost mid-map (a
    restart), the chunks not yet fetched are submitted again once a scheduler with workers
    answers at the same address, up to ``restarts`` times, each within ``restart_timeout``
    seconds; else :class:`ClusterError`. Fetched chunks are kept: chunks are pure.
    """

    def __init__(
        self,
        address: str | None = None,
        client=None,
        retries: int = 3,
        timeout: float | None = None,
        restarts: int = 3,
        restart_timeout: float = 120.0,
    ) -> None:
        from distributed import Client

        self._own = client is None
        if client is None:
            # timeout None: Dask's distributed.comm.timeouts.connect (30 s by default)
            kw = {} if timeout is None else {"timeout": timeout}
            try:
                client = Client(address, set_as_default=False, **kw)
            except (OSError, TimeoutError) as exc:
                raise ClusterError(f"cannot reach the Dask scheduler at {address}: {exc}") from exc
        self.client = client
        self.address = address or client.scheduler.address
        self.retries = retries
        self.restarts = restarts
        self.restart_timeout = restart_timeout

    @property
    def workers(self) -> int:
        """Worker threads in the cluster now (at least 1), for chunk sizing."""
        return max(1, sum(self.client.nthreads().values()))

    def check_workers(self, expect: dict) -> None:
        """Raise :class:`VersionMismatchError` naming every connected worker whose
        :func:`~dynamics.identity.identity` differs from ``expect`` (the client's)."""
        got = self.client.run(identity, list(expect["models"]), on_error="return")
        bad = []
        for addr, ident in sorted(got.items()):
            if isinstance(ident, dict):
                diff = identity_mismatch(expect, ident)
            else:  # e.g. a shimmy too old to have identity(): the call fails on the worker
                diff = f"cannot report its shimmy version ({type(ident).__name__}: {ident})"
            if diff:
                bad.append(f"worker {addr} {diff}")
        if bad:
            raise VersionMismatchError("; ".join(bad))

    def map(self, fn, items, progress=None, cancel=None):
        from distributed.client import FutureCancelledError
        from distributed.comm.core import CommClosedError

        # every item that names a model (chunks, calibration starts) is checked on the workers
        expect = identity(m for it in items if isinstance(m := getattr(it, "model", None), str))
        self.check_workers(expect)
        out: list = [None] * len(items)
        todo = set(range(len(items)))
        lost = 0
        while todo:
            try:
                self._collect(fn, items, todo, expect, out, progress, cancel)
            except (FutureCancelledError, CommClosedError) as exc:
                # the scheduler went away: its futures are cancelled, or a gather in flight
                # sees the connection close first (a race between the two)
                done = f"{len(items) - len(todo)} of {len(items)} chunks done"
                reason = getattr(exc, "reason", "scheduler-connection-lost")
                if reason != "scheduler-connection-lost":
                    raise ClusterError(f"Dask cancelled {exc.key} ({reason}); {done}") from exc
                lost += 1
                if lost > self.restarts:
                    raise ClusterError(f"lost the Dask scheduler {lost} times; {done}") from exc
                logging.getLogger(__name__).warning("lost the Dask scheduler mid-map; %s", done)
                self._await_scheduler(done)
                self.check_workers(expect)  # the workers that came back may run other code
        return out

    def _collect(self, fn, items, todo: set, expect, out: list, progress, cancel) -> None:
        """Submit the chunks ``todo``, fill ``out`` as they arrive, remove them from ``todo``."""
        from distributed import as_completed

        tag = uuid.uuid4().hex[:8]
        idx = sorted(todo)
        futs = self.client.map(
            _guarded,
            [items[k] for k in idx],
            fn=fn,
            expect=expect,
            key=[f"shimmy-{tag}-{k}" for k in idx],
            retries=self.retries,
            pure=False,
        )
        index = {f.key: k for f, k in zip(futs, idx)}
        try:
            for f in as_completed(futs, loop=self.client.loop):
                k = index[f.key]
                out[k] = f.result()
                f.release()  # fetched: a worker lost later need not recompute it
                todo.discard(k)
                if progress is not None:
                    progress((len(out) - len(todo)) / len(out))
                if cancel is not None and cancel():
                    raise Cancelled("cancelled")
        except Cancelled:
            self.client.cancel(futs)
            raise

    def _await_scheduler(self, done: str) -> None:
        """Wait until a scheduler with workers answers at this runner's address again."""
        from distributed import Client
        from distributed.comm.core import CommClosedError

        deadline = time.monotonic() + self.restart_timeout
        while time.monotonic() < deadline:
            status = self.client.status
            try:
                if status == "running" and self.client.nthreads():
                    return
            except (OSError, CommClosedError):  # the old scheduler's socket is still closing
                pass
            if status in ("closing", "closed") and self._own:  # the client gave up: a new one
                try:
                    self.client = Client(self.address, set_as_default=False, timeout=5)
                except (OSError, TimeoutError):
                    pass
            time.sleep(0.2)
        raise ClusterError(
            f"lost the Dask scheduler mid-map ({done}); no scheduler with workers answered at "
            f"{self.address} within {self.restart_timeout:g} s"
        )

    def close(self) -> None:
        if self._own:
            self.client.close()


@dataclass(frozen=True)
class ClusterStatus:
    """Health of a Dask cluster. state: "ok", "unreachable", "no-workers" or "mismatch";
    workers: connected worker processes; message: the reason, for people."""

    state: str
    workers: int
    message: str
    address: str

    def as_dict(self) -> dict:
        """JSON-able form (for a health endpoint)."""
        return asdict(self)


def cluster_status(address: str, timeout: float = 5.0) -> ClusterStatus:
    """Probe the scheduler at ``address`` (about ``timeout`` s at most); never raises. "ok": it
    answers, has workers, and all of them run this process's code for every registered model."""
    from distributed import Client

    from .registry import list_models

    try:
        client = Client(address, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        return ClusterStatus("unreachable", 0, f"scheduler {address}: {exc}", address)
    try:
        n = len(client.nthreads())
        if n == 0:
            return ClusterStatus("no-workers", 0, f"scheduler {address} has no workers", address)
        DaskRunner(client=client).check_workers(identity(list_models()))
        return ClusterStatus("ok", n, f"{n} workers at {address}", address)
    except VersionMismatchError as exc:
        return ClusterStatus("mismatch", n, str(exc), address)
    except (OSError, TimeoutError) as exc:
        return ClusterStatus("unreachable", 0, f"scheduler {address}: {exc}", address)
    finally:
        client.close()


@dataclass
class RunnerInfo:
    """Where a computation's chunks or starts ran: a Dask cluster, local processes, or one after
    another in the calling (job's worker) process."""

    name: Literal["dask", "process-pool", "inline"] = described(
        "'dask' (one task per chunk or start on the cluster at DASK_SCHEDULER_ADDRESS), "
        "'process-pool' (local processes) or 'inline' (one after another in the job's worker "
        "process).",
        example="dask",
    )
    address: str | None = described(
        "The Dask scheduler's address; null when not Dask.", example="tcp://10.0.0.5:8786"
    )
    workers: int | None = described(
        "Workers of the cluster when the computation started (count); null when not Dask.",
        example=64,
    )
    fallback: str | None = described(
        "Why the configured cluster (DASK_SCHEDULER_ADDRESS) was not used (unreachable, no "
        "workers, other code); null: it was, or none is configured.",
        example="scheduler tcp://10.0.0.5:8786: Timed out",
    )


def describe(runner: ChunkRunner) -> RunnerInfo:
    """Where a runner computes, for results and logs; fallback is the reason a configured cluster
    was not used (:func:`get_runner` with fallback), or None."""
    status = getattr(runner, "fallback", None)
    return RunnerInfo(
        name={DaskRunner: "dask", ProcessPoolRunner: "process-pool"}.get(type(runner), "inline"),
        address=getattr(runner, "address", None),
        workers=int(getattr(runner, "workers", 0) or 0) or None,
        fallback=status.message if status is not None else None,
    )


def get_runner(
    kind: str | None = None, scheduler: str | None = None, fallback: bool = False
) -> ChunkRunner:
    """Chunk runner by name: "inline", "local" (process pool), or Dask when a scheduler address is
    given or ``DASK_SCHEDULER_ADDRESS`` is set.

    Fallback policy. ``fallback=False`` (the CLI: the user named the cluster): the cluster is
    used as it is; an unreachable scheduler raises :class:`ClusterError`, mismatched workers
    raise :class:`VersionMismatchError` when a map starts. ``fallback=True`` (a service): the
    cluster is probed with :func:`cluster_status` and used only when it is "ok"; otherwise the
    local runner of ``kind`` is returned, a warning is logged, and the runner's ``fallback``
    attribute holds the :class:`ClusterStatus` that says why. The numbers are the same either
    way. A cluster that loses workers during a map is not abandoned: Dask re-runs their chunks.
    """
    if kind not in (None, "local", "inline"):
        raise ShimmyError(f"unknown runner {kind!r}: use inline, local or a Dask scheduler address")
    address = scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS")
    status = None
    if address:
        if not fallback:
            return DaskRunner(address)
        status = cluster_status(address)
        if status.state == "ok":
            return DaskRunner(address)
        logging.getLogger(__name__).warning("Dask cluster not used: %s", status.message)
    runner = InlineRunner() if kind == "inline" else ProcessPoolRunner()
    runner.fallback = status
    return runner


def chunk_size(n_cases: int, workers: int, target_chunks_per_worker: int = 4) -> int:
    """A chunk size that keeps every worker busy with a few chunks each (>= 8 cases)."""
    return max(8, int(math.ceil(n_cases / max(1, workers * target_chunks_per_worker))))
