"""Job envelopes of the HTTP edge: status, links, pages, progress events, and the result union
(one ``<Kind>JobResult`` per registered kind, discriminated by ``kind``)."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, Field, create_model

from ..kind_registry import KindRegistry
from ..store import JOB_STATES
from .common import OUT, camel, unit_extra

__all__ = [
    "JobStateLit",
    "JobError",
    "JobLinks",
    "JobStatus",
    "JobPage",
    "JobEvent",
    "job_result_type",
]

JobStateLit = Literal[JOB_STATES]  # type: ignore[valid-type]  # the one list, in store.py


class JobError(BaseModel):
    """Why a job did not produce a result."""

    model_config = OUT
    type: str = Field(
        description=(
            "Error class: a numerics error (e.g. 'ParameterError', 'CompileError'), "
            "'WorkerDied', 'Cancelled', 'Interrupted', 'InvalidResult'."
        ),
        examples=["Interrupted"],
    )
    reason: str = Field(
        description="The reason, for people.",
        examples=["cancelled by request"],
    )


class JobLinks(BaseModel):
    """Where to go next (relative URLs)."""

    model_config = OUT
    self: str = Field(
        description="This job's status.",
        examples=["/v1/jobs/3f2a9c0e1b2d4c5f8a6b7c8d9e0f1a2b"],
    )
    result: str = Field(
        description="The result, once state is done.",
        examples=["/v1/jobs/3f2a9c0e1b2d4c5f8a6b7c8d9e0f1a2b/result"],
    )
    events: str = Field(
        description="Server-sent progress events.",
        examples=["/v1/jobs/3f2a9c0e1b2d4c5f8a6b7c8d9e0f1a2b/events"],
    )
    resubmit: str = Field(
        description="POST here to run an interrupted, failed or cancelled job again.",
        examples=["/v1/jobs/3f2a9c0e1b2d4c5f8a6b7c8d9e0f1a2b/resubmit"],
    )
    report: str = Field(
        default="",
        description=(
            "The design-review report once done (analysis and recommendation jobs), "
            "?format=html or pdf."
        ),
        examples=["/v1/jobs/3f2a9c0e1b2d4c5f8a6b7c8d9e0f1a2b/report"],
    )


_ID_EX = "3f2a9c0e1b2d4c5f8a6b7c8d9e0f1a2b"
_T_EX = "2025-01-31T12:00:00Z"


class JobStatus(BaseModel):
    """State of a job (also the body of every 202 Accepted)."""

    model_config = OUT
    id: str = Field(description="Job id, 32 hex digits.", examples=[_ID_EX])
    kind: str = Field(
        description="Job kind: sweep, analysis or recommendation.",
        examples=["sweep"],
    )
    state: JobStateLit = Field(
        description=(
            "queued (waiting for a worker), running, done (result available), failed "
            "(see error), cancelled, interrupted (the server stopped while it ran; POST "
            ".../resubmit)."
        ),
        examples=["running"],
    )
    progress: float = Field(
        ge=0.0,
        le=1.0,
        description="Fraction of the work done, 0 to 1 (dimensionless).",
        examples=[0.35],
    )
    cancel_requested: bool = Field(
        description="A cancel was requested (the job stops at its next check).",
        examples=[False],
    )
    created_at: datetime = Field(description="Submission time (UTC, ISO 8601).", examples=[_T_EX])
    started_at: datetime | None = Field(
        description="When a worker started it (UTC), or null.", examples=[_T_EX]
    )
    finished_at: datetime | None = Field(
        description="When it reached done/failed/cancelled/interrupted (UTC), or null.",
        examples=[_T_EX],
    )
    updated_at: datetime = Field(description="Last change (UTC).", examples=[_T_EX])
    error: JobError | None = Field(
        description="Why it failed, was cancelled or interrupted; null otherwise."
    )
    resubmitted_from: str | None = Field(
        description="Id of the job this one re-runs, or null.", examples=[_ID_EX]
    )
    resubmitted_as: str | None = Field(
        description="Id of the job that re-runs this one, or null.",
        examples=[_ID_EX],
    )
    owner: str | None = Field(
        description=(
            "Name of the user who submitted it; null in single-user mode and for jobs "
            "made before users existed."
        ),
        examples=["alice"],
    )
    links: JobLinks = Field(description="Related URLs.")


class JobPage(BaseModel):
    """One page of jobs, newest first."""

    model_config = OUT
    items: list[JobStatus] = Field(description="The jobs of this page, newest first.")
    total: int = Field(ge=0, description="Jobs matching the filters (count).", examples=[42])
    limit: int = Field(ge=1, description="Page size asked for (count).", examples=[20])
    offset: int = Field(ge=0, description="Index of the first item (count).", examples=[0])
    next_offset: int | None = Field(
        description="Offset of the next page, null on the last page.", examples=[20]
    )


class JobEvent(BaseModel):
    """Data of one server-sent event (``event:`` is the type, ``id:`` the sequence number)."""

    model_config = OUT
    seq: int = Field(
        ge=1,
        description="Per-job sequence number, also the SSE id; resume with Last-Event-ID.",
        examples=[7],
    )
    job_id: str = Field(description="Job id.", examples=[_ID_EX])
    type: Literal["state", "progress"] = Field(
        description="state (a state change) or progress.", examples=["progress"]
    )
    state: JobStateLit = Field(description="Job state after this event.", examples=["running"])
    progress: float = Field(
        ge=0.0,
        le=1.0,
        description="Fraction done, 0 to 1 (dimensionless).",
        examples=[0.5],
    )
    message: str | None = Field(
        description=(
            "Reason of a failed/cancelled/interrupted state, the phase of a progress "
            "event, else null."
        ),
        examples=[None],
    )
    at: datetime = Field(description="Time of the event (UTC).", examples=[_T_EX])
    phase: str | None = Field(
        default=None,
        description=("What the job is doing (progress events), in words."),
        examples=["case 1/2 (μ = 0.6): sampling 32 designs"],
    )
    elapsed_s: float | None = Field(
        default=None,
        ge=0.0,
        description="Running time so far (s); null before the job started.",
        examples=[12.5],
        json_schema_extra=unit_extra("s"),
    )
    eta_s: float | None = Field(
        default=None,
        ge=0.0,
        description=(
            "Estimated time left (s), from the progress so far (elapsed × (1 − f) / f); "
            "null until 2 % is done."
        ),
        examples=[40.0],
        json_schema_extra=unit_extra("s"),
    )
    heartbeat: bool = Field(
        default=False,
        description=(
            "True for a repeat of the latest progress with fresh elapsed_s and eta_s, "
            "sent when nothing new happened for 1 s (not stored; its id is the latest "
            "event's)."
        ),
        examples=[False],
    )


def job_result_type(kinds: KindRegistry) -> Any:
    """Type of ``GET /v1/jobs/{id}/result``: a union over the kinds, discriminated by kind."""
    variants = [
        create_model(
            f"{camel(k.name)}JobResult",
            __config__=OUT,
            __doc__=f"Result of a finished {k.name} job, with the request it answers.",
            kind=(
                Literal[k.name],
                Field(description="Job kind.", examples=[k.name]),
            ),
            job_id=(
                str,
                Field(
                    description="Job id (32 hex digits).",
                    examples=["3f2a9c0e1b2d4c5f8a6b7c8d9e0f1a2b"],
                ),
            ),
            request=(k.request_model, Field(description="The request the job ran.")),
            result=(k.result_schema, Field(description=f"The {k.name} result.")),
        )
        for k in kinds
    ]
    if len(variants) == 1:
        return variants[0]
    return Annotated[Union[tuple(variants)], Field(discriminator="kind")]  # noqa: UP007
