"""A finished job as files: ``GET /v1/jobs/{id}/fmu`` (the FMU of an fmu_export job) and
``GET /v1/jobs/{id}/export.zip`` (the result tables of an analysis, sweep, map or
recommendation as CSV with the units in the column names, plus the JSON).

Every route takes its job from ``JobDep`` (401 without a valid key where one is needed, 404 for
another user's job) and answers 409 until the job is done or for a kind without that file.
"""

import base64
from typing import Any

from fastapi import APIRouter, Depends, Response
from fastapi.concurrency import run_in_threadpool

from ..deps import JobDep, StoreDep, current_user
from ..manager import Conflict
from ..responses import E401, E404, E409, E422, JOB, V1
from ..store import JobRecord, JobStore

__all__ = ["router", "JOB_FMU", "JOB_EXPORT_ZIP"]

JOB_FMU = JOB + "/fmu"
JOB_EXPORT_ZIP = JOB + "/export.zip"

router = APIRouter(
    prefix=V1, tags=["exports"], dependencies=[Depends(current_user)], responses={401: E401}
)


async def _done_result(job: JobRecord, store: JobStore, kinds: tuple[str, ...], what: str) -> dict:
    """The stored result of a finished job of one of ``kinds`` (409 otherwise)."""
    if job.kind not in kinds:
        raise Conflict(f"{job.kind} jobs have no {what} ({', '.join(kinds)} jobs have)")
    if job.state != "done":
        why = f": {job.error_reason}" if job.error_reason else ""
        raise Conflict(f"job {job.id} is {job.state}{why}; the {what} exists once it is done")
    result = await run_in_threadpool(store.get_result, job.id)
    if result is None:
        raise Conflict(f"job {job.id} has no stored result")
    return result


def _attachment(body: bytes, media_type: str, name: str) -> Response:
    return Response(
        body,
        media_type=media_type,
        headers={"Content-Disposition": f'attachment; filename="{name}"'},
    )


def _binary(media_type: str, what: str) -> dict[str, Any]:
    return {
        "content": {
            media_type: {"schema": {"type": "string", "format": "binary", "description": what}}
        },
        "description": what,
    }


@router.get(
    JOB_FMU,
    name="get_job_fmu",
    response_class=Response,
    responses={
        200: _binary("application/octet-stream", "The FMU file (FMI 2.0, a zip archive)."),
        404: E404,
        409: E409,
        422: E422,
    },
    summary="The FMU of a finished fmu_export job",
    description=(
        "The FMI 2.0 FMU an fmu_export job (`POST /v1/exports/fmu`) built, as a file "
        "(`Content-Disposition: attachment`, name <model>-<cs|me>.fmu). 409 until the job is "
        "done and for other kinds; a failed job's reason (e.g. no C compiler on the server) is "
        "in its status."
    ),
)
async def get_job_fmu(job: JobDep, store: StoreDep) -> Response:
    result = await _done_result(job, store, ("fmu_export",), "FMU")
    data = base64.b64decode(result["fmu_base64"])
    return _attachment(data, "application/octet-stream", result["file_name"])


@router.get(
    JOB_EXPORT_ZIP,
    name="get_job_export_zip",
    response_class=Response,
    responses={
        200: _binary(
            "application/octet-stream", "A zip archive of CSV and JSON files of the job's result."
        ),
        404: E404,
        409: E409,
        422: E422,
    },
    summary="The result of a finished analysis, sweep, map or recommendation as files",
    description=(
        "A zip of the job's result tables as CSV, the unit in every column name that has one "
        "(speed_kmh, theta1_deg, `k_t1 [N/m]`), and result.json (the request and the stored "
        "result). analysis: branches.csv (one row per cycle of each branch: branch, run, "
        "point, stable, speed_kmh, period_s, amplitude per wheel in deg, floquet_1_abs) and "
        "special_points.csv (HB, LPC, PD, NS, TIP with MatCont's labels, numbered HB1, LPC1, "
        "...), with the same rows as JSON. These are written from the stored report, which "
        "keeps the largest Floquet multiplier modulus only and no cycle states: one multiplier "
        "column, and no restart from them (`shimmy analyze --export` writes the full files). "
        "sweep: amplitudes.csv (per speed and excitation) and coexistence.csv; map: map.csv "
        "(per axle and grid point); recommendation: recommendations.csv (per adhesion case). "
        "409 until the job is done and for other kinds."
    ),
)
async def get_job_export_zip(job: JobDep, store: StoreDep) -> Response:
    from ..export_files import EXPORT_KINDS, export_zip

    result = await _done_result(job, store, EXPORT_KINDS, "result files")
    body = await run_in_threadpool(export_zip, job.kind, job.id, job.request, result)
    # served as octet-stream like the FMU: generated clients (openapi-python-client) have no
    # application/zip response type and would leave the route out
    return _attachment(body, "application/octet-stream", f"shimmy-{job.kind}-{job.id}.zip")
