"""Field documentation of the result dataclasses: descriptions and units, applied to the OpenAPI
schema.

The result types come from the numerics (stdlib dataclasses, no pydantic there). Their field
*descriptions* for the API (units, examples) are taken, in order, from
``dataclasses.field(metadata={"description": ...})`` on the dataclass, or from :data:`FIELD_DOCS`
here (``document(cls, {...})``). Their *units* (``x-unit`` in the schema) come from
``metadata={"unit": ...}`` or from :data:`FIELD_UNITS`: an entry ``(unit, text)`` of
:func:`document` gives both, ``{unit}`` in the text standing for the unit, so each unit is
written once; :func:`declare_units` gives units alone (for dataclasses described elsewhere).
Dimensionless numbers, counts and fields of mixed units carry none. A test checks that every
field of every documented dataclass is described and that no described name is stale.
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Mapping
from typing import Any

from dynamics.analysis import (
    AnalysisReport,
    CycleBranchReport,
    CyclePointReport,
    EquilibriumCurve,
    FoldCurveReport,
    FoldTipReport,
    HopfPointReport,
    SpecialPointReport,
)
from dynamics.sweep import CaseFailure, OutputAmplitude, SweepReport

from .schemas.common import X_UNIT

__all__ = [
    "FIELD_DOCS",
    "FIELD_UNITS",
    "FIELD_SCHEMAS",
    "document",
    "declare_units",
    "publish",
    "field_docs",
    "field_units",
    "dataclasses_of",
    "apply_field_docs",
]

#: Dataclass -> field name -> API description.
FIELD_DOCS: dict[type, dict[str, str]] = {}
#: Dataclass -> field name -> edge unit of its numbers ("km/h", "deg", "s", ...).
FIELD_UNITS: dict[type, dict[str, str]] = {}
#: Dataclass -> field name -> pydantic model published as that field's schema (a field the
#: numerics keep as plain JSON, typed for the API: see :func:`publish`).
FIELD_SCHEMAS: dict[type, dict[str, Any]] = {}


def publish(cls: type, name: str, model: Any) -> None:
    """Publish ``model`` (a pydantic model) as the schema of field ``name`` of dataclass
    ``cls`` (nullable), in place of the plain object the dataclass declares."""
    FIELD_SCHEMAS.setdefault(cls, {})[name] = model


def _published(comps: dict, model: Any) -> dict:
    """A $ref to ``model``'s schema, adding it and its definitions to ``comps``."""
    js = model.model_json_schema(ref_template="#/components/schemas/{model}")
    for k, v in js.pop("$defs", {}).items():
        comps.setdefault(k, v)
    comps.setdefault(model.__name__, js)
    return {"$ref": f"#/components/schemas/{model.__name__}"}


def document(cls: type, docs: Mapping[str, str | tuple[str, str]]) -> None:
    """Register API descriptions for the fields of dataclass ``cls``.

    docs: field -> description, or -> (unit, description) where ``{unit}`` in the description
    stands for the unit (registered in :data:`FIELD_UNITS` as well).
    """
    for name, entry in docs.items():
        if isinstance(entry, tuple):
            unit, text = entry
            FIELD_UNITS.setdefault(cls, {})[name] = unit
            entry = text.replace("{unit}", unit)
        FIELD_DOCS.setdefault(cls, {})[name] = entry


def declare_units(cls: type, units: Mapping[str, str]) -> None:
    """Register the units of fields of ``cls`` without descriptions."""
    FIELD_UNITS.setdefault(cls, {}).update(units)


def _from_metadata(cls: type, key: str) -> dict[str, str]:
    return {f.name: f.metadata[key] for f in dataclasses.fields(cls) if f.metadata.get(key, None)}


def field_docs(cls: type) -> dict[str, str]:
    """Field -> description of dataclass ``cls`` (metadata first, then :data:`FIELD_DOCS`)."""
    return {**FIELD_DOCS.get(cls, {}), **_from_metadata(cls, "description")}


def field_units(cls: type) -> dict[str, str]:
    """Field -> unit of dataclass ``cls`` (metadata first, then :data:`FIELD_UNITS`)."""
    return {**FIELD_UNITS.get(cls, {}), **_from_metadata(cls, "unit")}


def _walk_dataclasses(tp: Any, seen: set[type]) -> None:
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
    """Set property descriptions and ``x-unit`` of the dataclass components of ``openapi``
    (in place)."""
    comps = openapi.get("components", {}).get("schemas", {})
    for cls in dataclasses_of(types):
        docs, units = field_docs(cls), field_units(cls)
        cls_doc = (cls.__doc__ or "").strip().split("\n\n")[0].replace("\n", " ")
        for name, schema in list(comps.items()):
            if name != cls.__name__ and not name.endswith("__" + cls.__name__):
                continue
            if cls_doc and not cls_doc.startswith(cls.__name__ + "("):
                schema["description"] = cls_doc
            for prop, model in FIELD_SCHEMAS.get(cls, {}).items():
                if prop in schema.get("properties", {}):
                    ref = _published(comps, model)
                    ps = schema["properties"][prop]
                    for key in ("anyOf", "type", "additionalProperties"):
                        ps.pop(key, None)
                    ps["anyOf"] = [ref, {"type": "null"}]
            for prop, ps in schema.get("properties", {}).items():
                if prop in docs and not ps.get("description"):
                    ps["description"] = docs[prop]
                if prop in units:
                    ps.setdefault(X_UNIT, units[prop])


# ----------------------------------------------------------------- speed sweep
document(
    SweepReport,
    {
        "model": "Model that was run. Example: 'dual_axle_9dof'.",
        "mu": (
            "Road adhesion used, one value per adhesion parameter of the model (dimensionless). "
            "Example: [0.8, 0.8, 0.8, 0.8]."
        ),
        "speeds_kmh": (
            "km/h",
            "The speed grid. Unit: {unit}. Example: [20.0, 40.0, 60.0].",
        ),
        "excitations_deg": (
            "deg",
            "The initial kingpin excitations. Unit: {unit}. Example: [2.0, 10.0].",
        ),
        "amplitude_measure": (
            "How amplitudes are measured: 'max_abs' (max |θ| over the final 3 s window) or "
            "'half_p2p' (half peak-to-peak). Example: 'max_abs'."
        ),
        "amplitude_deg": (
            "deg",
            "Wheel -> [speed index][excitation index] steady kingpin amplitude. Unit: {unit}; "
            "null where the case failed (see failures). Example: {'theta1': [[0.0, 0.0], [1.9, "
            "4.2]]}.",
        ),
        "converged": (
            "[speed index][excitation index]: the last two windows agreed (bool). Example: [[true, "
            "true], [true, false]]."
        ),
        "status": (
            "[speed index][excitation index] case status: 'converged', 'not converged after T "
            "s' or "
            "'diverged: ...'. Example: [['converged', 'converged']]."
        ),
        "protocol_coexistence_kmh": (
            "km/h",
            "Axle -> speed intervals [lo, hi] ({unit}) where the excitations end on different "
            "attractors (coexisting limit cycles). Example: {'axle1': [[45.0, 62.5]]}.",
        ),
        "max_swing_deg": (
            "deg",
            "Axle -> largest amplitude of its wheels over the sweep. Unit: {unit}. Example: "
            "{'axle1': 4.2, 'axle2': 3.9}.",
        ),
        "output_amplitudes": (
            "Other recorded signal -> its edge unit and amplitudes per [speed index][excitation "
            "index] (deg, deg/s, m/s², ...). Example: {'a_y': {'unit': 'm/s^2', 'values': [[0.1, "
            "0.4]]}}."
        ),
        "failures": (
            "Cases without an amplitude, with speed (km/h), excitation (deg) and reason. "
            "Example: [] "
            "or [{'speed_kmh': 95.0, 'excitation_deg': 10.0, 'reason': 'diverged: non-finite state "
            "at t = 12.00 s'}]."
        ),
        "parameters": (
            "All parameter values used, by edge name in edge units (caster_deg in deg, SI "
            "otherwise). Example: {'caster_deg': 2.5, 'k_t1': 560000.0}."
        ),
        "simulated_s": (
            "s",
            "[speed index][excitation index] simulated time. Unit: {unit}; longer where "
            "convergence was slow. Example: [[30.0, 45.0]].",
        ),
        "cases": "Number of cases simulated (speeds × excitations, count). Example: 6.",
        "wall_seconds": (
            "s",
            "Wall-clock time of the sweep. Unit: {unit}. Example: 0.42.",
        ),
    },
)
document(
    CaseFailure,
    {
        "speed_kmh": (
            "km/h",
            "Speed of the failed case. Unit: {unit}. Example: 95.0.",
        ),
        "excitation_deg": (
            "deg",
            "Initial excitation of the failed case. Unit: {unit}. Example: 10.0.",
        ),
        "reason": "Why it failed. Example: 'diverged: non-finite state at t = 12.00 s'.",
    },
)
document(
    OutputAmplitude,
    {
        "unit": "Edge unit of the signal (deg, deg/s, m/s, m/s^2, ...). Example: 'deg/s'.",
        "values": (
            "[speed index][excitation index] amplitude in that unit, null where the case failed. "
            "Example: [[0.1, 0.4]]."
        ),
    },
)


# ----------------------------------------------------------------- stability report (analysis)
document(
    AnalysisReport,
    {
        "model": "Model analysed. Example: 'dual_axle_9dof'.",
        "mu": (
            "Road adhesion used, one value per adhesion parameter (dimensionless). Example: [0.8, "
            "0.8, 0.8, 0.8]."
        ),
        "speed_range_kmh": (
            "km/h",
            "[lo, hi] of the analysis. Unit: {unit}. Example: [1.0, 120.0].",
        ),
        "hopf_points": (
            "Hopf points of straight running, friction excluded and included. Example: "
            "[{'speed_kmh': 7.47, 'friction': 'excluded', ...}]."
        ),
        "equilibrium": (
            "Largest real part of the eigenvalues at x = 0 vs speed, per friction treatment. "
            "Example: [{'friction': 'included', 'speeds_kmh': [1, 2], ...}]."
        ),
        "cycle_branches": (
            "Runs of limit cycles of one stability along the continued branches (stable solid, "
            "unstable = trigger threshold). Example: [{'stable': true, 'points': [...]}]."
        ),
        "folds_kmh": (
            "km/h",
            "Speeds of the folds of cycles (LPC). Unit: {unit}. Example: [10.95, 71.87].",
        ),
        "coexistence_kmh": (
            "km/h",
            "Speed intervals [lo, hi] where more than one attractor exists, from the branches "
            "(independent of any excitation). Unit: {unit}. Example: [[10.95, 71.87]].",
        ),
        "trigger_threshold_deg": (
            "Unstable-cycle amplitude per wheel vs speed: the smallest disturbance that triggers "
            "shimmy. Keys speed_kmh (km/h) and <wheel>_deg (deg). Example: [{'speed_kmh': 65.0, "
            "'theta1_deg': 0.94}]."
        ),
        "special_points": (
            "Bifurcations of cycles on the branches (LPC fold, PD, NS). Example: [{'kind': 'LPC', "
            "'speed_kmh': 71.87, ...}]."
        ),
        "fold_curves": (
            "Two-parameter fold curves (speed, parameter): boundary of the coexistence region. "
            "Example: [{'param': 'caster_deg', 'unit': 'deg', ...}]."
        ),
        "output_units": (
            "Edge unit of each non-wheel output in output_amplitude. Example: {'r': 'deg/s', "
            "'a_y': "
            "'m/s^2'}."
        ),
        "branch_messages": "How each continued branch ended. Example: ['closed loop (isola)'].",
        "status": (
            "'ok', or 'partial' when a branch or a probe's cycle was lost, so a cycle may be "
            "missing (see message). Example: 'ok'."
        ),
        "message": (
            "Summary of the branch search. Example: 'branch seeded at 13.8 km/h: closed loop'."
        ),
        "parameters": (
            "All parameter values used, by edge name in edge units. Example: {'caster_deg': 2.5}."
        ),
        "wall_seconds": (
            "s",
            "Wall-clock time of the analysis. Unit: {unit}. Example: 2.3.",
        ),
        "explanation": (
            "The report in plain sentences for engineers (stability of straight running with "
            "and without friction, the cycles, coexistence, trigger). Example: ['Straight "
            "running (kingpin friction included) is stable at every speed from 1 to 120 "
            "km/h: ...']."
        ),
    },
)
document(
    HopfPointReport,
    {
        "speed_kmh": (
            "km/h",
            "Speed of the Hopf point. Unit: {unit}. Example: 7.47.",
        ),
        "frequency_hz": (
            "Hz",
            "Frequency of the critical eigenvalue pair. Unit: {unit}. Example: 1.35.",
        ),
        "friction": "'excluded' (M = 0 in the linearisation) or 'included'. Example: 'excluded'.",
        "direction": (
            "'stability_lost' or 'stability_regained' as speed increases. Example: "
            "'stability_lost'."
        ),
        "first_lyapunov": (
            "1/rad²",
            "First Lyapunov coefficient l1 (unit {unit} over the SI state; < 0 supercritical); "
            "null if not computed. Example: -0.0087.",
        ),
        "kind": "'supercritical', 'subcritical', 'degenerate' or null. Example: 'supercritical'.",
        "converged": "Newton refinement converged (bool). Example: true.",
        "message": "Status of the refinement. Example: 'converged in 3 Newton iterations'.",
        "other_unstable": (
            "Other eigenvalues with positive real part there (count); 0 means straight running "
            "itself changes stability. Example: 0."
        ),
    },
)
document(
    CyclePointReport,
    {
        "speed_kmh": (
            "km/h",
            "Speed of the cycle. Unit: {unit}. Example: 65.0.",
        ),
        "period_s": (
            "s",
            "Period of the cycle. Unit: {unit}. Example: 0.498.",
        ),
        "amplitude_deg": (
            "deg",
            "Wheel -> max |θ| on the cycle. Unit: {unit}. Example: {'theta1': 1.74}.",
        ),
        "floquet_max_abs": (
            "Largest modulus of the non-trivial Floquet multipliers (> 1: unstable). Example: "
            "0.853."
        ),
        "output_amplitude": (
            "Other output -> amplitude on the cycle, unit in output_units. Example: {'r': 3.6}."
        ),
    },
)
document(
    CycleBranchReport,
    {
        "stable": (
            "All non-trivial Floquet multipliers inside the unit circle (bool). Example: true."
        ),
        "points": "Cycles along the run, in branch order. Example: [{'speed_kmh': 65.0, ...}].",
        "branch": "Index of the continued branch this run belongs to (count). Example: 0.",
    },
)
document(
    EquilibriumCurve,
    {
        "friction": "'included' or 'excluded' (M = 0). Example: 'included'.",
        "speeds_kmh": (
            "km/h",
            "Speed grid. Unit: {unit}. Example: [1.0, 2.0].",
        ),
        "max_real_per_s": (
            "1/s",
            "Largest real part of the Jacobian eigenvalues at x = 0. Unit: {unit}. Example: "
            "[-0.5, -0.4].",
        ),
        "stable_kmh": (
            "km/h",
            "Speed intervals [lo, hi] where x = 0 is linearly stable. Unit: {unit}. Example: "
            "[[1.0, 120.0]].",
        ),
    },
)
document(
    SpecialPointReport,
    {
        "kind": "'LPC' (fold of cycles), 'PD' (period doubling) or 'NS' (torus). Example: 'LPC'.",
        "speed_kmh": (
            "km/h",
            "Speed of the bifurcation. Unit: {unit}. Example: 71.87.",
        ),
        "period_s": (
            "s",
            "Period of the cycle there. Unit: {unit}. Example: 0.47.",
        ),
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
        "speed_kmh": (
            "km/h",
            "Speeds along the curve. Unit: {unit}. Example: [11.0, 29.0, 71.9].",
        ),
        "value": "Parameter values along the curve, edge unit. Example: [2.5, 0.74, 2.5].",
        "status": "0 when both ends ended normally, else 1 (count). Example: 0.",
        "message": (
            "How the curve ended, in edge units. Example: 'towards larger caster_deg: reached "
            "speed boundary at caster_deg = 6.616 deg'."
        ),
        "special_points": (
            "Turning points of the curve with respect to the parameter (kind 'tip'), e.g. the "
            "smallest caster with coexisting cycles, with their speed. Example: [{'kind': 'tip', "
            "'value': 0.74, 'speed_kmh': 29.27, 'refined': false, ...}]."
        ),
    },
)
document(
    FoldTipReport,
    {
        "kind": "'tip': the curve turns back in the parameter. Example: 'tip'.",
        "value": "Parameter value at the tip, edge unit of the curve's param. Example: 0.74.",
        "speed_kmh": ("km/h", "Speed of the tip. Unit: {unit}. Example: 29.27."),
        "period_s": ("s", "Period of the cycle there. Unit: {unit}. Example: 0.42."),
        "refined": (
            "Located by Newton on the fold-of-the-fold system (bool); false: estimated from the "
            "computed points (see message). Example: false."
        ),
        "message": (
            "How it was located. Example: 'estimated from the computed curve (parabola through "
            "3 points); not refined by Newton'."
        ),
    },
)
