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
    CalibrationSettings,
    calibrate,
    parse_csv,
    parse_rows,
    prepare,
)

from ..kind_registry import CancelCheck, JobKind, ProgressCallback, cancellable, register_kind
from ..schemas import OUT, STRICT, name_choice, param_names, request_union, resolve
from .calibration_out import CorrelationOut, CurveOut, ProfileOut, ResidualRowOut, StartRunOut

__all__ = ["CalibrationRequest", "CalibrationResultOut", "run", "check", "KIND", "load_data"]

MAX_ROWS = 2000
MAX_FIT = 8
MAX_STARTS = 64
MAX_CSV_CHARS = 400_000

Num = Annotated[float, Field(strict=True, allow_inf_nan=False)]


class CalibrationRow(BaseModel):
    """One measurement: the CSV's columns as keys (edge units), empty columns omitted or null."""

    model_config = STRICT
    quantity: Literal[tuple(QUANTITIES)] = Field(  # type: ignore[valid-type]
        description=f"What was measured: one of {', '.join(QUANTITIES)}. Example: 'amplitude_deg'."
    )
    value: Num | None = Field(
        None, description="Measured value in the quantity's unit (deg, s, Hz, km/h). Example: 3.2."
    )
    sigma: Num | None = Field(
        None, description="Standard deviation of value (> 0, same unit). Example: 0.03."
    )
    speed_kmh: Num | None = Field(
        None,
        description="Speed of the measurement. Unit: km/h. Example: 40.",
        json_schema_extra={"x-unit": "km/h"},
    )
    mu: Num | list[Num] | None = Field(
        None,
        description="Adhesion of the row: one value, per axle or per wheel; null: the "
        "request's mu. Example: 0.8.",
    )
    excitation_deg: Num | None = Field(
        None,
        description="Initial kingpin excitation. Unit: deg. Example: 10.",
        json_schema_extra={"x-unit": "deg"},
    )
    wheel: str | None = Field(None, description="Wheel (amplitude rows). Example: 'theta1'.")
    axle: str | None = Field(None, description="Axle (protocol rows). Example: 'axle1'.")
    caster_deg: Num | None = Field(
        None,
        description="Caster of the row. Unit: deg. Example: 2.5.",
        json_schema_extra={"x-unit": "deg"},
    )
    edge: Literal["lo", "hi"] | None = Field(
        None, description="Lower or upper edge (edge rows). Example: 'lo'."
    )
    speed_lo_kmh: Num | None = Field(
        None,
        description="Speed range start (protocol rows). Unit: km/h. Example: 5.",
        json_schema_extra={"x-unit": "km/h"},
    )
    speed_hi_kmh: Num | None = Field(
        None,
        description="Speed range end (protocol rows). Unit: km/h. Example: 100.",
        json_schema_extra={"x-unit": "km/h"},
    )


def _fields(model) -> dict[str, Any]:
    # oneOf string constants, not an enum: I_k / i_k differ only in case (name_choice)
    Name = name_choice(param_names(model))
    return {
        "fit": (
            Annotated[list[Name], Field(min_length=1, max_length=MAX_FIT)],
            Field(description="Parameters to fit (edge names). Example: ['M']."),
        ),
        "bounds": (
            dict[Name, Annotated[list[Num], Field(min_length=2, max_length=2)]] | None,
            Field(
                None,
                description="Search bounds [lo, hi] per fitted parameter in its edge unit; "
                "default start/2 to 2·start. Example: {'M': [30, 90]}.",
            ),
        ),
        "rows": (
            Annotated[list[CalibrationRow], Field(min_length=1, max_length=MAX_ROWS)] | None,
            Field(None, description="The measurements as rows (or give csv). Example: see docs."),
        ),
        "csv": (
            Annotated[str, Field(min_length=1, max_length=MAX_CSV_CHARS)] | None,
            Field(
                None,
                description="The measurements as CSV text with a header line (or give rows). "
                "Example: 'quantity,speed_kmh,mu,excitation_deg,wheel,value,sigma\\n...'.",
            ),
        ),
        "starts": (
            int,
            Field(
                20,
                ge=1,
                le=MAX_STARTS,
                strict=True,
                description="Multistart starts (count). Example: 20.",
            ),
        ),
        "seed": (
            int,
            Field(0, ge=0, le=2**31 - 1, strict=True, description="Sobol seed. Example: 0."),
        ),
        "profiles": (
            bool,
            Field(True, strict=True, description="Compute the profile likelihoods. Example: true."),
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


class ParameterFitOut(BaseModel):
    """One fitted parameter (edge units)."""

    model_config = OUT
    value: float = Field(description="Fitted value (edge unit). Example: 59.3.")
    unit: str = Field(description="Its unit. Example: 'N·m'.")
    start: float = Field(description="Start value (nominal). Example: 52.5.")
    ci95: list[float | None] | None = Field(
        description="Wald 95 % interval [lo, hi] (unscaled Gauss–Newton covariance); null "
        "where a direction is flat. Example: [57.6, 61.0]."
    )
    ci95_profile: list[float | None] | None = Field(
        description="Profile-likelihood 95 % interval; null on a side that stays flat. "
        "Example: [57.6, 60.9]."
    )
    identifiable: bool = Field(description="The profile rises above 3.841 on both sides.")
    at_bound: bool = Field(description="The fit ends at a bound. Example: false.")
    flat_side: Literal["lower", "upper", "both"] | None = Field(
        description="Side(s) whose profile stays below the threshold. Example: null."
    )
    bounds: list[float] = Field(description="Search bounds [lo, hi]. Example: [26.25, 105].")
    message: str = Field(description="Notes on this parameter. Example: ''.")


class MultistartRunnerOut(BaseModel):
    """Where the multistart's starts ran: a Dask cluster, or the job's worker process."""

    model_config = OUT
    name: Literal["dask", "process-pool", "inline"] = Field(
        description="dask: one task per start on the cluster; inline: one after another in the "
        "job's worker process. Example: 'inline'."
    )
    address: str | None = Field(
        description="The Dask scheduler's address; null when inline. Example: null."
    )
    workers: int | None = Field(description="Workers of the cluster (count); null when inline.")
    fallback: str | None = Field(
        description="Why a configured cluster (DASK_SCHEDULER_ADDRESS) was not used; null: it "
        "was, or none is configured. Example: null."
    )


class MultistartOut(BaseModel):
    """The Sobol multistart."""

    model_config = OUT
    runner: MultistartRunnerOut = Field(
        description="Where the starts ran (derivative-free and two-stage fits run inline)."
    )
    starts: int = Field(description="Starts run. Example: 20.")
    converged: int = Field(description="Starts that converged (or joined an optimum).")
    best_share: float = Field(
        description="Share of starts within Δχ² < 1e-3·max(1, χ²) of the best. Example: 1.0."
    )
    runs: list[StartRunOut] = Field(
        description="Per start: start and end values (edge units), chi2, status, evaluations."
    )


class CalibrationResultOut(BaseModel):
    """Result of a calibration: the fields of ``shimmy calibrate --json``."""

    model_config = OUT
    parameters: dict[str, ParameterFitOut] = Field(description="Per fitted parameter.")
    correlation: CorrelationOut = Field(
        description="Correlation matrix of the fitted parameters (dimensionless)."
    )
    residuals: list[ResidualRowOut] = Field(
        description="Per row: the row, model value, standardised residual, penalized, reason."
    )
    chi2: float = Field(description="χ² of the fit. Example: 4.05.")
    dof: int = Field(description="Degrees of freedom (rows − parameters). Example: 11.")
    p_value: float | None = Field(description="P(χ²_dof > χ²); null when dof <= 0.")
    multistart: MultistartOut = Field(
        description="The Sobol multistart: starts, converged, best share and each run."
    )
    status: Literal["ok", "failed"] = Field(description="ok, or failed with the message.")
    message: str = Field(description="Summary notes. Example: 'chi2/dof = 0.37 (p = 0.97)'.")
    wall_seconds: float = Field(
        description="Wall time. Unit: s.", json_schema_extra={"x-unit": "s"}
    )
    chi2_per_dof: float | None = Field(description="s² = χ²/dof (reported, not used to scale).")
    covariance_scaling: str = Field(description="How the covariance is scaled.")
    profiles: dict[str, ProfileOut] = Field(
        description="Profile likelihood per fitted parameter (edge name); empty without profiles."
    )
    curves: list[CurveOut] = Field(
        description="Model curves at the fit for the plots (empty unless requested)."
    )
    model: str = Field(description="Model. Example: 'dual_axle_9dof'.")
    mu: list[float] = Field(description="Adhesion of the call, per adhesion parameter.")
    parameters_used: dict[str, float] = Field(description="All parameters at the fit (edge).")
    evaluations: int = Field(description="Residual evaluations. Example: 80.")
    source: str = Field(description="Where the data came from. Example: 'csv'.")


KIND = register_kind(
    JobKind(
        name="calibration",
        request_model=CalibrationRequest,
        run=run,
        result_schema=CalibrationResultOut,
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
