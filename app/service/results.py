"""Field documentation of the result dataclasses, applied to the OpenAPI schema.

The result types come from the numerics (stdlib dataclasses, no pydantic there). Their field
*descriptions* for the API (units, examples) are taken, in order, from
``dataclasses.field(metadata={"description": ...})`` on the dataclass, or from :data:`FIELD_DOCS`
here (``document(cls, {...})``). A test checks that every field of every documented dataclass is
described and that no described name is stale.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from dynamics.sweep import CaseFailure, OutputAmplitude, SweepReport

__all__ = ["FIELD_DOCS", "document", "field_docs", "apply_field_docs"]

FIELD_DOCS: dict[type, dict[str, str]] = {}


def document(cls: type, docs: dict[str, str]) -> None:
    """Register API descriptions for the fields of dataclass ``cls``."""
    FIELD_DOCS.setdefault(cls, {}).update(docs)


def field_docs(cls: type) -> dict[str, str]:
    out = dict(FIELD_DOCS.get(cls, {}))
    for f in dataclasses.fields(cls):
        d = f.metadata.get("description") if f.metadata else None
        if d:
            out[f.name] = d
    return out


document(
    SweepReport,
    {
        "model": "Model that was run. Example: 'dual_axle_9dof'.",
        "mu": "Road adhesion used, one value per adhesion parameter of the model (dimensionless). "
        "Example: [0.8, 0.8, 0.8, 0.8].",
        "speeds_kmh": "The speed grid. Unit: km/h. Example: [20.0, 40.0, 60.0].",
        "excitations_deg": "The initial kingpin excitations. Unit: deg. Example: [2.0, 10.0].",
        "amplitude_measure": "How amplitudes are measured: 'max_abs' (max |θ| over the final 3 s "
        "window) or 'half_p2p' (half peak-to-peak). Example: 'max_abs'.",
        "amplitude_deg": "Wheel -> [speed index][excitation index] steady kingpin amplitude. Unit: "
        "deg; null where the case failed (see failures). Example: "
        "{'theta1': [[0.0, 0.0], [1.9, 4.2]]}.",
        "converged": "[speed index][excitation index]: the last two windows agreed (bool). "
        "Example: [[true, true], [true, false]].",
        "status": "[speed index][excitation index] case status: 'converged', 'not converged after "
        "T s' or 'diverged: ...'. Example: [['converged', 'converged']].",
        "protocol_coexistence_kmh": "Axle -> speed intervals [lo, hi] (km/h) where the excitations "
        "end on different attractors (coexisting limit cycles). "
        "Example: {'axle1': [[45.0, 62.5]]}.",
        "max_swing_deg": "Axle -> largest amplitude of its wheels over the sweep. Unit: deg. "
        "Example: {'axle1': 4.2, 'axle2': 3.9}.",
        "output_amplitudes": "Other recorded signal -> its edge unit and amplitudes per [speed "
        "index][excitation index] (deg, deg/s, m/s², ...). Example: "
        "{'a_y': {'unit': 'm/s^2', 'values': [[0.1, 0.4]]}}.",
        "failures": "Cases without an amplitude, with speed (km/h), excitation (deg) and reason. "
        "Example: [] or [{'speed_kmh': 95.0, 'excitation_deg': 10.0, 'reason': "
        "'diverged: non-finite state at t = 12.00 s'}].",
        "parameters": "All parameter values used, by edge name in edge units (caster_deg in deg, "
        "SI otherwise). Example: {'caster_deg': 2.5, 'k_t1': 560000.0}.",
        "simulated_s": "[speed index][excitation index] simulated time. Unit: s; longer where "
        "convergence was slow. Example: [[30.0, 45.0]].",
        "cases": "Number of cases simulated (speeds × excitations, count). Example: 6.",
        "wall_seconds": "Wall-clock time of the sweep. Unit: s. Example: 0.42.",
    },
)
document(
    CaseFailure,
    {
        "speed_kmh": "Speed of the failed case. Unit: km/h. Example: 95.0.",
        "excitation_deg": "Initial excitation of the failed case. Unit: deg. Example: 10.0.",
        "reason": "Why it failed. Example: 'diverged: non-finite state at t = 12.00 s'.",
    },
)
document(
    OutputAmplitude,
    {
        "unit": "Edge unit of the signal (deg, deg/s, m/s, m/s^2, ...). Example: 'deg/s'.",
        "values": "[speed index][excitation index] amplitude in that unit, null where the case "
        "failed. Example: [[0.1, 0.4]].",
    },
)


def _walk_dataclasses(tp: Any, seen: set[type]) -> None:
    import typing

    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        if tp in seen:
            return
        seen.add(tp)
        for hint in typing.get_type_hints(tp).values():
            _walk_dataclasses(hint, seen)
        return
    for arg in typing.get_args(tp):
        _walk_dataclasses(arg, seen)
    if hasattr(tp, "model_fields"):  # pydantic model wrapping dataclasses
        for f in tp.model_fields.values():
            _walk_dataclasses(f.annotation, seen)


def dataclasses_of(types: list[Any]) -> set[type]:
    """All dataclasses reachable from the given result types."""
    seen: set[type] = set()
    for t in types:
        _walk_dataclasses(t, seen)
    return seen


def apply_field_docs(openapi: dict, types: list[Any]) -> None:
    """Set property descriptions of the dataclass components of ``openapi`` (in place)."""
    comps = openapi.get("components", {}).get("schemas", {})
    for cls in dataclasses_of(types):
        docs = field_docs(cls)
        cls_doc = (cls.__doc__ or "").strip().split("\n\n")[0].replace("\n", " ")
        for name, schema in comps.items():
            if name != cls.__name__ and not name.endswith("__" + cls.__name__):
                continue
            if cls_doc and not cls_doc.startswith(cls.__name__ + "("):
                schema["description"] = cls_doc
            for prop, ps in schema.get("properties", {}).items():
                if prop in docs and not ps.get("description"):
                    ps["description"] = docs[prop]


# ----------------------------------------------------------------- stability report (analysis)
from dynamics.analysis import (  # noqa: E402
    AnalysisReport,
    CycleBranchReport,
    CyclePointReport,
    EquilibriumCurve,
    FoldCurveReport,
    HopfPointReport,
    SpecialPointReport,
)

document(
    AnalysisReport,
    {
        "model": "Model analysed. Example: 'dual_axle_9dof'.",
        "mu": "Road adhesion used, one value per adhesion parameter (dimensionless). "
        "Example: [0.8, 0.8, 0.8, 0.8].",
        "speed_range_kmh": "[lo, hi] of the analysis. Unit: km/h. Example: [1.0, 120.0].",
        "hopf_points": "Hopf points of straight running, friction excluded and included. "
        "Example: [{'speed_kmh': 7.47, 'friction': 'excluded', ...}].",
        "equilibrium": "Largest real part of the eigenvalues at x = 0 vs speed, per friction "
        "treatment. Example: [{'friction': 'included', 'speeds_kmh': [1, 2], ...}].",
        "cycle_branches": "Runs of limit cycles of one stability along the continued branches "
        "(stable solid, unstable = trigger threshold). Example: [{'stable': true, "
        "'points': [...]}].",
        "folds_kmh": "Speeds of the folds of cycles (LPC). Unit: km/h. Example: [10.95, 71.87].",
        "coexistence_kmh": "Speed intervals [lo, hi] where more than one attractor exists, "
        "from the "
        "branches (independent of any excitation). Unit: km/h. "
        "Example: [[10.95, 71.87]].",
        "trigger_threshold_deg": "Unstable-cycle amplitude per wheel vs speed: the smallest "
        "disturbance that triggers shimmy. Keys speed_kmh (km/h) and "
        "<wheel>_deg (deg). "
        "Example: [{'speed_kmh': 65.0, 'theta1_deg': 0.94}].",
        "special_points": "Bifurcations of cycles on the branches (LPC fold, PD, NS). "
        "Example: [{'kind': 'LPC', 'speed_kmh': 71.87, ...}].",
        "fold_curves": "Two-parameter fold curves (speed, parameter): boundary of the coexistence "
        "region. Example: [{'param': 'caster_deg', 'unit': 'deg', ...}].",
        "output_units": "Edge unit of each non-wheel output in output_amplitude. "
        "Example: {'r': 'deg/s', 'a_y': 'm/s^2'}.",
        "branch_messages": "How each continued branch ended. Example: ['closed loop (isola)'].",
        "status": "'ok', or 'partial' when a branch was lost (see branch_messages). Example: 'ok'.",
        "message": "Summary of the branch search. "
        "Example: 'branch seeded at 13.8 km/h: closed loop'.",
        "parameters": "All parameter values used, by edge name in edge units. "
        "Example: {'caster_deg': 2.5}.",
        "wall_seconds": "Wall-clock time of the analysis. Unit: s. Example: 2.3.",
    },
)
document(
    HopfPointReport,
    {
        "speed_kmh": "Speed of the Hopf point. Unit: km/h. Example: 7.47.",
        "frequency_hz": "Frequency of the critical eigenvalue pair. Unit: Hz. Example: 1.35.",
        "friction": "'excluded' (M = 0 in the linearisation) or 'included'. Example: 'excluded'.",
        "direction": "'stability_lost' or 'stability_regained' as speed increases. "
        "Example: 'stability_lost'.",
        "first_lyapunov": "First Lyapunov coefficient l1 (unit 1/rad² over the SI state; < 0 "
        "supercritical); null if not computed. Example: -0.0087.",
        "kind": "'supercritical', 'subcritical', 'degenerate' or null. Example: 'supercritical'.",
        "converged": "Newton refinement converged (bool). Example: true.",
        "message": "Status of the refinement. Example: 'converged in 3 Newton iterations'.",
        "other_unstable": "Other eigenvalues with positive real part there (count); 0 means "
        "straight running itself changes stability. Example: 0.",
    },
)
document(
    CyclePointReport,
    {
        "speed_kmh": "Speed of the cycle. Unit: km/h. Example: 65.0.",
        "period_s": "Period of the cycle. Unit: s. Example: 0.498.",
        "amplitude_deg": "Wheel -> max |θ| on the cycle. Unit: deg. Example: {'theta1': 1.74}.",
        "floquet_max_abs": "Largest modulus of the non-trivial Floquet multipliers "
        "(> 1: unstable). "
        "Example: 0.853.",
        "output_amplitude": "Other output -> amplitude on the cycle, unit in output_units. "
        "Example: {'r': 3.6}.",
    },
)
document(
    CycleBranchReport,
    {
        "stable": "All non-trivial Floquet multipliers inside the unit circle (bool). "
        "Example: true.",
        "points": "Cycles along the run, in branch order. Example: [{'speed_kmh': 65.0, ...}].",
        "branch": "Index of the continued branch this run belongs to (count). Example: 0.",
    },
)
document(
    EquilibriumCurve,
    {
        "friction": "'included' or 'excluded' (M = 0). Example: 'included'.",
        "speeds_kmh": "Speed grid. Unit: km/h. Example: [1.0, 2.0].",
        "max_real_per_s": "Largest real part of the Jacobian eigenvalues at x = 0. Unit: 1/s. "
        "Example: [-0.5, -0.4].",
        "stable_kmh": "Speed intervals [lo, hi] where x = 0 is linearly stable. Unit: km/h. "
        "Example: [[1.0, 120.0]].",
    },
)
document(
    SpecialPointReport,
    {
        "kind": "'LPC' (fold of cycles), 'PD' (period doubling) or 'NS' (torus). Example: 'LPC'.",
        "speed_kmh": "Speed of the bifurcation. Unit: km/h. Example: 71.87.",
        "period_s": "Period of the cycle there. Unit: s. Example: 0.47.",
        "floquet_max_abs": "Largest non-trivial multiplier modulus (≈ 1 at a fold). Example: 1.0.",
        "refined": "Located by Newton on the bifurcation condition (bool). Example: true.",
        "message": "Refinement note, empty when refined. Example: ''.",
    },
)
document(
    FoldCurveReport,
    {
        "param": "Second parameter of the curve (edge name, or 'mu'). Example: 'caster_deg'.",
        "unit": "Edge unit of param. Example: 'deg'.",
        "speed_kmh": "Speeds along the curve. Unit: km/h. Example: [11.0, 29.0, 71.9].",
        "value": "Parameter values along the curve, edge unit. Example: [2.5, 0.74, 2.5].",
        "status": "0 when both ends ended normally, else 1 (count). Example: 0.",
        "message": "How the curve ended. Example: 'reached the parameter bound'.",
    },
)
