"""Liveness and readiness (``GET /healthz``): database, executor and synchronous slots."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field

from .common import OUT

__all__ = ["ExecutorInfo", "SyncInfo", "Health"]


class ExecutorInfo(BaseModel):
    """The executor that runs the jobs of this instance."""

    model_config = OUT
    name: str = Field(
        description="Executor in use. Example: local-processes.", examples=["local-processes"]
    )
    workers: int | None = Field(
        default=None, description="Worker processes or threads (count). Example: 1.", examples=[1]
    )
    running: int | None = Field(
        default=None, description="Jobs running now (count). Example: 0.", examples=[0]
    )
    pending: int | None = Field(
        default=None, description="Jobs waiting in the executor (count). Example: 0.", examples=[0]
    )


class SyncInfo(BaseModel):
    """Synchronous computations of this instance (bounded: slots + waiting line)."""

    model_config = OUT
    slots: int = Field(
        description="Threads for synchronous computations (count). Example: 2.", examples=[2]
    )
    running: int = Field(
        description="Synchronous computations running (count). Example: 1.", examples=[1]
    )
    waiting: int = Field(
        description="Synchronous requests waiting for a slot (count). Example: 0.", examples=[0]
    )
    rejected: int = Field(
        description="Requests refused with 503 since start (count). Example: 0.", examples=[0]
    )
    timed_out: int = Field(
        description="Requests answered 504 since start (count). Example: 0.", examples=[0]
    )


class Health(BaseModel):
    """Liveness and readiness."""

    model_config = OUT
    status: Literal["ok", "degraded"] = Field(
        description="ok, or degraded when the database is unreachable (HTTP 503). Example: ok.",
        examples=["ok"],
    )
    database: str = Field(description="ok or the database error. Example: ok.", examples=["ok"])
    executor: ExecutorInfo = Field(description="Executor state.")
    sync: SyncInfo | None = Field(default=None, description="Synchronous computations.")
    kinds: list[str] = Field(
        description="Job kinds offered. Example: [sweep].", examples=[["sweep"]]
    )
    version: str = Field(description="Service version. Example: 0.1.0.", examples=["0.1.0"])
