"""The result of a calibration and its JSON form (edge units; no NaN or inf: None instead).

``CalibrationResult.to_dict()``: ``parameters`` (per fitted parameter, by edge name),
``correlation``, ``residuals``, ``chi2``, ``dof``, ``p_value``, ``multistart``, ``status``,
``message``, ``wall_seconds``; then what the plots and the design need: ``chi2_per_dof`` (s²,
reported, not used to scale), ``covariance_scaling``, ``profiles``, ``curves``, ``model``,
``mu``, ``parameters_used`` (every parameter of the fitted model, edge names) and
``evaluations``. Each field documents itself (:func:`dynamics.described.described`). The
two-stage method of protocol data (:mod:`.staged`) gives a :class:`StagedCalibrationResult`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from typing import Any, Literal

from dynamics.described import described
from dynamics.runners import RunnerInfo

__all__ = [
    "ParameterFit",
    "Correlation",
    "ResidualRow",
    "MultistartRun",
    "MultistartSummary",
    "ProfileCurve",
    "ModelCurve",
    "CalibrationResult",
    "StagedCalibrationResult",
    "clean",
]

#: How the covariance is scaled (module docstring of :mod:`.confidence`).
COVARIANCE_SCALING = (
    "unscaled (J^T J)^-1 of the standardised residuals (each row has its sigma); "
    "chi2_per_dof is reported beside it and not folded into the intervals"
)


def clean(x: Any) -> Any:
    """JSON-safe copy: dataclasses -> dicts, non-finite floats -> None, tuples -> lists,
    numpy scalars -> float."""
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {f.name: clean(getattr(x, f.name)) for f in fields(x)}
    if isinstance(x, dict):
        return {str(k): clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [clean(v) for v in x]
    if hasattr(x, "tolist") and not isinstance(x, (str, bytes)):
        return clean(x.tolist())
    if isinstance(x, bool) or x is None or isinstance(x, (str, int)):
        return x
    try:
        f = float(x)
    except (TypeError, ValueError):
        return str(x)
    return f if math.isfinite(f) else None


@dataclass
class ParameterFit:
    """One fitted parameter (edge units)."""

    value: float = described("Fitted value (edge unit).", example=59.3)
    unit: str = described("Its unit.", example="N·m")
    start: float = described("Start value (nominal).", example=52.5)
    ci95: list[float | None] | None = described(
        "Wald 95 % interval [lo, hi] (unscaled Gauss–Newton covariance); null where a direction "
        "is flat.",
        example=[57.6, 61.0],
    )
    ci95_profile: list[float | None] | None = described(
        "Profile-likelihood 95 % interval; null on a side that stays flat.", example=[57.6, 60.9]
    )
    identifiable: bool = described("The profile rises above 3.841 on both sides.")
    at_bound: bool = described("The fit ends at a bound.", example=False)
    flat_side: Literal["lower", "upper", "both"] | None = described(
        "Side(s) whose profile stays below the threshold.", example=None, default=None
    )
    bounds: list[float] = described(
        "Search bounds [lo, hi].", example=[26.25, 105], default_factory=list
    )
    message: str = described("Notes on this parameter.", example="", default="")


@dataclass
class Correlation:
    """Correlation of the fitted parameters (from the Wald covariance)."""

    names: list[str] = described(
        "Fitted parameters (edge names), the matrix's row and column order.", example=["M"]
    )
    matrix: list[list[float | None]] = described(
        "Correlation coefficients (dimensionless, −1 to 1), names × names; null where a "
        "direction is flat.",
        example=[[1.0]],
    )


@dataclass
class ResidualRow:
    """One data row with the fitted model's value and its standardised residual."""

    row: int = described("Data row (1-based count).", example=3)
    quantity: str = described(
        "Measured quantity: amplitude_deg, period_s, frequency_hz, fold_kmh, max_swing_deg, "
        "protocol_edge_kmh, caster_edge_deg or no_coexistence.",
        example="amplitude_deg",
    )
    value: float = described("Measured value, in the row's unit.", example=4.2)
    sigma: float = described("Standard deviation of value, in the row's unit.", example=0.05)
    speed_kmh: float | None = described("Speed of the row.", unit="km/h", example=60)
    mu: list[float] | None = described(
        "Adhesion per adhesion parameter (dimensionless); null: the call's μ.", example=[0.8]
    )
    excitation_deg: float | None = described(
        "Initial kingpin excitation on every wheel.", unit="deg", example=10
    )
    wheel: str | None = described("Wheel of an amplitude row.", example="theta_1")
    axle: str | None = described("Axle of a max-swing row.", example="front")
    caster_deg: float | None = described(
        "Caster angle of the row; null: the model's.", unit="deg", example=3
    )
    edge: str | None = described("Interval edge of an edge row: lo or hi.", example="lo")
    speed_lo_kmh: float | None = described(
        "Lowest speed of a protocol-level row.", unit="km/h", example=5
    )
    speed_hi_kmh: float | None = described(
        "Highest speed of a protocol-level row.", unit="km/h", example=100
    )
    model: float | None = described(
        "The fitted model's value, in the row's unit; null where it cannot produce it.",
        example=4.18,
    )
    residual: float | None = described("(model − value)/sigma (dimensionless).", example=-0.4)
    penalized: bool = described(
        "The model cannot produce this row: a finite penalty (30 sigma) stands in.", example=False
    )
    reason: str | None = described("Why the row is penalized or 0.", example="")
    unit: str = described("Unit of value, sigma and model.", example="deg")


@dataclass
class MultistartRun:
    """One start of the multistart."""

    start: dict[str, float | None] = described(
        "Start values by edge name (each in its edge unit, see parameters.*.unit).",
        example={"M": 52.5},
    )
    value: dict[str, float | None] = described(
        "Where the start ended, by edge name (edge units).", example={"M": 59.3}
    )
    chi2: float | None = described("χ² at the end (dimensionless).", example=4.05)
    status: str = described("converged, or why not.", example="converged")
    evaluations: int = described("Residual evaluations of this start (count).", example=6)


@dataclass
class MultistartSummary:
    """The Sobol multistart."""

    starts: int = described("Starts run (count).", example=20)
    converged: int = described("Starts that converged or joined an optimum (count).", example=20)
    best_share: float = described(
        "Share of starts within Δχ² < 1e-3·max(1, χ²) of the best.", example=1.0
    )
    runs: list[MultistartRun] = described(
        "Per start: start and end values (edge units), chi2, status, evaluations."
    )
    runner: RunnerInfo = described(
        "Where the starts ran (derivative-free and two-stage fits run inline)."
    )


@dataclass
class ProfileCurve:
    """Profile likelihood of one parameter: the others re-fitted at each fixed value."""

    values: list[float | None] = described(
        "Fixed values of the parameter (its edge unit, see parameters.*.unit).",
        example=[57.6, 59.3, 60.9],
    )
    delta_chi2: list[float | None] = described(
        "χ² − χ²min at each value (dimensionless; 3.841 bounds the 95 % interval).",
        example=[3.84, 0.0, 3.84],
    )
    flat_side: Literal["lower", "upper", "both"] | None = described(
        "Side(s) whose profile stays below 3.841 up to the bound; null: none.", example=None
    )


@dataclass
class ModelCurve:
    """One model curve at the fit, for the data-over-model plot."""

    kind: Literal["amplitude_deg", "period_s", "fold_kmh"] = described(
        "What is drawn: settled amplitude, cycle period, or fold speeds (markers).",
        example="amplitude_deg",
    )
    condition: str = described("Road adhesion and caster of the curve.", example="μ 0.8")
    excitation_deg: float | None = described(
        "Initial excitation of the runs; null for folds.", unit="deg", example=10
    )
    wheel: str | None = described("Wheel of an amplitude curve.", example="theta_1")
    speeds_kmh: list[float] = described(
        "Speeds of the curve's points (fold speeds for kind fold_kmh).",
        unit="km/h",
        example=[40, 50, 60],
    )
    values: list[float | None] = described(
        "Values at those speeds in the curve's `unit` (null: failed or no cycle; empty for folds).",
        example=[0.0, 3.1, 4.2],
    )
    unit: str = described("Unit of values: deg, s or km/h.", example="deg")


@dataclass
class CalibrationResult:
    """Result of a calibration: the fields of ``shimmy calibrate --json``."""

    parameters: dict[str, ParameterFit] = described("Per fitted parameter.")
    correlation: Correlation = described(
        "Correlation matrix of the fitted parameters (dimensionless)."
    )
    residuals: list[ResidualRow] = described(
        "Per row: the row, model value, standardised residual, penalized, reason."
    )
    chi2: float = described("χ² of the fit.", example=4.05)
    dof: int = described("Degrees of freedom (rows − parameters).", example=11)
    p_value: float | None = described("P(χ²_dof > χ²); null when dof <= 0.")
    multistart: MultistartSummary = described(
        "The Sobol multistart: starts, converged, best share and each run."
    )
    status: Literal["ok", "failed"] = described("ok, or failed with the message.")
    message: str = described("Summary notes.", example="chi2/dof = 0.37 (p = 0.97)")
    wall_seconds: float = described("Wall time.", unit="s")
    chi2_per_dof: float | None = described(
        "s² = χ²/dof (reported, not used to scale).", example=0.37, default=None
    )
    covariance_scaling: str = described("How the covariance is scaled.", default=COVARIANCE_SCALING)
    profiles: dict[str, ProfileCurve] = described(
        "Profile likelihood per fitted parameter (edge name); empty without profiles.",
        default_factory=dict,
    )
    curves: list[ModelCurve] = described(
        "Model curves at the fit for the plots (empty unless requested).", default_factory=list
    )
    model: str = described("Model.", example="dual_axle_9dof", default="")
    mu: list[float] = described(
        "Adhesion of the call, per adhesion parameter.", example=[0.8], default_factory=list
    )
    parameters_used: dict[str, float] = described(
        "All parameters at the fit (edge names and units).",
        example={"M": 59.3},
        default_factory=dict,
    )
    evaluations: int = described("Residual evaluations.", example=80, default=0)
    source: str = described("Where the data came from.", example="csv", default="")

    def fitted(self) -> dict[str, float]:
        """{edge name: fitted value (edge units)}."""
        return {k: p.value for k, p in self.parameters.items()}

    def to_dict(self) -> dict[str, Any]:
        """The JSON (the published fields, in their order)."""
        return clean({f.name: getattr(self, f.name) for f in fields(CalibrationResult)})


@dataclass
class StagedCalibrationResult(CalibrationResult):
    """The result of a two-stage fit (:mod:`.staged`). Its JSON adds ``stages`` (stage-1 rows
    and χ², wall times, the protocol's intervals and swings per condition at the fit and the
    start) and, when the start was evaluated, each residual row's ``model_start`` and
    ``reason_start``."""

    stages: dict[str, Any] = field(default_factory=dict)
    #: (model value, reason) of each data row at the start; empty when not evaluated.
    start_values: list[tuple[float | None, str | None]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        out = super().to_dict()
        for row, (model, reason) in zip(out["residuals"], self.start_values):
            row["model_start"], row["reason_start"] = clean(model), reason
        if self.stages:
            out["stages"] = clean(self.stages)
        return out
