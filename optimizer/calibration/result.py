"""The result of a calibration and its JSON form (edge units; no NaN or inf: None instead).

``CalibrationResult.to_dict()`` has the keys of the issue, in its order: ``parameters`` (per
fitted parameter, by edge name: value, unit, start, ci95 (Wald), ci95_profile, identifiable,
at_bound; plus flat_side: the side whose profile stays below the threshold, and message),
``correlation``, ``residuals``, ``chi2``, ``dof``, ``p_value``, ``multistart`` (starts,
converged, best_share), ``status``, ``message``, ``wall_seconds``; then what the plots and the
design need: ``chi2_per_dof`` (s², reported, not used to scale), ``covariance_scaling``,
``profiles``, ``curves``, ``model``, ``mu``, ``parameters_used`` (every parameter of the fitted
model, edge names) and ``evaluations``; with the two-stage method of protocol data
(:mod:`.staged`) also ``stages`` (stage-1 rows and χ², wall times, the protocol's intervals and
swings per condition at the fit and the start), and each residual row has ``model_start``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

__all__ = ["ParameterFit", "CalibrationResult", "clean"]

#: How the covariance is scaled (module docstring of :mod:`.uncertainty`).
COVARIANCE_SCALING = (
    "unscaled (J^T J)^-1 of the standardised residuals (each row has its sigma); "
    "chi2_per_dof is reported beside it and not folded into the intervals"
)


def clean(x: Any) -> Any:
    """JSON-safe copy: non-finite floats -> None, tuples -> lists, numpy scalars -> float."""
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
    """One fitted parameter (edge units): value, unit, start, Wald and profile 95 % intervals
    ([lo, hi], None where not defined), identifiable, at_bound, flat_side, message."""

    value: float
    unit: str
    start: float
    ci95: list[float | None] | None
    ci95_profile: list[float | None] | None
    identifiable: bool
    at_bound: bool
    flat_side: str | None = None
    message: str = ""
    bounds: list[float] = field(default_factory=list)


@dataclass
class CalibrationResult:
    """Everything a calibration reports (module docstring); ``to_dict()`` is the JSON."""

    parameters: dict[str, ParameterFit]
    correlation: dict[str, Any]
    residuals: list[dict[str, Any]]
    chi2: float
    dof: int
    p_value: float | None
    multistart: dict[str, Any]
    status: str
    message: str
    wall_seconds: float
    chi2_per_dof: float | None = None
    profiles: dict[str, dict[str, Any]] = field(default_factory=dict)
    curves: list[dict[str, Any]] = field(default_factory=list)
    model: str = ""
    mu: list[float] = field(default_factory=list)
    parameters_used: dict[str, float] = field(default_factory=dict)
    evaluations: int = 0
    source: str = ""
    stages: dict[str, Any] = field(default_factory=dict)

    def fitted(self) -> dict[str, float]:
        """{edge name: fitted value (edge units)}."""
        return {k: p.value for k, p in self.parameters.items()}

    def to_dict(self) -> dict[str, Any]:
        params = {}
        for name, p in self.parameters.items():
            params[name] = {
                "value": p.value,
                "unit": p.unit,
                "start": p.start,
                "ci95": p.ci95,
                "ci95_profile": p.ci95_profile,
                "identifiable": p.identifiable,
                "at_bound": p.at_bound,
                "flat_side": p.flat_side,
                "bounds": p.bounds,
                "message": p.message,
            }
        out = {
            "parameters": params,
            "correlation": self.correlation,
            "residuals": self.residuals,
            "chi2": self.chi2,
            "dof": self.dof,
            "p_value": self.p_value,
            "multistart": self.multistart,
            "status": self.status,
            "message": self.message,
            "wall_seconds": self.wall_seconds,
            "chi2_per_dof": self.chi2_per_dof,
            "covariance_scaling": COVARIANCE_SCALING,
            "profiles": self.profiles,
            "curves": self.curves,
            "model": self.model,
            "mu": self.mu,
            "parameters_used": self.parameters_used,
            "evaluations": self.evaluations,
            "source": self.source,
        }
        if self.stages:
            out["stages"] = self.stages
        return clean(out)
