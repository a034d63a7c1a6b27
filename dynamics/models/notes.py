"""What a design review must know about each built-in model: its spec (document and version),
the modelling assumptions and the known departures from the source papers, condensed from the
specs' "Interpretation decisions" and "Known deviations" sections (the specs themselves live
outside the package). A plug-in model has no entry; a report then says so.

``spec_version`` is the first 12 hex digits of the SHA-256 of the spec text these notes were
taken from; change both together.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ModelNotes", "NOTES", "notes_for"]


@dataclass(frozen=True)
class ModelNotes:
    """spec: the spec document and its source; spec_version: see the module docstring;
    assumptions and departures: one sentence each."""

    spec: str
    spec_version: str
    assumptions: tuple[str, ...]
    departures: tuple[str, ...]


NOTES: dict[str, ModelNotes] = {
    "dual_axle_9dof": ModelNotes(
        spec=(
            "dual_axle_9dof.md: 9-DOF dual-axle steering mechanism with vehicle–road coupling, "
            "from the Research Square preprint DOI 10.21203/rs.3.rs-801053/v1 (2021), eqs. "
            "(6)–(21), Tables 1–2"
        ),
        spec_version="e065aeb019c9",
        assumptions=(
            "Kingpin dry friction is a smoothed Stribeck (tanh) law; its linearisation "
            "over-damps straight running, so Hopf points are reported with friction excluded "
            "(M = 0, the mechanism's intrinsic tendency) and included.",
            "Tyre lateral force: magic formula with the road adhesion μ of each wheel; slip "
            "from a first-order stretched-string relaxation.",
            "'Initial excitation A' means θ1 = θ2 = θ3 = θ4 = A, every other state zero; "
            "results depend strongly on this choice.",
        ),
        departures=(
            "Wheel damping written c_t1/c_t2 in eqs. 6–7 and 9–10 is taken as c_l1/c_l2 "
            "(105), as in eq. 4.",
            "Eq. 12's k_r, c_r are taken as k_t = 21 000 and c_t = 10 (rocker to steering "
            "wheel); k_t1/c_t1, k_t2/c_t2 are the transition rods.",
            "Q3/Q6 of eq. 5 lose a φ factor; the dimensionally consistent form of eqs. 8/11 "
            "(2ρh²) is used; c_n1 = c_n2 = c_n; eq. 9's l1 is l2.",
            "Sign of (Fy1 + Fy2)h in the φ equations as printed in eq. 8 (Q3 disagrees).",
            "The caster angle γ enters in radians.",
            "Magic formula with the standard bracket placement (eq. 18 misplaces one), B* also "
            "inside the inner atan as in eq. 19.",
            "The friction's relative velocity is θ̇i of the same wheel.",
        ),
    ),
    "whole_vehicle_7dof": ModelNotes(
        spec=(
            "whole_vehicle_7dof.md: 7-DOF whole-vehicle shimmy model (front-wheel shimmy "
            "driving lateral, yaw and roll vibration); the spec's own reconstruction from the "
            "narrative of DOI 10.1177/1461348419855464, whose equations were lost"
        ),
        spec_version="88e020f1aeac",
        assumptions=(
            "Small angles except sin/cos of θ in the vertical-load law and the gyro term; "
            "left-right symmetric parameters; one rear slip angle, static rear loads.",
            "All suspension and steering dry friction lumped as one torque at each kingpin; "
            "the steering-wheel rim is held fixed.",
            "The body's vertical and pitch motions are not degrees of freedom; the parameter set "
            "is plausible but does not come from a real vehicle.",
        ),
        departures=(
            "Not three limit cycles: the structure is stable straight running, an unstable "
            "cycle and a large stable cycle (the paper describes small stable, unstable and "
            "large stable cycles).",
            "The paper-like band structure needs a low friction level (M ≈ 1.5 N·m); from "
            "M = 3 N·m up a 0.2° excitation never triggers shimmy.",
            "The amplitude falls with speed only above about 75 km/h.",
            "Small body response (a forced response at the shimmy frequency); kingpin "
            "amplitudes of 7–8° since tyre saturation with a constant trail is the only "
            "limiting mechanism.",
            "Tuned parameters γ, c_k, k_s and M; the single-cycle band is centred near "
            "100 km/h rather than the paper's about 115 km/h.",
            "Constant pneumatic trail, no rear load transfer, no reciprocal roll moment from "
            "caster jacking, small-angle gyro and roll-gravity terms.",
            "The linearisation 'with friction' only says that the regularised law over-damps "
            "straight running.",
        ),
    ),
}


def notes_for(model_name: str) -> ModelNotes | None:
    """The notes of a built-in model, None for a plug-in without any."""
    return NOTES.get(model_name)
