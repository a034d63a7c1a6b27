"""``POST /v1/calibrations/csv``: a calibration job from a ``text/csv`` upload.

The CSV file is the body (``curl --data-binary @data.csv -H 'Content-Type: text/csv'``); the
other fields of the calibration request are query parameters (``fit=M,c_l1``, ``mu=0.8``,
``bounds=M=30:90``, ...). The request is the JSON one of ``POST /v1/calibrations`` with the file
in ``csv``: the same checks (422 naming the row and the column), the same job.
"""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Query, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import TypeAdapter, ValidationError

from dynamics import ParameterError
from dynamics.registry import DEFAULT_MODEL
from optimizer import parse_bounds_text

from ..deps import ManagerDep, SubmitterDep
from ..handlers import FieldProblem
from ..kind_registry import KindRegistry
from ..responses import E401, JOB_ACCEPTED, V1
from ..schemas import ErrorResponse, JobStatus
from .kinds import submit_job

__all__ = ["csv_router"]

_CSV_BODY = {
    "requestBody": {
        "required": True,
        "description": "The measurements: CSV text with a header line (see the JSON route).",
        "content": {"text/csv": {"schema": {"type": "string", "maxLength": 400000}}},
    }
}


def _query_mu(text: str | None) -> Any:
    if text is None:
        return None
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise FieldProblem(["query", "mu"], f"not a number list: {text!r}", "value_error") from None
    return vals[0] if len(vals) == 1 else vals


def csv_router(kinds: KindRegistry) -> APIRouter:
    """The CSV-upload route of the calibration kind (empty router if it is not registered)."""
    router = APIRouter(prefix=V1, tags=["calibrations"])
    kind = kinds.get("calibration")
    if kind is None:
        return router
    adapter: TypeAdapter = TypeAdapter(kind.request_model)

    @router.post(
        "/calibrations/csv",
        name="create_calibration_csv",
        summary="Calibrate from a CSV upload (text/csv body; always a job)",
        description=(
            "The calibration of `POST /v1/calibrations` with the data as a `text/csv` body and "
            "the other fields as query parameters. 202 Accepted with the job status."
        ),
        status_code=202,
        response_model=JobStatus,
        responses={
            **JOB_ACCEPTED,
            401: E401,
            415: {"model": ErrorResponse, "description": "The body is not text/csv."},
        },
        openapi_extra=_CSV_BODY,
    )
    async def create_calibration_csv(
        request: Request,
        manager: ManagerDep,
        user: SubmitterDep,
        fit: Annotated[str, Query(description="Parameters to fit, comma list.", examples=["M"])],
        model: Annotated[str, Query(description="Model name.", examples=["dual_axle_9dof"])] = (
            DEFAULT_MODEL
        ),
        mu: Annotated[
            str | None, Query(description="Adhesion, one or per wheel.", examples=[0.8])
        ] = None,
        bounds: Annotated[
            list[str] | None, Query(description="NAME=LO:HI in edge units.", examples=["M=30:90"])
        ] = None,
        preset: Annotated[str | None, Query(description="Model preset.", examples=[None])] = None,
        starts: Annotated[int, Query(ge=1, le=64, description="Starts.", examples=[20])] = 20,
        seed: Annotated[
            int, Query(ge=0, le=2**31 - 1, description="Sobol seed.", examples=[0])
        ] = 0,
    ) -> JSONResponse:
        ctype = request.headers.get("content-type", "").split(";")[0].strip().lower()
        if ctype != "text/csv":
            return JSONResponse(status_code=415, content={"detail": "send the CSV as text/csv"})
        raw = await request.body()
        try:
            text = raw.decode("utf-8-sig")
        except UnicodeDecodeError:
            raise FieldProblem(["body"], "the CSV is not UTF-8 text", "value_error") from None
        try:
            parsed = {k: list(v) for k, v in parse_bounds_text(bounds).items()}
        except ParameterError as exc:
            raise FieldProblem(["query", "bounds"], exc.reason, "value_error") from None
        body: dict[str, Any] = {
            "model": model,
            "fit": [f.strip() for f in fit.split(",") if f.strip()],
            "csv": text,
            "starts": starts,
            "seed": seed,
        }
        if parsed:
            body["bounds"] = parsed
        if preset is not None:
            body["preset"] = preset
        if mu is not None:
            body["mu"] = _query_mu(mu)
        try:
            req = adapter.validate_python(body)
        except ValidationError as exc:
            errs = []
            for e in exc.errors():
                loc = list(e.get("loc", ()))
                if loc and loc[0] == model:
                    loc = loc[1:]
                where = "body" if loc and loc[0] == "csv" else "query"
                errs.append({**e, "loc": [where, *loc]})
            raise RequestValidationError(errs) from None
        return submit_job(kind, req, manager, user)

    return router
