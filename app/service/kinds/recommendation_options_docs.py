"""Field documentation of the recommendation's work and settings (:mod:`optimizer.result`'s
``EvaluationCounts``, :class:`optimizer.options.RecommendOptions` and the verification's
:class:`optimizer.evaluate.Fidelity`), registered like :mod:`.recommendation_docs`."""

from __future__ import annotations

from optimizer.evaluate import Fidelity
from optimizer.options import RecommendOptions
from optimizer.result import EvaluationCounts

from ..field_docs import document

__all__: list[str] = []

document(
    EvaluationCounts,
    {
        "simulated_cases": "Simulated cases (count). Example: 2680.",
        "simulated_designs": "Simulated designs (count). Example: 48.",
        "simulated_seconds": ("s", "Simulated model time. Unit: {unit}. Example: 47052."),
        "linearisations": "Jacobian evaluations (count). Example: 10833.",
        "samples": "Evaluated designs (count). Example: 77.",
        "stage_seconds": (
            "s",
            "Stage -> wall time. Unit: {unit}. Example: {'linear': 5.0, 'sampling': 5.6}.",
        ),
        "distance_evaluations": (
            "Robust design only: distance evaluations of the search (count; null otherwise). "
            "Example: 12."
        ),
        "seeks": "Robust design only: closest-point seeks (count; null otherwise). Example: 3.",
        "nlp_solves": "Robust design only: IPOPT solves (count; null otherwise). Example: 9.",
    },
)
document(
    RecommendOptions,
    {
        "amplitude_limit_deg": (
            "deg",
            "Largest amplitude allowed. Unit: {unit}. Example: 1.",
        ),
        "min_caster_deg": (
            "deg",
            "Smallest caster accepted (binds nothing when the model has no caster_param). "
            "Unit: {unit}. Example: 0.75.",
        ),
        "margin_required": ("1/s", "Required Hopf margin ε. Unit: {unit}. Example: 0.05."),
        "margin_extend_kmh": (
            "km/h",
            "Operating range extension on both sides for the margin. Unit: {unit}. Example: 5.",
        ),
        "priorities": "Order of the goals. Example: ['shimmy', 'margin', 'closeness'].",
        "weights": "Edge name -> weight of its relative change (dimensionless). Example: {}.",
        "n_samples": "Sobol designs sampled (count). Example: 32.",
        "margin_path": "IPOPT closest designs at intermediate margins (count). Example: 3.",
        "line_endpoints": "Segments of the line search (count). Example: 3.",
        "line_rounds": "Line-search rounds (count). Example: 2.",
        "polish_rounds": "Polishing rounds (count). Example: 4.",
        "polish_fractions": "Step fractions of the polishing (dimensionless). Example: [1, 0.5].",
        "local_check": "The closeness check ran (bool). Example: true.",
        "local_step": "Fraction moved toward nominal in the local check. Example: 0.1.",
        "verify_rounds": "Re-verification rounds at most (count). Example: 3.",
        "margin_nlp_step_kmh": (
            "km/h",
            "Speed step of the modes IPOPT tracks. Unit: {unit}. Example: 5.",
        ),
        "margin_check_step_kmh": (
            "km/h",
            "Speed step of the numpy check of every margin. Unit: {unit}. Example: 1.",
        ),
        "hopf_scan_max_kmh": ("km/h", "Hopf points reported up to. Unit: {unit}. Example: 200."),
        "stability_report": "Run the stability report: true, false or 'auto'. Example: 'auto'.",
        "sampling": (
            "Simulation fidelity of the sampling stage. Example: {'name': 'sampling', "
            "'speed_step_kmh': 5.0, ...}."
        ),
        "refine": (
            "Simulation fidelity of the refinement stage. Example: {'name': 'refine', "
            "'speed_step_kmh': 2.5, ...}."
        ),
        "verify": (
            "Simulation fidelity of the re-verification (the sweep protocol). Example: {'name': "
            "'verify', 'speed_step_kmh': 0.5, ...}."
        ),
        "nthreads": "Simulator threads (count); null: all cores. Example: null.",
    },
)
document(
    Fidelity,
    {
        "name": "Fidelity name. Example: 'verify'.",
        "speed_step_kmh": ("km/h", "Speed grid step. Unit: {unit}. Example: 0.5."),
        "excitations_deg": ("deg", "Initial excitations. Unit: {unit}. Example: [2, 10]."),
        "dt": ("s", "Integrator step. Unit: {unit}. Example: 0.001."),
        "t_min": ("s", "Minimum simulated time. Unit: {unit}. Example: 30."),
        "window": ("s", "Amplitude window. Unit: {unit}. Example: 3."),
        "t_extend": ("s", "Extension until converged. Unit: {unit}. Example: 15."),
        "t_max": ("s", "Simulated time cap. Unit: {unit}. Example: 120."),
        "rtol": "Relative amplitude tolerance between windows (dimensionless). Example: 0.0005.",
        "atol_deg": ("deg", "Absolute amplitude tolerance. Unit: {unit}. Example: 0.001."),
    },
)
