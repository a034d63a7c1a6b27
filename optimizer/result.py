"""Result schema of a recommendation (shared by the CLI and the service).

Plain stdlib dataclasses with type hints, edge units (degrees in names ending ``_deg``, km/h in
names ending ``_kmh``, stiffness in N/m, margins in 1/s). ``to_dict()`` gives JSON-ready data:
no NaN or infinity anywhere (None where there is no number).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from dynamics.analysis import AnalysisReport

from .options import RecommendOptions

__all__ = [
    "HopfInfo",
    "MarginInfo",
    "SweepGrid",
    "AmplitudeCurves",
    "ThresholdSummary",
    "StabilitySummary",
    "DesignReport",
    "HopfSpeedSensitivity",
    "Sensitivities",
    "EvaluationCounts",
    "LocalCheck",
    "MarginFirst",
    "SolverRun",
    "SampleRecord",
    "ParetoPoint",
    "HopfMarginResult",
    "Recommendation",
    "clean",
]


def clean(obj: Any) -> Any:
    """Recursively convert numpy scalars/arrays and tuples; NaN/inf -> None."""
    if isinstance(obj, dict):
        return {str(k): clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return clean(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return f if math.isfinite(f) else None
    return obj


class _Dict:
    def to_dict(self) -> dict:
        return clean(asdict(self))


@dataclass
class HopfInfo(_Dict):
    """A friction-excluded Hopf point of straight running and its design sensitivities.

    dspeed_kmh: d(speed_kmh)/d(design variable) per edge unit (per deg for ``caster_deg``, per
    N/m for a stiffness), from the implicit-function theorem; None where not computable.
    """

    speed_kmh: float
    frequency_hz: float
    direction: str
    kind: str | None
    first_lyapunov: float | None
    dspeed_kmh: dict[str, float | None] = field(default_factory=dict)


@dataclass
class MarginInfo(_Dict):
    """Friction-excluded Hopf margin of one design: −max Re λ of the shimmy modes over
    speeds_kmh = [lo, hi] (1/s); worst speed and frequency; ``met``: achieved >= required.
    unstable_kmh: speed intervals [lo, hi] (km/h) of that range where straight running is
    unstable with friction excluded (max Re λ > 0): there the design relies on kingpin friction.
    """

    achieved: float
    required: float
    met: bool
    worst_speed_kmh: float
    worst_frequency_hz: float
    speeds_kmh: list[float]
    unstable_kmh: list[list[float]] = field(default_factory=list)


@dataclass
class SweepGrid(_Dict):
    """The sweep that verified a design: speed grid [lo, hi, step] (km/h), excitations (deg),
    number of cases and the fidelity's name."""

    speeds_kmh: list[float]
    excitations_deg: list[float]
    cases: int
    fidelity: str


@dataclass
class AmplitudeCurves(_Dict):
    """Steady amplitude vs speed of the verification sweep: speeds (km/h), excitations (deg),
    axle -> [speed index][excitation index] max amplitude of the axle's wheels (deg; None where
    the case failed)."""

    speeds_kmh: list[float]
    excitations_deg: list[float]
    axles: dict[str, list[list[float | None]]]


@dataclass
class ThresholdSummary(_Dict):
    """Smallest trigger amplitude (deg, max over the wheels) of the unstable cycle, the speed
    (km/h) where it is smallest and the speed span [lo, hi] (km/h) of the threshold curve."""

    min_deg: float
    at_speed_kmh: float
    speeds_kmh: list[float]


@dataclass
class StabilitySummary(_Dict):
    """The stability report of one design (folds of cycles) summarised.

    status: "ok", "partial" (a branch or a probe was lost: the report may miss a cycle; see
    message) or "failed"; ok: status == "ok". coexistence_kmh: [[lo, hi]] km/h with more than
    one attractor (None when failed); folds_kmh: folds of cycles (km/h); threshold: see
    :class:`ThresholdSummary`; elapsed_s: its wall time (s); source: the function that made it;
    report: the full stability report (branches, Hopf points, fold curves) for the plots.
    """

    ok: bool
    message: str
    coexistence_kmh: list[list[float]] | None
    folds_kmh: list[float]
    threshold: ThresholdSummary | None
    elapsed_s: float | None
    source: str | None
    status: str = "ok"
    report: AnalysisReport | None = None


@dataclass
class DesignReport(_Dict):
    """Re-verified metrics of one design (a fresh full-model sweep, never a surrogate value).

    design: edge names and units. max_swing_deg per axle and max_amplitude_deg overall;
    protocol_coexistence_kmh per axle and its total length; over_limit_length_kmh: speeds with
    amplitude above the limit. sweep: speed grid [lo, hi, step] (km/h), excitations (deg), cases.
    hopf_points: friction-excluded Hopf points (with sensitivities); hopf_points_friction_included
    likewise with the friction law linearised. margin: see :class:`MarginInfo`.
    fold_coexistence_kmh / trigger_threshold_deg / stability_report: from the stability report
    (folds of cycles) when it ran, else None. goals: each goal met or not.
    """

    design: dict[str, float]
    max_swing_deg: dict[str, float]
    max_amplitude_deg: float
    protocol_coexistence_kmh: dict[str, list[list[float]]]
    coexistence_length_kmh: float
    over_limit_length_kmh: float
    failed_cases: list[str]
    unconverged_cases: int
    sweep: SweepGrid
    hopf_points: list[HopfInfo]
    hopf_points_friction_included: list[HopfInfo]
    margin: MarginInfo
    fold_coexistence_kmh: list[list[float]] | None
    trigger_threshold_deg: ThresholdSummary | None
    stability_report: StabilitySummary | None
    goals: dict[str, bool]
    distance: float
    amplitude_curves: AmplitudeCurves | None = None


@dataclass
class HopfSpeedSensitivity(_Dict):
    """How one friction-excluded Hopf speed (km/h) moves with the design: per_unit = d(speed
    km/h)/d(variable) per edge unit of each variable (None where not computable)."""

    speed_kmh: float
    direction: str
    per_unit: dict[str, float | None]


@dataclass
class Sensitivities(_Dict):
    """Design sensitivities at the recommendation: margin_per_unit (d margin/d variable, 1/s per
    edge unit) at margin_worst_speed_kmh; the Hopf speeds' gradients; units: the unit of each
    variable's sensitivity ("per deg", "per N/m"); method: how they were computed."""

    margin_per_unit: dict[str, float | None]
    margin_worst_speed_kmh: float
    hopf_speed_kmh_per_unit: list[HopfSpeedSensitivity]
    units: dict[str, str]
    method: str


@dataclass
class EvaluationCounts(_Dict):
    """The work of one recommendation: simulated cases and designs, simulated time (s),
    linearisations (Jacobian evaluations), evaluated samples and the wall time per stage (s);
    a robust recommendation adds its distance evaluations, closest-point seeks and NLP solves."""

    simulated_cases: int
    simulated_designs: int
    simulated_seconds: float
    linearisations: int
    samples: int
    stage_seconds: dict[str, float]
    distance_evaluations: int | None = None
    seeks: int | None = None
    nlp_solves: int | None = None


@dataclass
class LocalCheck(_Dict):
    """One move of the recommendation toward the nominal design along one variable.

    moved_to: the moved value (edge unit); step_fraction of the change from nominal; broken:
    the goals the moved design breaks (empty: it meets them all, so the recommendation was not
    locally closest and was replaced); speeds_kmh: the speeds checked ("all" grid or a focus
    subset of the verification grid where the break was looked for); evidence: a short reason.
    """

    variable: str
    moved_from: float
    moved_to: float
    step_fraction: float
    broken: list[str]
    speeds_kmh: list[float] | str
    evidence: str


@dataclass
class MarginFirst(_Dict):
    """Second design that gets closest to the Hopf margin (when the recommendation cannot
    meet it): its values, achieved margin (1/s) and re-verified metrics."""

    design: dict[str, float]
    achieved: float
    report: DesignReport
    message: str


@dataclass
class SolverRun(_Dict):
    """One solver call: which solver, what for, status, iterations and time."""

    solver: str
    purpose: str
    status: str
    success: bool
    iterations: int
    wall_seconds: float
    message: str = ""


@dataclass
class SampleRecord(_Dict):
    """Every evaluated design: values (edge), stage, fidelity, objectives and constraints.

    speeds: "grid" (the fidelity's whole speed grid) or "focus" (a subset of the verification grid,
    local check). amplitude_deg, coexistence_length_kmh, over_limit_length_kmh, violation_kmh:
    None where the design was not simulated (screened out by a hard constraint).
    margin: friction-excluded margin (1/s); distance: weighted relative change from nominal.
    """

    design: dict[str, float]
    stage: str
    fidelity: str | None
    speeds: str
    amplitude_deg: float | None
    coexistence_length_kmh: float | None
    over_limit_length_kmh: float | None
    violation_kmh: float | None
    shimmy_ok: bool | None
    margin: float
    margin_ok: bool
    distance: float


@dataclass
class ParetoPoint(_Dict):
    """Non-dominated sample in (distance, amplitude_deg, coexistence_length_kmh)."""

    design: dict[str, float]
    distance: float
    amplitude_deg: float
    coexistence_length_kmh: float
    sample: int


@dataclass
class HopfMarginResult(_Dict):
    """The margin of the recommendation: achieved and required (1/s), met; reachable: the box
    admits a design meeting it; best_achievable: the largest margin found in the box; nominal:
    the nominal design's margin (1/s); definition: what the margin is, in words."""

    achieved: float
    required: float
    met: bool
    reachable: bool
    best_achievable: float
    speeds_kmh: list[float]
    hard: bool
    nominal: float | None = None
    definition: str = ""


@dataclass
class Recommendation(_Dict):
    """Recommendation for one adhesion case; see the module docstring for units.

    status: "ok" (every goal of the priorities met), "nominal_ok" (the nominal design already
    meets them), "margin_unreachable" (shimmy goals and closeness met, the margin not reachable in
    the box: see ``margin_first``), "shimmy_goal_unreachable" (no design of the box removed the
    coexistence / amplitude; the best found is recommended), "verification_failed" (the final
    full-model check did not confirm the goals). message says why in words; warnings: what an
    engineer must know before using the design (e.g. it relies on kingpin friction);
    amplitude_resolution_deg: amplitudes below it are numerically zero (print them as 0).
    robust: only in a robust recommendation (:func:`optimizer.robust_recommend.recommend_robust`):
    the box, the distance to the critical manifold, its closest point and normal, and the audits.
    """

    model: str
    mu: list[float]
    speeds_kmh: list[float]
    design_variables: list[str]
    bounds: dict[str, list[float]]
    nominal: dict[str, float]
    recommended: dict[str, float]
    change: dict[str, float]
    distance: float
    before: DesignReport
    after: DesignReport
    hopf_margin: HopfMarginResult
    margin_first: MarginFirst | None
    sensitivities: Sensitivities
    local_check: list[LocalCheck]
    samples: list[SampleRecord]
    pareto: list[ParetoPoint]
    goals: dict[str, bool]
    priorities: list[str]
    status: str
    message: str
    solvers: list[SolverRun]
    model_evaluations: int
    evaluation_counts: EvaluationCounts
    options: RecommendOptions
    seed: int
    wall_seconds: float
    warnings: list[str] = field(default_factory=list)
    amplitude_resolution_deg: float = 0.0
    robust: dict[str, Any] | None = None

    def to_dict(self) -> dict:
        """JSON-ready data; ``robust`` only for a robust recommendation."""
        out = super().to_dict()
        if out.get("robust") is None:
            out.pop("robust", None)
        return out
