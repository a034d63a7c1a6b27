"""A recommendation on calibrated parameters: ``calibration_job_id`` in the request.

At submission (:attr:`app.service.kind_registry.JobKind.prepare`) the named job must be a finished
calibration of the same model; its fitted values become the nominal parameters (parameters
given explicitly in the request win), and its 95 % intervals
(:func:`optimizer.calibration.uncertainty_box`: profile, else Wald, a flat side replaced by the
fit's bound) are stored in the request as ``calibration_intervals``, where the robust design
reads the uncertainty. The stored request is complete: a resubmission needs no other job.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import Field

from dynamics.errors import ParameterError
from optimizer.calibration import uncertainty_box

__all__ = ["calibration_fields", "fitted_values", "from_calibration"]

_ID = r"^[0-9a-f]{32}$"


def calibration_fields() -> dict[str, Any]:
    """The two request fields (pydantic create_model form)."""
    Pair = Annotated[
        list[Annotated[float, Field(strict=True, allow_inf_nan=False)]],
        Field(min_length=2, max_length=2),
    ]
    return {
        "calibration_job_id": (
            str | None,
            Field(
                default=None,
                pattern=_ID,
                description=(
                    "A finished calibration job of this model: its fitted values become the "
                    "nominal parameters and its 95 % intervals the uncertainty "
                    "(calibration_intervals), which the robust design's box takes (with mu_range "
                    "or uncertain, or without mu_cases)."
                ),
                examples=[None],
            ),
        ),
        "calibration_intervals": (
            dict[str, Pair] | None,
            Field(
                default=None,
                description=(
                    "95 % intervals [lo, hi] of calibrated parameters (edge names and units), "
                    "filled from calibration_job_id at submission."
                ),
                examples=[None],
            ),
        ),
    }


def fitted_values(result: dict) -> dict[str, float]:
    """{edge name: fitted value (edge unit)} of a finished calibration's result."""
    return {k: p["value"] for k, p in result["parameters"].items()}


def from_calibration(request: dict, store: Any) -> dict:
    """The request with the named calibration's fitted values and intervals (module
    docstring); raises ParameterError("calibration_job_id") when it cannot be used."""
    job_id = request.get("calibration_job_id")
    if not job_id:
        return request
    field = "calibration_job_id"
    rec = store.get(job_id) if store is not None else None
    if rec is None:
        raise ParameterError(field, f"no job {job_id}")
    if rec.kind != "calibration":
        raise ParameterError(field, f"job {job_id} is a {rec.kind} job, not a calibration")
    if rec.state != "done":
        raise ParameterError(field, f"calibration job {job_id} is {rec.state}, not done")
    if rec.request.get("model") != request.get("model"):
        raise ParameterError(
            field, f"calibration job {job_id} fitted model {rec.request.get('model')!r}"
        )
    result = store.get_result(job_id)
    if not result or result.get("status") != "ok":
        raise ParameterError(field, f"calibration job {job_id} has no usable fit")
    fitted = fitted_values(result)
    out = dict(request)
    out["parameters"] = {**fitted, **(request.get("parameters") or {})}
    out["calibration_intervals"] = {k: list(v) for k, v in uncertainty_box(result).items()}
    return out
