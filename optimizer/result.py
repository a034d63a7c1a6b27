"""Result schema of a recommendation (shared by the CLI and the service).

Plain stdlib dataclasses with type hints, edge units (degrees in names ending ``_deg``, km/h in
names ending ``_kmh``, stiffness in N/m, margins in 1/s). ``to_dict()`` gives JSON-ready data:
no NaN or infinity anywhere (None where there is no number). The report of one design is in
:mod:`.design_report` (its names are re-exported here).
"""

from __future__ import annotations

from dataclasses import dataclass

from dynamics.described import described

from .design_report import (
    AmplitudeCurves,
    DesignReport,
    HopfInfo,
    JsonResult,
    MarginInfo,
    StabilitySummary,
    SweepGrid,
    ThresholdSummary,
    clean,
)
from .options import RecommendOptions
from .robust_result import RobustResult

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


@dataclass
class HopfSpeedSensitivity(JsonResult):
    """How one friction-excluded Hopf speed (km/h) moves with the design: per_unit = d(speed
    km/h)/d(variable) per edge unit of each variable (None where not computable)."""

    speed_kmh: float = described("The Hopf speed.", unit="km/h", example=11.63)
    direction: str = described(
        "'stability_lost' or 'stability_regained'.", example="stability_lost"
    )
    per_unit: dict[str, float | None] = described(
        "Edge name -> d(Hopf speed km/h)/d(variable) per edge unit; null where not computable.",
        example={"caster_deg": -2.45},
    )


@dataclass
class Sensitivities(JsonResult):
    """Design sensitivities at the recommendation: margin_per_unit (d margin/d variable, 1/s per
    edge unit) at margin_worst_speed_kmh; the Hopf speeds' gradients; units: the unit of each
    variable's sensitivity ("per deg", "per N/m"); method: how they were computed."""

    margin_per_unit: dict[str, float | None] = described(
        "Edge name -> d(margin, 1/s)/d(variable) per edge unit of the variable (1/s per deg, 1/s "
        "per N/m).",
        example={"caster_deg": -0.28},
    )
    margin_worst_speed_kmh: float = described(
        "Speed where the margin is evaluated.", unit="km/h", example=39
    )
    hopf_speed_kmh_per_unit: list[HopfSpeedSensitivity] = described(
        "Per Hopf point, its speed's gradient."
    )
    units: dict[str, str] = described(
        "Edge name -> unit of its sensitivity.", example={"caster_deg": "per deg"}
    )
    method: str = described("How they were computed.", example="implicit-function theorem ...")


@dataclass
class EvaluationCounts(JsonResult):
    """The work of one recommendation: simulated cases and designs, simulated time (s),
    linearisations (Jacobian evaluations), evaluated samples and the wall time per stage (s);
    a robust recommendation adds its distance evaluations, closest-point seeks and NLP solves."""

    simulated_cases: int = described("Simulated cases (count).", example=2680)
    simulated_designs: int = described("Simulated designs (count).", example=48)
    simulated_seconds: float = described("Simulated model time.", unit="s", example=47052)
    linearisations: int = described("Jacobian evaluations (count).", example=10833)
    samples: int = described("Evaluated designs (count).", example=77)
    stage_seconds: dict[str, float] = described(
        "Stage -> wall time.", unit="s", example={"linear": 5.0, "sampling": 5.6}
    )
    distance_evaluations: int | None = described(
        "Robust design only: distance evaluations of the search (count; null otherwise).",
        example=12,
        default=None,
    )
    seeks: int | None = described(
        "Robust design only: closest-point seeks (count; null otherwise).", example=3, default=None
    )
    nlp_solves: int | None = described(
        "Robust design only: IPOPT solves (count; null otherwise).", example=9, default=None
    )


@dataclass
class LocalCheck(JsonResult):
    """One move of the recommendation toward the nominal design along one variable.

    moved_to: the moved value (edge unit); step_fraction of the change from nominal; broken:
    the goals the moved design breaks (empty: it meets them all, so the recommendation was not
    locally closest and was replaced); speeds_kmh: the speeds checked ("all" grid or a focus
    subset of the verification grid where the break was looked for); evidence: a short reason.
    """

    variable: str = described("Edge name of the variable moved.", example="caster_deg")
    moved_from: float = described(
        "Value before the move, in the variable's edge unit.", example=0.75
    )
    moved_to: float = described("Value after the move, in the variable's edge unit.", example=0.925)
    step_fraction: float = described(
        "Fraction of the change from nominal moved back (dimensionless).", example=0.1
    )
    broken: list[str] = described(
        "Goals the moved design breaks (empty: it meets all).", example=["margin"]
    )
    speeds_kmh: list[float] | str = described(
        "Speeds checked, or 'all' for the whole grid.", unit="km/h", example=[35, 40]
    )
    evidence: str = described(
        "Why, with units.", example="friction-excluded margin 0.00088 < 0.05 1/s"
    )


@dataclass
class MarginFirst(JsonResult):
    """Second design that gets closest to the Hopf margin (when the recommendation cannot
    meet it): its values, achieved margin (1/s) and re-verified metrics."""

    design: dict[str, float] = described(
        "Design values by edge name, each in its parameter's edge unit (caster_deg in deg, "
        "stiffnesses in N/m; see GET /v1/models): the margin-first design.",
        example={"caster_deg": 0.75},
    )
    achieved: float = described("Its Hopf margin.", unit="1/s", example=0.031)
    report: DesignReport = described("Its re-verified metrics (full-model sweep).")
    message: str = described(
        "How it was found.",
        example=(
            "largest friction-excluded margin in the box: 0.031 1/s (required 0.05); "
            "IPOPT Solve_Succeeded"
        ),
    )


@dataclass
class SolverRun(JsonResult):
    """One solver call: which solver, what for, status, iterations and time."""

    solver: str = described("Solver name.", example="ipopt")
    purpose: str = described(
        "What it solved.", example="maximise the friction-excluded margin over the box"
    )
    status: str = described("Solver status.", example="Solve_Succeeded")
    success: bool = described("It succeeded (bool).", example=True)
    iterations: int = described("Iterations (count).", example=41)
    wall_seconds: float = described("Wall time.", unit="s", example=1.03)
    message: str = described("Notes.", example="numpy check on 105 speeds passed", default="")


@dataclass
class SampleRecord(JsonResult):
    """Every evaluated design: values (edge), stage, fidelity, objectives and constraints.

    speeds: "grid" (the fidelity's whole speed grid) or "focus" (a subset of the verification grid,
    local check). amplitude_deg, coexistence_length_kmh, over_limit_length_kmh, violation_kmh:
    None where the design was not simulated (screened out by a hard constraint).
    margin: friction-excluded margin (1/s); distance: weighted relative change from nominal.
    """

    design: dict[str, float] = described(
        "Design values by edge name, each in its parameter's edge unit (caster_deg in deg, "
        "stiffnesses in N/m; see GET /v1/models).",
        example={"caster_deg": 2.5},
    )
    stage: str = described("Search stage that evaluated it.", example="sobol")
    fidelity: str | None = described(
        "Simulation fidelity, null if not simulated.", example="sampling"
    )
    speeds: str = described("'grid' (whole grid) or 'focus' (subset, local check).", example="grid")
    amplitude_deg: float | None = described(
        "Largest steady amplitude; null if not simulated.", unit="deg", example=3.1
    )
    coexistence_length_kmh: float | None = described(
        "Protocol-coexistence length; null if not simulated.", unit="km/h", example=12.5
    )
    over_limit_length_kmh: float | None = described(
        "Length above the amplitude limit; null if not simulated.", unit="km/h", example=0
    )
    violation_kmh: float | None = described(
        "Length of the speeds violating a shimmy goal; null if not simulated.",
        unit="km/h",
        example=0,
    )
    shimmy_ok: bool | None = described(
        "Shimmy goals met (bool); null if not simulated.", example=True
    )
    margin: float = described("Friction-excluded Hopf margin.", unit="1/s", example=-0.64)
    margin_ok: bool = described("Margin met (bool).", example=False)
    distance: float = described("Weighted relative change from nominal (dimensionless).", example=0)


@dataclass
class ParetoPoint(JsonResult):
    """Non-dominated sample in (distance, amplitude_deg, coexistence_length_kmh)."""

    design: dict[str, float] = described(
        "Design values by edge name, each in its parameter's edge unit (caster_deg in deg, "
        "stiffnesses in N/m; see GET /v1/models).",
        example={"caster_deg": 2.5},
    )
    distance: float = described("Weighted relative change from nominal (dimensionless).", example=0)
    amplitude_deg: float = described("Largest steady amplitude.", unit="deg", example=0)
    coexistence_length_kmh: float = described(
        "Protocol-coexistence length.", unit="km/h", example=0
    )
    sample: int = described("Index in samples (count).", example=76)


@dataclass
class HopfMarginResult(JsonResult):
    """The margin of the recommendation: achieved and required (1/s), met; reachable: the box
    admits a design meeting it; best_achievable: the largest margin found in the box; nominal:
    the nominal design's margin (1/s); definition: what the margin is, in words."""

    achieved: float = described("Hopf margin of the recommendation.", unit="1/s", example=0.05)
    required: float = described("Required margin ε.", unit="1/s", example=0.05)
    met: bool = described("achieved >= required (bool).", example=True)
    reachable: bool = described("Some design of the box meets it (bool).", example=True)
    best_achievable: float = described("Largest margin in the box.", unit="1/s", example=0.083)
    speeds_kmh: list[float] = described("Speeds [lo, hi] it covers.", unit="km/h", example=[1, 105])
    hard: bool = described("It was a hard goal (bool).", example=True)
    nominal: float | None = described(
        "Hopf margin of the nominal design.", unit="1/s", example=-0.64, default=None
    )
    definition: str = described(
        "What the margin is, in words.",
        example=(
            "Hopf margin = −max Re λ (1/s) of the shimmy modes of straight running with "
            "kingpin friction excluded, over 1–105 km/h."
        ),
        default="",
    )


@dataclass
class Recommendation(JsonResult):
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

    model: str = described("Model the design is for.", example="dual_axle_9dof")
    mu: list[float] = described(
        "Road adhesion of this case, one value per adhesion parameter (dimensionless).",
        example=[0.6, 0.6, 0.6, 0.6],
    )
    speeds_kmh: list[float] = described(
        "Operating speed range [lo, hi].", unit="km/h", example=[5, 100]
    )
    design_variables: list[str] = described(
        "Edge names of the designed parameters.", example=["caster_deg"]
    )
    bounds: dict[str, list[float]] = described(
        "Design box searched: edge name -> [lo, hi] in the parameter's edge unit.",
        example={"caster_deg": [0.75, 4.0], "k_t1": [100000.0, 1500000.0]},
    )
    nominal: dict[str, float] = described(
        "Design values by edge name, each in its parameter's edge unit (caster_deg in deg, "
        "stiffnesses in N/m; see GET /v1/models): the design as given.",
        example={"caster_deg": 2.5},
    )
    recommended: dict[str, float] = described(
        "Design values by edge name, each in its parameter's edge unit (caster_deg in deg, "
        "stiffnesses in N/m; see GET /v1/models): the recommendation.",
        example={"caster_deg": 0.75},
    )
    change: dict[str, float] = described(
        "Design values by edge name, each in its parameter's edge unit (caster_deg in deg, "
        "stiffnesses in N/m; see GET /v1/models): recommended − nominal.",
        example={"caster_deg": -1.75},
    )
    distance: float = described(
        "Weighted relative change from nominal (dimensionless, 0 = unchanged).", example=2.96
    )
    before: DesignReport = described(
        "Re-verified metrics of the nominal design (full-model sweep)."
    )
    after: DesignReport = described(
        "Re-verified metrics of the recommended design (full-model sweep)."
    )
    hopf_margin: HopfMarginResult = described(
        "The Hopf margin of the recommendation, with its definition."
    )
    margin_first: MarginFirst | None = described(
        "The alternative design that comes closest to the Hopf margin when the recommendation "
        "does not meet it; null when it does."
    )
    sensitivities: Sensitivities = described(
        "How the margin and the Hopf speeds move with each design variable."
    )
    local_check: list[LocalCheck] = described(
        "Moves of the recommendation toward nominal, one per variable, checked."
    )
    samples: list[SampleRecord] = described("Every evaluated design, in evaluation order.")
    pareto: list[ParetoPoint] = described(
        "Non-dominated samples in (distance, amplitude, coexistence length)."
    )
    goals: dict[str, bool] = described(
        "Goal -> met (bool) for the recommendation: no_coexistence, amplitude_under_limit, "
        "margin, min_caster, in_bounds.",
        example={"margin": True},
    )
    priorities: list[str] = described(
        "Order of the goals used.", example=["shimmy", "margin", "closeness"]
    )
    status: str = described(
        "'ok', 'nominal_ok', 'margin_unreachable', 'shimmy_goal_unreachable' or "
        "'verification_failed' (see message).",
        example="ok",
    )
    message: str = described(
        "Why, in words, with units.", example="Every hard goal met closest to nominal."
    )
    solvers: list[SolverRun] = described("Every solver call (IPOPT, ...) with its status and time.")
    model_evaluations: int = described("Simulated cases in all (count).", example=2680)
    evaluation_counts: EvaluationCounts = described("The work done, by kind and by stage.")
    options: RecommendOptions = described(
        "The optimizer options used (the request's goals and the defaults)."
    )
    seed: int = described("Sobol scrambling seed (integer).", example=0)
    wall_seconds: float = described("Wall time of this case.", unit="s", example=19.3)
    warnings: list[str] = described(
        "What an engineer must know before using the design, in words.",
        example=[
            "The recommended design relies on kingpin friction between 10.1 and 95.9 km/h: ..."
        ],
        default_factory=list,
    )
    amplitude_resolution_deg: float = described(
        "Amplitudes below this are numerically zero (print them as 0).",
        unit="deg",
        example=0.001,
        default=0.0,
    )
    robust: RobustResult | None = described(
        "Only in a robust recommendation (mu_range, uncertain or calibration in the request): "
        "the uncertain box, the scaled distance to the critical manifold, its closest point and "
        "normal, and brute-force audits of the design and of the per-μ design.",
        default=None,
    )

    def to_dict(self) -> dict:
        """JSON-ready data; ``robust`` only for a robust recommendation."""
        out = super().to_dict()
        if out.get("robust") is None:
            out.pop("robust", None)
        return out
