"""Typed parts of the calibration result (``CalibrationResult.to_dict()``, edge units): the
correlation matrix, the residual rows, the multistart runs, the profile curves and the model
curves of the plots, each field described with its unit (no bare objects in the published
OpenAPI document)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field

from ..schemas import DEG_UNIT, KMH_UNIT, OUT, unit_extra

__all__ = ["CorrelationOut", "ResidualRowOut", "StartRunOut", "ProfileOut", "CurveOut"]

#: A value whose unit is the row's or curve's ``unit`` (null where not finite).
_IN_UNIT = "Unit: the row's `unit` (deg, s, Hz or km/h by quantity)"


class CorrelationOut(BaseModel):
    """Correlation of the fitted parameters (from the Wald covariance)."""

    model_config = OUT
    names: list[str] = Field(
        description="Fitted parameters (edge names), the matrix's row and column order. "
        "Example: ['M']."
    )
    matrix: list[list[float | None]] = Field(
        description="Correlation coefficients (dimensionless, −1 to 1), names × names; null "
        "where a direction is flat. Example: [[1.0]]."
    )


class ResidualRowOut(BaseModel):
    """One data row with the fitted model's value and its standardised residual."""

    model_config = OUT
    row: int = Field(description="Data row (1-based count). Example: 3.")
    quantity: str = Field(
        description="Measured quantity: amplitude_deg, period_s, frequency_hz, fold_kmh, "
        "max_swing_deg, protocol_edge_kmh, caster_edge_deg or no_coexistence. "
        "Example: 'amplitude_deg'."
    )
    value: float = Field(description=f"Measured value. {_IN_UNIT}. Example: 4.2.")
    sigma: float = Field(description=f"Standard deviation of value. {_IN_UNIT}. Example: 0.05.")
    speed_kmh: float | None = Field(
        description="Speed of the row. Unit: km/h. Example: 60.",
        json_schema_extra=unit_extra(KMH_UNIT),
    )
    mu: list[float] | None = Field(
        description="Adhesion per adhesion parameter (dimensionless); null: the call's μ. "
        "Example: [0.8]."
    )
    excitation_deg: float | None = Field(
        description="Initial kingpin excitation on every wheel. Unit: deg. Example: 10.",
        json_schema_extra=unit_extra(DEG_UNIT),
    )
    wheel: str | None = Field(description="Wheel of an amplitude row. Example: 'theta_1'.")
    axle: str | None = Field(description="Axle of a max-swing row. Example: 'front'.")
    caster_deg: float | None = Field(
        description="Caster angle of the row; null: the model's. Unit: deg. Example: 3.",
        json_schema_extra=unit_extra(DEG_UNIT),
    )
    edge: str | None = Field(description="Interval edge of an edge row: lo or hi. Example: 'lo'.")
    speed_lo_kmh: float | None = Field(
        description="Lowest speed of a protocol-level row. Unit: km/h. Example: 5.",
        json_schema_extra=unit_extra(KMH_UNIT),
    )
    speed_hi_kmh: float | None = Field(
        description="Highest speed of a protocol-level row. Unit: km/h. Example: 100.",
        json_schema_extra=unit_extra(KMH_UNIT),
    )
    model: float | None = Field(
        description=f"The fitted model's value; null where it cannot produce it. {_IN_UNIT}. "
        "Example: 4.18."
    )
    residual: float | None = Field(
        description="(model − value)/sigma (dimensionless). Example: -0.4."
    )
    penalized: bool = Field(
        description="The model cannot produce this row: a finite penalty (30 sigma) stands in. "
        "Example: false."
    )
    reason: str | None = Field(description="Why the row is penalized or 0. Example: ''.")
    unit: str = Field(description="Unit of value, sigma and model. Example: 'deg'.")


class StartRunOut(BaseModel):
    """One start of the multistart."""

    model_config = OUT
    start: dict[str, float | None] = Field(
        description="Start values by edge name (each in its edge unit, see parameters.*.unit). "
        "Example: {'M': 52.5}."
    )
    value: dict[str, float | None] = Field(
        description="Where the start ended, by edge name (edge units). Example: {'M': 59.3}."
    )
    chi2: float | None = Field(description="χ² at the end (dimensionless). Example: 4.05.")
    status: str = Field(description="converged, or why not. Example: 'converged'.")
    evaluations: int = Field(description="Residual evaluations of this start (count). Example: 6.")


class ProfileOut(BaseModel):
    """Profile likelihood of one parameter: the others re-fitted at each fixed value."""

    model_config = OUT
    values: list[float | None] = Field(
        description="Fixed values of the parameter (its edge unit, see parameters.*.unit). "
        "Example: [57.6, 59.3, 60.9]."
    )
    delta_chi2: list[float | None] = Field(
        description="χ² − χ²min at each value (dimensionless; 3.841 bounds the 95 % interval). "
        "Example: [3.84, 0.0, 3.84]."
    )
    flat_side: Literal["lower", "upper", "both"] | None = Field(
        description="Side(s) whose profile stays below 3.841 up to the bound; null: none. "
        "Example: null."
    )


class CurveOut(BaseModel):
    """One model curve at the fit, for the data-over-model plot."""

    model_config = OUT
    kind: Literal["amplitude_deg", "period_s", "fold_kmh"] = Field(
        description="What is drawn: settled amplitude, cycle period, or fold speeds (markers). "
        "Example: 'amplitude_deg'."
    )
    condition: str = Field(description="Road adhesion and caster of the curve. Example: 'μ 0.8'.")
    excitation_deg: float | None = Field(
        description="Initial excitation of the runs; null for folds. Unit: deg. Example: 10.",
        json_schema_extra=unit_extra(DEG_UNIT),
    )
    wheel: str | None = Field(description="Wheel of an amplitude curve. Example: 'theta_1'.")
    speeds_kmh: list[float] = Field(
        description="Speeds of the curve's points (fold speeds for kind fold_kmh). Unit: km/h. "
        "Example: [40, 50, 60].",
        json_schema_extra=unit_extra(KMH_UNIT),
    )
    values: list[float | None] = Field(
        description="Values at those speeds in the curve's `unit` (null: failed or no cycle; "
        "empty for folds). Example: [0.0, 3.1, 4.2]."
    )
    unit: str = Field(description="Unit of values: deg, s or km/h. Example: 'deg'.")
