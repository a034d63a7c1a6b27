"""Job kind "fmu_export": an FMI 2.0 FMU of a model and a parameter set (always a job).

Wraps :func:`dynamics.fmu.export_fmu`. The parameter set is the request's (model, preset,
parameters in edge units, tyre), or that of a finished job of the caller named in the request:
a recommendation (its parameter set with the recommended design and that case's adhesion
applied) or a calibration (its parameter set with the fitted values applied). At submission
(:attr:`app.service.kind_registry.JobKind.prepare`) the named job's values are copied into the
request (``applied``), so the stored request is complete; parameters given explicitly win.

The job checks everything but the compiler at submission (422 naming the field, 404 for a job
the caller cannot see, 409 for one that is not done), so a queued export costs one compile (about
2 s, an FMU of about 40 KB). The FMU is built in a temporary directory that is removed whatever
happens; the result carries its bytes (base64), served as a file by ``GET /v1/jobs/{id}/fmu``.
A missing compiler fails the job with that reason.
"""

from __future__ import annotations

import base64
import hashlib
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, TypeAdapter

from dynamics import ParameterError, get_model
from dynamics.described import described
from dynamics.fmu import export_fmu

from ..kind_registry import CancelCheck, JobKind, ProgressCallback, register_kind
from ..manager import Conflict, NotFound
from ..responses import E404, E409
from ..schemas import request_union
from ..schemas.tyre import apply_request_tyre
from .calibrated import fitted_values

__all__ = ["FmuExportRequest", "FmuExportResult", "run", "check", "prepare", "KIND"]

_ID = r"^[0-9a-f]{32}$"
MAX_INDEX = 15


@dataclass
class FmuExportResult:
    """An FMI 2.0 FMU of a model: what it was made from and its bytes (the file itself is
    ``GET /v1/jobs/{id}/fmu``)."""

    model: str = described("Model of the FMU.", example="dual_axle_9dof")
    kind: str = described(
        "'cs' (Co-Simulation, RK4 at 1 ms inside the FMU) or 'me' (Model Exchange).", example="cs"
    )
    file_name: str = described("File name of the download.", example="dual_axle_9dof-cs.fmu")
    size_bytes: int = described("Size of the FMU file.", unit="B", example=39724)
    sha256: str = described("SHA-256 of the FMU file (hex).", example="9f86d081884c7d65")
    guid: str = described(
        "The FMU's GUID: it names the content (same model, parameters, kind and code: same GUID).",
        example="{d0e16443-bc49-1e54-8163-90f21b233a70}",
    )
    variables: int = described("Model variables in modelDescription.xml (count).", example=74)
    export_seconds: float = described("Wall time of the export.", unit="s", example=2.1)
    parameters: dict[str, float] = described(
        "The parameter set in the FMU: edge name -> value in its edge unit (see GET /v1/models).",
        example={"caster_deg": 2.0},
    )
    source: str = described(
        "Where the values came from: 'request', or the recommendation or calibration job.",
        example="request",
    )
    fmu_base64: str = described(
        "The FMU file (a zip archive), base64-encoded; the same bytes as GET /v1/jobs/{id}/fmu.",
        example="UEsDBBQAAAAIAA==",
    )


def _fields(model) -> dict[str, Any]:
    return {
        "kind": (
            Literal["cs", "me"],
            Field(
                default="cs",
                description=(
                    "FMU kind: cs (Co-Simulation: the FMU integrates with RK4 at 1 ms, "
                    "sub-stepping any communication step) or me (Model Exchange: states and "
                    "derivatives for the importer's integrator)."
                ),
                examples=["cs"],
            ),
        ),
        "recommendation_job_id": (
            str | None,
            Field(
                default=None,
                pattern=_ID,
                description=(
                    "A finished recommendation job of the caller, same model: its parameter set "
                    "with the recommended design and that case's adhesion goes into the FMU."
                ),
                examples=[None],
            ),
        ),
        "recommendation_index": (
            int,
            Field(
                default=0,
                ge=0,
                le=MAX_INDEX,
                strict=True,
                description=(
                    "Which recommendation of that job (one per adhesion case, in its order; "
                    "count, from 0)."
                ),
                examples=[0],
            ),
        ),
        "calibration_job_id": (
            str | None,
            Field(
                default=None,
                pattern=_ID,
                description=(
                    "A finished calibration job of the caller, same model: its parameter set "
                    "with the fitted values goes into the FMU."
                ),
                examples=[None],
            ),
        ),
        "applied": (
            dict[str, float] | None,
            Field(
                default=None,
                description=(
                    "Values of the named job (edge names and units), filled at submission; "
                    "applied after the preset, before parameters."
                ),
                examples=[None],
            ),
        ),
        "source": (
            str | None,
            Field(
                default=None,
                max_length=200,
                description="Where applied came from (filled at submission).",
                examples=[None],
            ),
        ),
    }


FmuExportRequest: Any = request_union(
    "fmu_export", _fields, "FMI 2.0 FMU of a model and a parameter set", with_mu=False
)
_ADAPTER: TypeAdapter = TypeAdapter(FmuExportRequest)


def _parameter_set(req: Any):
    """(model, parameter set, the request's own overrides) of a validated request."""
    model = get_model(req.model)
    overrides = req.parameters.model_dump(exclude_unset=True)
    given = {**(req.applied or {}), **overrides}
    ps = model.param_set(given, preset=req.preset)
    return model, apply_request_tyre(model, ps, req.tyre, given), overrides


def check(req: Any) -> None:
    """The parameter set can be built (422 naming the field); at most one source job."""
    if req.recommendation_job_id and req.calibration_job_id:
        raise ParameterError(
            "calibration_job_id", "name a recommendation or a calibration job, not both"
        )
    if req.applied and not (req.recommendation_job_id or req.calibration_job_id):
        raise ParameterError("applied", "filled from the named job; give parameters instead")
    _parameter_set(req)


def _source_job(store: Any, job_id: str, kind: str, model: str) -> tuple[Any, dict]:
    """The caller's finished job of ``kind`` and its result; 404 / 409 / 422."""
    rec = store.get(job_id) if store is not None else None
    if rec is None:
        raise NotFound(f"job {job_id} not found")
    field = f"{kind}_job_id"
    if rec.kind != kind:
        raise ParameterError(field, f"job {job_id} is a {rec.kind} job, not a {kind}")
    if rec.state != "done":
        raise Conflict(f"{kind} job {job_id} is {rec.state}, not done; export it once it is")
    if rec.request.get("model") != model:
        raise ParameterError(field, f"{kind} job {job_id} is of model {rec.request.get('model')!r}")
    return rec, store.get_result(job_id) or {}


def _from_recommendation(req: dict, store: Any) -> tuple[Any, dict]:
    rec, result = _source_job(store, req["recommendation_job_id"], "recommendation", req["model"])
    items = result.get("recommendations") or []
    i = req.get("recommendation_index", 0)
    if i >= len(items):
        raise ParameterError(
            "recommendation_index", f"job {rec.id} has {len(items)} recommendation(s)"
        )
    item = items[i]
    model = get_model(req["model"])
    specs = {s.name: s for s in model.params}
    values = dict(item.get("recommended") or {})
    for name, mu in zip(model.adhesion_params, item.get("mu") or []):
        values[specs[name].edge_name] = mu
    return rec, values


def _from_calibration(req: dict, store: Any) -> tuple[Any, dict]:
    rec, result = _source_job(store, req["calibration_job_id"], "calibration", req["model"])
    if result.get("status") != "ok":
        raise ParameterError("calibration_job_id", f"calibration job {rec.id} has no usable fit")
    return rec, fitted_values(result)


def prepare(request: dict, store: Any) -> dict:
    """The request with the named job's values in ``applied`` (and its preset and tyre when
    the request gives none); unchanged without a named job."""
    if request.get("recommendation_job_id"):
        rec, values = _from_recommendation(request, store)
    elif request.get("calibration_job_id"):
        rec, values = _from_calibration(request, store)
    else:
        return {**request, "applied": None, "source": None}
    base = rec.request
    out = dict(request)
    out["applied"] = {**(base.get("parameters") or {}), **values}
    out["source"] = f"{rec.kind} job {rec.id}"
    if out.get("preset") is None:
        out["preset"] = base.get("preset")
    if out.get("tyre") is None and base.get("tyre") is not None:
        out["tyre"] = base["tyre"]
    check(_ADAPTER.validate_python(out))  # the job's values in this model's ranges (422)
    return out


def run(request: dict, progress: ProgressCallback, cancel_check: CancelCheck) -> dict:
    """Job function: validated request dict -> :class:`FmuExportResult` as a dict."""
    req = _ADAPTER.validate_python(request)
    model, ps, overrides = _parameter_set(req)
    progress(0.1, "generating and compiling the FMU's C")
    calibration = {"source": req.source, "values": req.applied} if req.applied else None
    name = f"{model.name}-{req.kind}.fmu"
    with tempfile.TemporaryDirectory(prefix="shimmy-fmu-job-") as tmp:
        info = export_fmu(
            model,
            ps,
            Path(tmp) / name,
            kind=req.kind,
            preset=req.preset,
            overrides=overrides,
            calibration=calibration,
        )
        data = info.path.read_bytes()
    return {
        "model": model.name,
        "kind": info.kind,
        "file_name": name,
        "size_bytes": len(data),
        "sha256": hashlib.sha256(data).hexdigest(),
        "guid": info.guid,
        "variables": info.variables,
        "export_seconds": info.seconds,
        "parameters": ps.edge_dict(),
        "source": req.source or "request",
        "fmu_base64": base64.b64encode(data).decode("ascii"),
    }


KIND = register_kind(
    JobKind(
        name="fmu_export",
        request_model=FmuExportRequest,
        run=run,
        result_schema=FmuExportResult,
        path="/v1/exports/fmu",
        operation_id="create_fmu_export",
        tag="exports",
        summary="FMI 2.0 FMU (Co-Simulation or Model Exchange) of a parameter set",
        description=(
            "Builds an FMI 2.0 FMU of the model for Simulink, Dymola, OpenModelica or "
            "CarMaker: modelDescription.xml, the C sources and a Linux x86_64 binary compiled "
            "at export; variables under the edge names and units (speed_kmh and mu1.. as "
            "inputs, kingpin angles in deg as outputs). The parameter set is the request's, or "
            "that of a finished recommendation (recommended design applied) or calibration "
            "(fitted values applied) job of the caller: 404 for a job the caller cannot see, "
            "409 for one not done, 422 naming the field for an unknown parameter or a value "
            "out of range. The file: `GET /v1/jobs/{id}/fmu` once the job is done; without a "
            "C compiler on the server the job fails with that reason."
        ),
        check=check,
        prepare=prepare,
        responses={404: E404, 409: E409},
    )
)
