"""Job kind "calibration": parameter matching (optimizer.calibration.calibrate), always a job.

The request names the parameters to fit (edge names), optional bounds, and the data as JSON
rows (``rows``, the CSV's columns as keys) or as CSV text (``csv``; ``POST
/v1/calibrations/csv`` takes a ``text/csv`` body, :mod:`app.service.routes.calibrations`).
Bad rows are answered 422 naming the row and the column (``rows.2.sigma``, ``csv.3.sigma``);
a fit that cannot start (bounds excluding the start value, unknown names) is answered 422
before the job is queued. The result has the CLI's fields (``CalibrationResult.to_dict()``).
"""

from __future__ import annotations

import os
from typing import Annotated, Any, Literal

from pydantic import BaseModel, Field, TypeAdapter, model_validator

from dynamics.runners import get_runner
from optimizer.calibration import (
    QUANTITIES,
    CalibrationResult,
    CalibrationSettings,
    calibrate,
    parse_csv,
    parse_rows,
    prepare,
)

from ..kind_registry import CancelCheck, JobKind, ProgressCallback, cancellable, register_kind
from ..schemas import STRICT, name_choice, param_names, request_union, resolve

__all__ = ["CalibrationRequest", "run", "check", "KIND", "load_data"]

MAX_ROWS = 2000
MAX_FIT = 8
MAX_STARTS = 64
MAX_CSV_CHARS = 400_000

Num = Annotated[float, Field(strict=True, allow_inf_nan=False)]


class CalibrationRow(BaseModel):
    """One measurement: the CSV's columns as keys (edge units), empty columns omitted or null."""

    model_config = STRICT
    quantity: Literal[tuple(QUANTITIES)] = Field(  # type: ignore[valid-type]
        description=f"What was measured: one of {', '.join(QUANTITIES)}.",
        examples=["amplitude_deg"],
    )
    value: Num | None = Field(
        None,
        description="Measured value in the quantity's unit (deg, s, Hz, km/h).",
        examples=[3.2],
    )
    sigma: Num | None = Field(
        None, description="Standard deviation of value (> 0, same unit).", examples=[0.03]
    )
    speed_kmh: Num | None = Field(
        None,
        description="Speed of the measurement.",
        json_schema_extra={"x-unit": "km/h"},
        examples=[40],
    )
    mu: Num | list[Num] | None = Field(
        None,
        description=(
            "Adhesion of the row: one value, per axle or per wheel; null: the request's mu."
        ),
        examples=[0.8],
    )
    excitation_deg: Num | None = Field(
        None,
        description="Initial kingpin excitation.",
        json_schema_extra={"x-unit": "deg"},
        examples=[10],
    )
    wheel: str | None = Field(None, description="Wheel (amplitude rows).", examples=["theta1"])
    axle: str | None = Field(None, description="Axle (protocol rows).", examples=["axle1"])
    caster_deg: Num | None = Field(
        None,
        description="Caster of the row.",
        json_schema_extra={"x-unit": "deg"},
        examples=[2.5],
    )
    edge: Literal["lo", "hi"] | None = Field(
        None, description="Lower or upper edge (edge rows).", examples=["lo"]
    )
    speed_lo_kmh: Num | None = Field(
        None,
        description="Speed range start (protocol rows).",
        json_schema_extra={"x-unit": "km/h"},
        examples=[5],
    )
    speed_hi_kmh: Num | None = Field(
        None,
        description="Speed range end (protocol rows).",
        json_schema_extra={"x-unit": "km/h"},
        examples=[100],
    )


def _fields(model) -> dict[str, Any]:
    # oneOf string constants, not an enum: I_k / i_k differ only in case (name_choice)
    Name = name_choice(param_names(model))
    return {
        "fit": (
            Annotated[list[Name], Field(min_length=1, max_length=MAX_FIT)],
            Field(description="Parameters to fit (edge names).", examples=[["M"]]),
        ),
        "bounds": (
            dict[Name, Annotated[list[Num], Field(min_length=2, max_length=2)]] | None,
            Field(
                None,
                description=(
                    "Search bounds [lo, hi] per fitted parameter in its edge unit; default "
                    "start/2 to 2·start."
                ),
                examples=[{"M": [30, 90]}],
            ),
        ),
        "rows": (
            Annotated[list[CalibrationRow], Field(min_length=1, max_length=MAX_ROWS)] | None,
            Field(
                None, description="The measurements as rows (or give csv).", examples=["see docs"]
            ),
        ),
        "csv": (
            Annotated[str, Field(min_length=1, max_length=MAX_CSV_CHARS)] | None,
            Field(
                None,
                description="The measurements as CSV text with a header line (or give rows).",
                examples=["quantity,speed_kmh,mu,excitation_deg,wheel,value,sigma\n..."],
            ),
        ),
        "starts": (
            int,
            Field(
                20,
                ge=1,
                le=MAX_STARTS,
                strict=True,
                description="Multistart starts (count).",
                examples=[20],
            ),
        ),
        "seed": (
            int,
            Field(0, ge=0, le=2**31 - 1, strict=True, description="Sobol seed.", examples=[0]),
        ),
        "profiles": (
            bool,
            Field(
                True, strict=True, description="Compute the profile likelihoods.", examples=[True]
            ),
        ),
    }


def _one_source(self: Any) -> Any:
    if (self.rows is None) == (self.csv is None):
        raise ValueError("give the data as rows or as csv (exactly one)")
    return self


CalibrationRequest: Any = request_union(
    "calibration",
    _fields,
    "Calibration: fit model parameters to measured shimmy (amplitudes, periods, folds)",
    validators={"one_source": model_validator(mode="after")(_one_source)},
)
_ADAPTER: TypeAdapter = TypeAdapter(CalibrationRequest)


def load_data(req: Any, model: Any):
    """The checked data of a request (raises DataError naming row and column)."""
    if req.csv is not None:
        return parse_csv(req.csv, model, source="csv")
    rows = [r.model_dump(exclude_none=True) for r in req.rows]
    return parse_rows(rows, model, source="rows")


def _setup(req: Any):
    model, ps, mu = resolve(req)
    data = load_data(req, model)
    bounds = {k: tuple(v) for k, v in (req.bounds or {}).items()}
    prepare(model, ps, list(req.fit), bounds, mu)
    return model, ps, mu, data, bounds


def run(request: dict, progress: ProgressCallback, cancel_check: CancelCheck) -> dict:
    """Job function: validated request dict -> ``CalibrationResult.to_dict()`` (with curves)."""
    req = _ADAPTER.validate_python(request)
    model, ps, mu, data, bounds = _setup(req)
    settings = CalibrationSettings(n_starts=req.starts, seed=req.seed, profiles=req.profiles)
    # the starts go to the cluster when DASK_SCHEDULER_ADDRESS names a healthy one (else they
    # run here, and the result's multistart.runner says why)
    address = os.environ.get("DASK_SCHEDULER_ADDRESS")
    runner = get_runner("inline", fallback=True) if address else None
    try:
        res = calibrate(
            model,
            ps,
            data,
            list(req.fit),
            bounds,
            mu=mu,
            settings=settings,
            progress=cancellable(progress, cancel_check),
            curves=True,
            runner=runner,
        )
    finally:
        if runner is not None:
            runner.close()
    return res.to_dict()


def check(req: Any) -> None:
    """Rows and fit set-up checked before queueing (422 naming the row and column)."""
    _setup(req)


KIND = register_kind(
    JobKind(
        name="calibration",
        request_model=CalibrationRequest,
        run=run,
        result_schema=CalibrationResult,
        path="/v1/calibrations",
        operation_id="create_calibration",
        tag="calibrations",
        summary="Calibrate model parameters to measured shimmy (always a job)",
        description=(
            "Parameter matching: fits the named parameters (edge names and units) to measured "
            "settled amplitudes (deg), periods (s) / frequencies (Hz) and fold speeds (km/h) by "
            "Gauss–Newton with a Sobol multistart; reports Wald and profile-likelihood 95 % "
            "intervals, identifiability, correlation and the goodness of fit."
        ),
        cost=None,
        check=check,
    )
)
