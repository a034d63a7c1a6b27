"""Request fields of a robust recommendation on ``POST /v1/recommendations``.

``mu_range`` (adhesion range for every wheel, or one per axle), ``uncertain`` ({edge name:
[lo, hi]} in edge units), ``calibration`` (a calibration result: its ``parameters.NAME``
``ci95_profile`` / ``ci95`` intervals) and ``audit_samples``. Any of the first three makes the
request robust: one design for the whole box instead of one per ``mu_cases`` entry; so does a
``calibration_job_id`` without ``mu_cases`` (:mod:`.calibrated`: the job's fitted values become
the nominal parameters and its 95 % intervals, stored as ``calibration_intervals``, join the
box). The box is validated by :func:`optimizer.uncertainty.build_box` before the job is queued
(422 naming the field: ``mu_range``, ``uncertain.NAME``, ``calibration.parameters.NAME``,
``calibration_intervals.NAME``).
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import Field, WithJsonSchema

from dynamics import ParameterError
from optimizer.uncertainty import MAX_UNCERTAIN, UncertainBox, build_box

__all__ = ["robust_fields", "is_robust", "robust_box", "MIN_AUDIT", "MAX_AUDIT"]

#: Bounds of ``audit_samples``.
MIN_AUDIT, MAX_AUDIT = 64, 8192

_Num = Annotated[float, Field(strict=True, allow_inf_nan=False)]
_Pair = Annotated[list[_Num], Field(min_length=2, max_length=2)]


#: What the ``calibration`` field reads of a calibration result (other keys are allowed and
#: ignored); validated by :func:`optimizer.uncertainty.build_box` (422 naming the path).
_CALIBRATION_SCHEMA: dict[str, Any] = {
    "type": "object",
    "description": "A calibration result (shimmy calibrate --json, or GET /v1/jobs/{id}/result"
    "'s result of a calibration job); only its parameters are read.",
    "properties": {
        "parameters": {
            "type": "object",
            "description": "Fitted parameters by edge name.",
            "additionalProperties": {
                "type": "object",
                "description": "One fitted parameter (edge unit of the parameter).",
                "properties": {
                    "ci95_profile": {
                        "type": ["array", "null"],
                        "items": {"type": ["number", "null"]},
                        "description": "Profile-likelihood 95 % interval [lo, hi] (edge unit).",
                    },
                    "ci95": {
                        "type": ["array", "null"],
                        "items": {"type": ["number", "null"]},
                        "description": "Wald 95 % interval [lo, hi] (edge unit), for a missing "
                        "profile end.",
                    },
                    "bounds": {
                        "type": "array",
                        "items": {"type": "number"},
                        "description": "The fit's bounds [lo, hi] (edge unit), for a flat side.",
                    },
                },
            },
        }
    },
    "required": ["parameters"],
}


def robust_fields(model) -> dict[str, Any]:
    """The robust fields of a recommendation request variant for ``model``."""
    axles = len(model.axles)
    per_axle = len(model.adhesion_params) == len(model.wheels) and axles > 1
    specs = {s.name: s for s in model.params}
    lo = max(specs[a].lo for a in model.adhesion_params)
    hi = min(specs[a].hi for a in model.adhesion_params)
    Mu = Annotated[float, Field(ge=lo, le=hi, strict=True, allow_inf_nan=False)]
    MuPair = Annotated[list[Mu], Field(min_length=2, max_length=2)]
    mu_t = MuPair | Annotated[list[MuPair], Field(min_length=axles, max_length=axles)]
    return {
        "mu_range": (
            (mu_t if per_axle else MuPair) | None,
            Field(
                default=None,
                description=(
                    "Robust design: road adhesion range [lo, hi] for every wheel"
                    + (f", or one [lo, hi] per axle ({axles})" if per_axle else "")
                    + f" (dimensionless, lo < hi, in [{lo:g}, {hi:g}]). One "
                    "design for the whole range instead of one per mu_cases entry."
                ),
                examples=[[0.4, 0.8]],
            ),
        ),
        "uncertain": (
            Annotated[dict[str, _Pair], Field(max_length=MAX_UNCERTAIN)] | None,
            Field(
                default=None,
                description=(
                    "Robust design: uncertain parameters by edge name, each [lo, hi] in the "
                    "parameter's edge unit (see GET /v1/models); not a design variable, not "
                    "adhesion (use mu_range)."
                ),
                examples=[{"M": [40.0, 65.0]}],
            ),
        ),
        "calibration": (
            Annotated[dict[str, Any], WithJsonSchema(_CALIBRATION_SCHEMA)] | None,
            Field(
                default=None,
                description=(
                    "Robust design: a calibration result (shimmy calibrate --json) whose "
                    "parameters' 95 % intervals (ci95_profile, else ci95) become uncertain "
                    "intervals; an explicit 'uncertain' interval wins."
                ),
                examples=[None],
            ),
        ),
        "audit_samples": (
            int,
            Field(
                default=2048,
                ge=MIN_AUDIT,
                le=MAX_AUDIT,
                strict=True,
                description=(
                    f"Robust design: Sobol samples of each brute-force audit over box × speeds "
                    f"(count, {MIN_AUDIT} to {MAX_AUDIT}); the box corners are added."
                ),
                examples=[2048],
            ),
        ),
    }


def is_robust(req: Any) -> bool:
    """True when the request asks for a robust recommendation: a box field, or no ``mu_cases``
    and a calibration job (whose intervals then make the box; with ``mu_cases`` a calibration
    job only supplies the nominal values, as for any per-μ recommendation)."""
    if any(getattr(req, f, None) is not None for f in ("mu_range", "uncertain", "calibration")):
        return True
    calibrated = getattr(req, "calibration_job_id", None) or getattr(
        req, "calibration_intervals", None
    )
    return bool(calibrated) and getattr(req, "mu_cases", None) is None


def robust_box(req: Any, model, ps) -> UncertainBox | None:
    """The validated box of a robust request (ParameterError naming the field); None while a
    named calibration job has not yet supplied the only intervals (checked again once it has,
    :func:`app.service.kinds.recommendation.prepare`)."""
    if req.mu_cases is not None:
        field = "mu_range" if req.mu_range is not None else "mu_cases"
        raise ParameterError(field, "give mu_cases (a design per case) or a robust box, not both")
    pending = req.calibration_job_id and req.calibration_intervals is None
    if pending and all(x is None for x in (req.mu_range, req.uncertain, req.calibration)):
        return None
    return build_box(
        model, ps, req.mu_range, req.uncertain, req.calibration, req.calibration_intervals
    )
