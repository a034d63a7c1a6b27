"""Field documentation of the recommendation result (:mod:`optimizer.result`): every field's
description and unit for the OpenAPI document (registered with
:func:`app.service.field_docs.document`; ``(unit, text)`` entries give the unit as ``x-unit``).

Edge units throughout: degrees in names ending ``_deg``, km/h in names ending ``_kmh``, margins
and decay rates in 1/s, stiffnesses in N/m. Design values (``design``, ``nominal``,
``recommended``, ...) are keyed by edge name, each in its parameter's edge unit (see
``GET /v1/models``), so those maps carry no single unit.
"""

from __future__ import annotations

from optimizer.result import (
    AmplitudeCurves,
    DesignReport,
    HopfInfo,
    HopfMarginResult,
    HopfSpeedSensitivity,
    LocalCheck,
    MarginFirst,
    MarginInfo,
    ParetoPoint,
    Recommendation,
    SampleRecord,
    Sensitivities,
    SolverRun,
    StabilitySummary,
    SweepGrid,
    ThresholdSummary,
)

from ..field_docs import document, publish
from . import recommendation_options_docs  # noqa: F401  (the work and settings)
from .robust_out import RobustResult

__all__ = ["DESIGN_VALUES"]

#: How every map of design values is described.
DESIGN_VALUES = (
    "Design values by edge name, each in its parameter's edge unit (caster_deg in deg, "
    "stiffnesses in N/m; see GET /v1/models)"
)

document(
    Recommendation,
    {
        "model": "Model the design is for. Example: 'dual_axle_9dof'.",
        "mu": (
            "Road adhesion of this case, one value per adhesion parameter (dimensionless). "
            "Example: [0.6, 0.6, 0.6, 0.6]."
        ),
        "speeds_kmh": ("km/h", "Operating speed range [lo, hi]. Unit: {unit}. Example: [5, 100]."),
        "design_variables": "Edge names of the designed parameters. Example: ['caster_deg'].",
        "bounds": (
            "Design box searched: edge name -> [lo, hi] in the parameter's edge unit. Example: "
            "{'caster_deg': [0.75, 4.0], 'k_t1': [100000.0, 1500000.0]}."
        ),
        "nominal": f"{DESIGN_VALUES}: the design as given. Example: {{'caster_deg': 2.5}}.",
        "recommended": f"{DESIGN_VALUES}: the recommendation. Example: {{'caster_deg': 0.75}}.",
        "change": f"{DESIGN_VALUES}: recommended − nominal. Example: {{'caster_deg': -1.75}}.",
        "distance": (
            "Weighted relative change from nominal (dimensionless, 0 = unchanged). Example: 2.96."
        ),
        "before": (
            "Re-verified metrics of the nominal design (full-model sweep). Example: "
            "{'max_amplitude_deg': 9.19, 'margin': {...}, ...}."
        ),
        "after": (
            "Re-verified metrics of the recommended design (full-model sweep). Example: "
            "{'max_amplitude_deg': 0.0, 'margin': {...}, ...}."
        ),
        "hopf_margin": (
            "The Hopf margin of the recommendation, with its definition. Example: {'achieved': "
            "-0.81, 'nominal': -1.07, 'required': 0.05, ...}."
        ),
        "margin_first": (
            "The alternative design that comes closest to the Hopf margin when the "
            "recommendation does not meet it; null when it does. Example: {'design': "
            "{'caster_deg': 0.75, ...}, 'achieved': -0.30, ...}."
        ),
        "sensitivities": (
            "How the margin and the Hopf speeds move with each design variable. Example: "
            "{'margin_per_unit': {'caster_deg': -0.28}, ...}."
        ),
        "local_check": (
            "Moves of the recommendation toward nominal, one per variable, checked. Example: "
            "[{'variable': 'caster_deg', 'broken': ['margin'], ...}]."
        ),
        "samples": (
            "Every evaluated design, in evaluation order. Example: [{'stage': 'nominal', "
            "'margin': -0.64, ...}]."
        ),
        "pareto": (
            "Non-dominated samples in (distance, amplitude, coexistence length). Example: "
            "[{'distance': 0.0, 'amplitude_deg': 0.0, ...}]."
        ),
        "goals": (
            "Goal -> met (bool) for the recommendation: no_coexistence, amplitude_under_limit, "
            "margin, min_caster, in_bounds. Example: {'margin': true}."
        ),
        "priorities": "Order of the goals used. Example: ['shimmy', 'margin', 'closeness'].",
        "status": (
            "'ok', 'nominal_ok', 'margin_unreachable', 'shimmy_goal_unreachable' or "
            "'verification_failed' (see message). Example: 'ok'."
        ),
        "message": "Why, in words, with units. Example: 'Every hard goal met closest to nominal.'.",
        "solvers": (
            "Every solver call (IPOPT, ...) with its status and time. Example: [{'solver': "
            "'ipopt', 'status': 'Solve_Succeeded', ...}]."
        ),
        "model_evaluations": "Simulated cases in all (count). Example: 2680.",
        "evaluation_counts": (
            "The work done, by kind and by stage. Example: {'simulated_cases': 2680, "
            "'stage_seconds': {...}, ...}."
        ),
        "options": (
            "The optimizer options used (the request's goals and the defaults). Example: "
            "{'amplitude_limit_deg': 1.0, 'n_samples': 32, ...}."
        ),
        "seed": "Sobol scrambling seed (integer). Example: 0.",
        "wall_seconds": ("s", "Wall time of this case. Unit: {unit}. Example: 19.3."),
        "warnings": (
            "What an engineer must know before using the design, in words. Example: ['The "
            "recommended design relies on kingpin friction between 10.1 and 95.9 km/h: ...']."
        ),
        "amplitude_resolution_deg": (
            "deg",
            "Amplitudes below this are numerically zero (print them as 0). Unit: {unit}. "
            "Example: 0.001.",
        ),
        "robust": (
            "Only in a robust recommendation (mu_range, uncertain or calibration in the "
            "request): the uncertain box, the scaled distance to the critical manifold, its "
            "closest point and normal, and brute-force audits of the design and of today's "
            "per-μ design. Example: null."
        ),
    },
)
publish(Recommendation, "robust", RobustResult)
document(
    DesignReport,
    {
        "design": f"{DESIGN_VALUES}: the design this report is about. Example: {{'k_t1': 560000}}.",
        "max_swing_deg": (
            "deg",
            "Axle -> largest steady kingpin amplitude of its wheels over the verification sweep. "
            "Unit: {unit}. Example: {'axle1': 3.2, 'axle2': 9.1}.",
        ),
        "max_amplitude_deg": (
            "deg",
            "Largest steady kingpin amplitude over all wheels. Unit: {unit}. Example: 9.1.",
        ),
        "protocol_coexistence_kmh": (
            "km/h",
            "Axle -> speed intervals [lo, hi] where the two excitations end on different "
            "attractors. Unit: {unit}. Example: {'axle1': [[14.5, 54.0]], 'axle2': []}.",
        ),
        "coexistence_length_kmh": (
            "km/h",
            "Total length of the protocol-coexistence intervals inside the operating range. "
            "Unit: {unit}. Example: 39.5.",
        ),
        "over_limit_length_kmh": (
            "km/h",
            "Length of the speeds where the amplitude exceeds the limit. Unit: {unit}. Example: 0.",
        ),
        "failed_cases": "Cases of the sweep without an amplitude, with the reason. Example: [].",
        "unconverged_cases": "Cases that did not converge within the time cap (count). Example: 0.",
        "sweep": (
            "The verification sweep: grid, excitations, cases, fidelity. Example: {'speeds_kmh': "
            "[5, 100, 0.5], 'excitations_deg': [2, 10], 'cases': 382, 'fidelity': 'verify'}."
        ),
        "hopf_points": (
            "Friction-excluded Hopf points of straight running, with sensitivities. Example: "
            "[{'speed_kmh': 11.63, 'direction': 'stability_lost', ...}]."
        ),
        "hopf_points_friction_included": (
            "Hopf points of straight running with the friction law linearised as is. Example: []."
        ),
        "margin": (
            "The friction-excluded Hopf margin of this design. Example: {'achieved': 0.05, "
            "'unstable_kmh': [], ...}."
        ),
        "fold_coexistence_kmh": (
            "km/h",
            "Speed intervals [lo, hi] with more than one attractor from the stability report "
            "(folds of cycles); null when it did not run. Unit: {unit}. Example: [[14.5, 54.2]].",
        ),
        "trigger_threshold_deg": (
            "Smallest disturbance that triggers shimmy (the unstable cycle), from the stability "
            "report; null when there is none. Example: {'min_deg': 2.48, 'at_speed_kmh': "
            "34.7, 'speeds_kmh': [14.5, 54.2]}."
        ),
        "stability_report": (
            "The stability report of this design summarised (status 'ok', 'partial' or "
            "'failed'); null when it did not run. Example: {'status': 'ok', "
            "'coexistence_kmh': [[14.5, 54.2]], ...}."
        ),
        "goals": "Goal -> met (bool) for this design. Example: {'no_coexistence': true}.",
        "distance": "Weighted relative change from nominal (dimensionless). Example: 0.",
        "amplitude_curves": (
            "Steady amplitude vs speed per axle and excitation from the verification sweep "
            "(the design review's amplitude curves). Example: {'speeds_kmh': [5.0, 5.5], "
            "'excitations_deg': [2, 10], 'axles': {'axle1': [[0.0, 0.0], [0.0, 3.1]]}}."
        ),
    },
)
document(
    AmplitudeCurves,
    {
        "speeds_kmh": ("km/h", "The speed grid. Unit: {unit}. Example: [5.0, 5.5, 6.0]."),
        "excitations_deg": ("deg", "Initial excitations. Unit: {unit}. Example: [2, 10]."),
        "axles": (
            "deg",
            "Axle -> [speed index][excitation index] steady amplitude (max over its wheels), "
            "null where the case failed. Unit: {unit}. Example: {'axle1': [[0.0, 3.1]]}.",
        ),
    },
)
document(
    HopfInfo,
    {
        "speed_kmh": ("km/h", "Speed of the Hopf point. Unit: {unit}. Example: 11.63."),
        "frequency_hz": ("Hz", "Frequency of the critical mode. Unit: {unit}. Example: 1.40."),
        "direction": (
            "'stability_lost' or 'stability_regained' as speed increases. Example: "
            "'stability_lost'."
        ),
        "kind": "'supercritical', 'subcritical', 'degenerate' or null. Example: 'supercritical'.",
        "first_lyapunov": (
            "1/rad²",
            "First Lyapunov coefficient l1 (unit {unit} over the SI state; < 0 supercritical); "
            "null if not computed. Example: -0.0326.",
        ),
        "dspeed_kmh": (
            "Edge name -> d(Hopf speed in km/h)/d(variable) per edge unit of the variable "
            "(km/h per deg, km/h per N/m); null where not computable. Example: {'caster_deg': "
            "-2.45}."
        ),
    },
)
document(
    MarginInfo,
    {
        "achieved": (
            "1/s",
            "Hopf margin −max Re λ of the friction-excluded shimmy modes over speeds_kmh. "
            "Unit: {unit}; negative: straight running unstable without friction somewhere. "
            "Example: 0.05.",
        ),
        "required": ("1/s", "Required margin ε. Unit: {unit}. Example: 0.05."),
        "met": "achieved >= required (bool). Example: true.",
        "worst_speed_kmh": ("km/h", "Speed of the least damped mode. Unit: {unit}. Example: 39."),
        "worst_frequency_hz": (
            "Hz",
            "Frequency of the least damped mode. Unit: {unit}. Example: 1.86.",
        ),
        "speeds_kmh": (
            "km/h",
            "Speeds [lo, hi] covered. Unit: {unit}. Example: [1, 105].",
        ),
        "unstable_kmh": (
            "km/h",
            "Speed intervals [lo, hi] where straight running is unstable with friction "
            "excluded (there the design relies on kingpin friction). Unit: {unit}. Example: "
            "[[10.1, 95.9]].",
        ),
    },
)
document(
    SweepGrid,
    {
        "speeds_kmh": ("km/h", "Speed grid [lo, hi, step]. Unit: {unit}. Example: [5, 100, 0.5]."),
        "excitations_deg": ("deg", "Initial excitations. Unit: {unit}. Example: [2, 10]."),
        "cases": "Cases simulated (count). Example: 382.",
        "fidelity": "Name of the simulation fidelity. Example: 'verify'.",
    },
)
document(
    ThresholdSummary,
    {
        "min_deg": (
            "deg",
            "Smallest trigger amplitude (max over the wheels). Unit: {unit}. Example: 0.93.",
        ),
        "at_speed_kmh": ("km/h", "Speed where it is smallest. Unit: {unit}. Example: 36.4."),
        "speeds_kmh": (
            "km/h",
            "Speed span [lo, hi] of the threshold curve. Unit: {unit}. Example: [14.5, 54.2].",
        ),
    },
)
document(
    StabilitySummary,
    {
        "ok": "status == 'ok' (bool). Example: true.",
        "status": (
            "'ok', 'partial' (a branch or probe was lost: a cycle may be missing, see message) "
            "or 'failed'. Example: 'ok'."
        ),
        "message": (
            "What the branch search found, with units. Example: 'branch seeded at 24.2 km/h: "
            "closed loop (isola)'."
        ),
        "coexistence_kmh": (
            "km/h",
            "Speed intervals [lo, hi] with more than one attractor; null when failed. "
            "Unit: {unit}. Example: [[14.5, 54.2]].",
        ),
        "folds_kmh": ("km/h", "Folds of cycles. Unit: {unit}. Example: [14.51, 54.22]."),
        "threshold": (
            "The trigger threshold summarised; null when there is no unstable cycle. Example: "
            "{'min_deg': 2.48, 'at_speed_kmh': 34.7, 'speeds_kmh': [14.5, 54.2]}."
        ),
        "elapsed_s": ("s", "Wall time of the report. Unit: {unit}. Example: 2.1."),
        "source": "Function that made it. Example: 'dynamics.analysis.run_analysis'.",
        "report": (
            "The full stability report of the design (branches, Hopf points, fold curves for "
            "the nominal design); null when failed. Example: {'model': 'dual_axle_9dof', "
            "'cycle_branches': [...], ...}."
        ),
    },
)
document(
    LocalCheck,
    {
        "variable": "Edge name of the variable moved. Example: 'caster_deg'.",
        "moved_from": "Value before the move, in the variable's edge unit. Example: 0.75.",
        "moved_to": "Value after the move, in the variable's edge unit. Example: 0.925.",
        "step_fraction": (
            "Fraction of the change from nominal moved back (dimensionless). Example: 0.1."
        ),
        "broken": "Goals the moved design breaks (empty: it meets all). Example: ['margin'].",
        "speeds_kmh": (
            "km/h",
            "Speeds checked, or 'all' for the whole grid. Unit: {unit}. Example: [35, 40].",
        ),
        "evidence": ("Why, with units. Example: 'friction-excluded margin 0.00088 < 0.05 1/s'."),
    },
)
document(
    MarginFirst,
    {
        "design": f"{DESIGN_VALUES}: the margin-first design. Example: {{'caster_deg': 0.75}}.",
        "achieved": ("1/s", "Its Hopf margin. Unit: {unit}. Example: 0.031."),
        "report": (
            "Its re-verified metrics (full-model sweep). Example: {'max_amplitude_deg': 0.0, ...}."
        ),
        "message": (
            "How it was found. Example: 'largest friction-excluded margin in the box: 0.031 1/s "
            "(required 0.05); IPOPT Solve_Succeeded'."
        ),
    },
)
document(
    SolverRun,
    {
        "solver": "Solver name. Example: 'ipopt'.",
        "purpose": "What it solved. Example: 'maximise the friction-excluded margin over the box'.",
        "status": "Solver status. Example: 'Solve_Succeeded'.",
        "success": "It succeeded (bool). Example: true.",
        "iterations": "Iterations (count). Example: 41.",
        "wall_seconds": ("s", "Wall time. Unit: {unit}. Example: 1.03."),
        "message": "Notes. Example: 'numpy check on 105 speeds passed'.",
    },
)
document(
    SampleRecord,
    {
        "design": f"{DESIGN_VALUES}. Example: {{'caster_deg': 2.5}}.",
        "stage": "Search stage that evaluated it. Example: 'sobol'.",
        "fidelity": "Simulation fidelity, null if not simulated. Example: 'sampling'.",
        "speeds": "'grid' (whole grid) or 'focus' (subset, local check). Example: 'grid'.",
        "amplitude_deg": (
            "deg",
            "Largest steady amplitude; null if not simulated. Unit: {unit}. Example: 3.1.",
        ),
        "coexistence_length_kmh": (
            "km/h",
            "Protocol-coexistence length; null if not simulated. Unit: {unit}. Example: 12.5.",
        ),
        "over_limit_length_kmh": (
            "km/h",
            "Length above the amplitude limit; null if not simulated. Unit: {unit}. Example: 0.",
        ),
        "violation_kmh": (
            "km/h",
            "Length of the speeds violating a shimmy goal; null if not simulated. Unit: {unit}. "
            "Example: 0.",
        ),
        "shimmy_ok": "Shimmy goals met (bool); null if not simulated. Example: true.",
        "margin": ("1/s", "Friction-excluded Hopf margin. Unit: {unit}. Example: -0.64."),
        "margin_ok": "Margin met (bool). Example: false.",
        "distance": "Weighted relative change from nominal (dimensionless). Example: 0.",
    },
)
document(
    ParetoPoint,
    {
        "design": f"{DESIGN_VALUES}. Example: {{'caster_deg': 2.5}}.",
        "distance": "Weighted relative change from nominal (dimensionless). Example: 0.",
        "amplitude_deg": ("deg", "Largest steady amplitude. Unit: {unit}. Example: 0."),
        "coexistence_length_kmh": (
            "km/h",
            "Protocol-coexistence length. Unit: {unit}. Example: 0.",
        ),
        "sample": "Index in samples (count). Example: 76.",
    },
)
document(
    HopfMarginResult,
    {
        "achieved": ("1/s", "Hopf margin of the recommendation. Unit: {unit}. Example: 0.05."),
        "required": ("1/s", "Required margin ε. Unit: {unit}. Example: 0.05."),
        "met": "achieved >= required (bool). Example: true.",
        "reachable": "Some design of the box meets it (bool). Example: true.",
        "best_achievable": (
            "1/s",
            "Largest margin in the box. Unit: {unit}. Example: 0.083.",
        ),
        "speeds_kmh": ("km/h", "Speeds [lo, hi] it covers. Unit: {unit}. Example: [1, 105]."),
        "hard": "It was a hard goal (bool). Example: true.",
        "nominal": ("1/s", "Hopf margin of the nominal design. Unit: {unit}. Example: -0.64."),
        "definition": (
            "What the margin is, in words. Example: 'Hopf margin = −max Re λ (1/s) of the "
            "shimmy modes of straight running with kingpin friction excluded, over 1–105 km/h "
            "...'."
        ),
    },
)
document(
    HopfSpeedSensitivity,
    {
        "speed_kmh": ("km/h", "The Hopf speed. Unit: {unit}. Example: 11.63."),
        "direction": "'stability_lost' or 'stability_regained'. Example: 'stability_lost'.",
        "per_unit": (
            "Edge name -> d(Hopf speed km/h)/d(variable) per edge unit; null where not "
            "computable. Example: {'caster_deg': -2.45}."
        ),
    },
)
document(
    Sensitivities,
    {
        "margin_per_unit": (
            "Edge name -> d(margin, 1/s)/d(variable) per edge unit of the variable (1/s per "
            "deg, 1/s per N/m). Example: {'caster_deg': -0.28}."
        ),
        "margin_worst_speed_kmh": (
            "km/h",
            "Speed where the margin is evaluated. Unit: {unit}. Example: 39.",
        ),
        "hopf_speed_kmh_per_unit": (
            "Per Hopf point, its speed's gradient. Example: [{'speed_kmh': 11.63, 'per_unit': "
            "{'caster_deg': -2.45}, ...}]."
        ),
        "units": "Edge name -> unit of its sensitivity. Example: {'caster_deg': 'per deg'}.",
        "method": "How they were computed. Example: 'implicit-function theorem ...'.",
    },
)
