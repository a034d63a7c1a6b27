"""Responses the routers share: the documented error answers (OpenAPI ``responses``) and the
job status body of every ``202 Accepted``."""

from __future__ import annotations

from typing import Any

from fastapi.responses import JSONResponse

from .schemas import ErrorResponse, JobError, JobLinks, JobStatus, ValidationErrorResponse
from .settings import Settings
from .store import JobRecord

__all__ = [
    "V1",
    "JOBS",
    "JOB",
    "JOB_RESULT",
    "JOB_EVENTS",
    "JOB_RESUBMIT",
    "JOB_REPORT",
    "job_url",
    "E400",
    "E401",
    "E404",
    "E409",
    "E413",
    "E422",
    "E429",
    "E503",
    "E503_JOBS",
    "E504",
    "LOCATION",
    "job_links",
    "job_status",
    "accepted",
]

#: Prefix of the versioned API and the job routes under it (``{job_id}``: the job id).
V1 = "/v1"
JOBS = "/jobs"
JOB = "/jobs/{job_id}"
JOB_RESULT = JOB + "/result"
JOB_EVENTS = JOB + "/events"
JOB_RESUBMIT = JOB + "/resubmit"
JOB_REPORT = JOB + "/report"


def job_url(path: str, job_id: str) -> str:
    """Absolute path of a job route: ``job_url(JOB, id)`` -> ``/v1/jobs/{id}``."""
    return V1 + path.format(job_id=job_id)


_BODY_LIMIT = Settings.__dataclass_fields__["max_body_bytes"].default

E401: dict[str, Any] = {
    "model": ErrorResponse,
    "headers": {
        "WWW-Authenticate": {
            "description": "The scheme to use.",
            "schema": {"type": "string", "examples": ['Bearer realm="shimmy"']},
        }
    },
    "description": (
        "No API key, or one that is malformed, unknown, wrong or revoked: send "
        "`Authorization: Bearer KEY` (keys: `shimmy users add NAME`)."
    ),
}
E404: dict[str, Any] = {
    "model": ErrorResponse,
    "description": "No such job or model (another user's job answers the same).",
}
E409: dict[str, Any] = {
    "model": ErrorResponse,
    "description": "The job is not in a state that allows this.",
}
E422: dict[str, Any] = {
    "model": ValidationErrorResponse,
    "description": "Invalid request; each entry names its field.",
}
RETRY_AFTER = {
    "Retry-After": {
        "description": "Seconds to wait (integer).",
        "schema": {"type": "integer", "examples": [30]},
    }
}
E503: dict[str, Any] = {
    "model": ErrorResponse,
    "headers": RETRY_AFTER,
    "description": (
        "Busy: too many jobs queued or running (max_pending_jobs), every synchronous slot busy "
        "with its waiting line full, or the job store unavailable; retry after Retry-After s."
    ),
}
E503_JOBS: dict[str, Any] = {
    "model": ErrorResponse,
    "headers": RETRY_AFTER,
    "description": (
        "Too many jobs queued or running (max_pending_jobs), or the job store unavailable; retry "
        "after Retry-After s."
    ),
}
E429: dict[str, Any] = {
    "model": ErrorResponse,
    "headers": RETRY_AFTER,
    "description": (
        "Too many submissions with this API key (rate_limit_per_min, rate_limit_burst), or the "
        "user already has max_user_jobs jobs queued or running; retry after Retry-After s."
    ),
}
E504: dict[str, Any] = {
    "model": ErrorResponse,
    "description": (
        "The synchronous computation did not finish within sync_timeout_s and was stopped; send "
        "'Prefer: respond-async' to run it as a job."
    ),
}
E400: dict[str, Any] = {
    "model": ErrorResponse,
    "description": "The body could not be read (not UTF-8 JSON).",
}
E413: dict[str, Any] = {
    "model": ErrorResponse,
    "description": (
        f"The body exceeds the size limit (max_body_bytes, default {_BODY_LIMIT // 1024**2} MiB)."
    ),
}
LOCATION = {
    "Location": {
        "description": "URL of the job status: /v1/jobs/{id}.",
        "schema": {"type": "string"},
    }
}
#: The documented answers of a route that queues a job (202 + Location, or why not).
JOB_ACCEPTED: dict[int, Any] = {
    202: {"headers": LOCATION, "description": "Job queued."},
    400: E400,
    413: E413,
    422: E422,
    429: E429,
    503: E503_JOBS,
}


def job_links(job_id: str) -> JobLinks:
    """Relative URLs of a job: status, result, events, resubmit."""
    return JobLinks(
        self=job_url(JOB, job_id),
        result=job_url(JOB_RESULT, job_id),
        events=job_url(JOB_EVENTS, job_id),
        resubmit=job_url(JOB_RESUBMIT, job_id),
        report=job_url(JOB_REPORT, job_id),
    )


def job_status(rec: JobRecord) -> JobStatus:
    """The API's view of a stored job."""
    err = (
        JobError(type=rec.error_type or "Error", reason=rec.error_reason or "")
        if rec.error_reason
        else None
    )
    return JobStatus(
        id=rec.id,
        kind=rec.kind,
        state=rec.state,
        progress=rec.progress,
        cancel_requested=rec.cancel_requested,
        created_at=rec.created_at,
        started_at=rec.started_at,
        finished_at=rec.finished_at,
        updated_at=rec.updated_at,
        error=err,
        resubmitted_from=rec.resubmitted_from,
        resubmitted_as=rec.resubmitted_as,
        owner=rec.owner,
        links=job_links(rec.id),
    )


def accepted(rec: JobRecord) -> JSONResponse:
    """``202 Accepted`` with the job status and ``Location: /v1/jobs/{id}``."""
    return JSONResponse(
        status_code=202,
        content=job_status(rec).model_dump(mode="json"),
        headers={"Location": job_url(JOB, rec.id)},
    )
