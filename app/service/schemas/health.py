"""Liveness and readiness (``GET /healthz``): database, executor and synchronous slots."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field

from .common import OUT

__all__ = ["ExecutorInfo", "SyncInfo", "ClusterInfo", "Health"]


class ExecutorInfo(BaseModel):
    """The executor that runs the jobs of this instance."""

    model_config = OUT
    name: str = Field(description="Executor in use.", examples=["local-processes"])
    workers: int | None = Field(
        default=None, description="Worker processes or threads (count).", examples=[1]
    )
    running: int | None = Field(default=None, description="Jobs running now (count).", examples=[0])
    pending: int | None = Field(
        default=None, description="Jobs waiting in the executor (count).", examples=[0]
    )


class SyncInfo(BaseModel):
    """Synchronous computations of this instance (bounded: slots + waiting line)."""

    model_config = OUT
    slots: int = Field(description="Threads for synchronous computations (count).", examples=[2])
    running: int = Field(description="Synchronous computations running (count).", examples=[1])
    waiting: int = Field(
        description="Synchronous requests waiting for a slot (count).", examples=[0]
    )
    rejected: int = Field(
        description="Requests refused with 503 since start (count).", examples=[0]
    )
    timed_out: int = Field(description="Requests answered 504 since start (count).", examples=[0])


class ClusterInfo(BaseModel):
    """The Dask cluster named by DASK_SCHEDULER_ADDRESS (map chunks go there when it is ok)."""

    model_config = OUT
    address: str = Field(
        description="Scheduler address.",
        examples=["tcp://10.0.0.5:8786"],
    )
    state: Literal["ok", "unreachable", "no-workers", "mismatch"] = Field(
        description=(
            "ok; unreachable; no-workers; mismatch (a worker runs other code). While it "
            "is not ok, jobs run in the local worker processes instead."
        ),
        examples=["ok"],
    )
    workers: int = Field(description="Connected Dask workers (count).", examples=[4])
    message: str = Field(
        description="The reason, for people.",
        examples=["4 workers at tcp://10.0.0.5:8786"],
    )


class Health(BaseModel):
    """Liveness and readiness."""

    model_config = OUT
    status: Literal["ok", "degraded"] = Field(
        description="ok, or degraded when the database is unreachable (HTTP 503).",
        examples=["ok"],
    )
    database: str = Field(description="ok or the database error.", examples=["ok"])
    executor: ExecutorInfo = Field(description="Executor state.")
    sync: SyncInfo | None = Field(default=None, description="Synchronous computations.")
    kinds: list[str] = Field(description="Job kinds offered.", examples=[["sweep"]])
    version: str = Field(description="Service version.", examples=["0.1.0"])
    cluster: ClusterInfo | None = Field(
        default=None,
        description="The Dask cluster when DASK_SCHEDULER_ADDRESS is set, else null.",
    )
