"""The re-verified report of one design (a fresh full-model sweep, its Hopf points, margin and
stability report) and the JSON conversion the result dataclasses share.

Plain stdlib dataclasses with type hints, edge units (degrees in names ending ``_deg``, km/h in
names ending ``_kmh``, stiffness in N/m, margins in 1/s). ``to_dict()`` gives JSON-ready data:
no NaN or infinity anywhere (None where there is no number).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from dynamics.analysis import AnalysisReport
from dynamics.described import described

__all__ = [
    "clean",
    "JsonResult",
    "HopfInfo",
    "MarginInfo",
    "SweepGrid",
    "AmplitudeCurves",
    "ThresholdSummary",
    "StabilitySummary",
    "DesignReport",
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


class JsonResult:
    """Base of the result dataclasses: ``to_dict()`` is the JSON-ready data."""

    def to_dict(self) -> dict:
        return clean(asdict(self))


@dataclass
class HopfInfo(JsonResult):
    """A friction-excluded Hopf point of straight running and its design sensitivities.

    dspeed_kmh: d(speed_kmh)/d(design variable) per edge unit (per deg for ``caster_deg``, per
    N/m for a stiffness), from the implicit-function theorem; None where not computable.
    """

    speed_kmh: float = described("Speed of the Hopf point.", unit="km/h", example=11.63)
    frequency_hz: float = described("Frequency of the critical mode.", unit="Hz", example=1.4)
    direction: str = described(
        "'stability_lost' or 'stability_regained' as speed increases.", example="stability_lost"
    )
    kind: str | None = described(
        "'supercritical', 'subcritical', 'degenerate' or null.", example="supercritical"
    )
    first_lyapunov: float | None = described(
        "First Lyapunov coefficient l1, over the SI state vector (< 0: supercritical); null if "
        "not computed.",
        unit="1/rad²",
        example=-0.0326,
    )
    dspeed_kmh: dict[str, float | None] = described(
        "Edge name -> d(Hopf speed in km/h)/d(variable) per edge unit of the variable (km/h per "
        "deg, km/h per N/m); null where not computable.",
        example={"caster_deg": -2.45},
        default_factory=dict,
    )


@dataclass
class MarginInfo(JsonResult):
    """Friction-excluded Hopf margin of one design: −max Re λ of the shimmy modes over
    speeds_kmh = [lo, hi] (1/s); worst speed and frequency; ``met``: achieved >= required.
    unstable_kmh: speed intervals [lo, hi] (km/h) of that range where straight running is
    unstable with friction excluded (max Re λ > 0): there the design relies on kingpin friction.
    """

    achieved: float = described(
        "Hopf margin −max Re λ of the friction-excluded shimmy modes over speeds_kmh; negative: "
        "straight running unstable without friction somewhere.",
        unit="1/s",
        example=0.05,
    )
    required: float = described("Required margin ε.", unit="1/s", example=0.05)
    met: bool = described("achieved >= required (bool).", example=True)
    worst_speed_kmh: float = described("Speed of the least damped mode.", unit="km/h", example=39)
    worst_frequency_hz: float = described(
        "Frequency of the least damped mode.", unit="Hz", example=1.86
    )
    speeds_kmh: list[float] = described("Speeds [lo, hi] covered.", unit="km/h", example=[1, 105])
    unstable_kmh: list[list[float]] = described(
        "Speed intervals [lo, hi] where straight running is unstable with friction excluded "
        "(there the design relies on kingpin friction).",
        unit="km/h",
        example=[[10.1, 95.9]],
        default_factory=list,
    )


@dataclass
class SweepGrid(JsonResult):
    """The sweep that verified a design: speed grid [lo, hi, step] (km/h), excitations (deg),
    number of cases and the fidelity's name."""

    speeds_kmh: list[float] = described(
        "Speed grid [lo, hi, step].", unit="km/h", example=[5, 100, 0.5]
    )
    excitations_deg: list[float] = described("Initial excitations.", unit="deg", example=[2, 10])
    cases: int = described("Cases simulated (count).", example=382)
    fidelity: str = described("Name of the simulation fidelity.", example="verify")


@dataclass
class AmplitudeCurves(JsonResult):
    """Steady amplitude vs speed of the verification sweep: speeds (km/h), excitations (deg),
    axle -> [speed index][excitation index] max amplitude of the axle's wheels (deg; None where
    the case failed)."""

    speeds_kmh: list[float] = described("The speed grid.", unit="km/h", example=[5.0, 5.5, 6.0])
    excitations_deg: list[float] = described("Initial excitations.", unit="deg", example=[2, 10])
    axles: dict[str, list[list[float | None]]] = described(
        "Axle -> [speed index][excitation index] steady amplitude (max over its wheels), null "
        "where the case failed.",
        unit="deg",
        example={"axle1": [[0.0, 3.1]]},
    )


@dataclass
class ThresholdSummary(JsonResult):
    """Smallest trigger amplitude (deg, max over the wheels) of the unstable cycle, the speed
    (km/h) where it is smallest and the speed span [lo, hi] (km/h) of the threshold curve."""

    min_deg: float = described(
        "Smallest trigger amplitude (max over the wheels).", unit="deg", example=0.93
    )
    at_speed_kmh: float = described("Speed where it is smallest.", unit="km/h", example=36.4)
    speeds_kmh: list[float] = described(
        "Speed span [lo, hi] of the threshold curve.", unit="km/h", example=[14.5, 54.2]
    )


@dataclass
class StabilitySummary(JsonResult):
    """The stability report of one design (folds of cycles) summarised.

    status: "ok", "partial" (a branch or a probe was lost: the report may miss a cycle; see
    message) or "failed"; ok: status == "ok". coexistence_kmh: [[lo, hi]] km/h with more than
    one attractor (None when failed); folds_kmh: folds of cycles (km/h); threshold: see
    :class:`ThresholdSummary`; elapsed_s: its wall time (s); source: the function that made it;
    report: the full stability report (branches, Hopf points, fold curves) for the plots.
    """

    ok: bool = described("status == 'ok' (bool).", example=True)
    message: str = described(
        "What the branch search found, with units.",
        example="branch seeded at 24.2 km/h: closed loop (isola)",
    )
    coexistence_kmh: list[list[float]] | None = described(
        "Speed intervals [lo, hi] with more than one attractor; null when failed.",
        unit="km/h",
        example=[[14.5, 54.2]],
    )
    folds_kmh: list[float] = described("Folds of cycles.", unit="km/h", example=[14.51, 54.22])
    threshold: ThresholdSummary | None = described(
        "The trigger threshold summarised; null when there is no unstable cycle.",
        example={"min_deg": 2.48, "at_speed_kmh": 34.7, "speeds_kmh": [14.5, 54.2]},
    )
    elapsed_s: float | None = described("Wall time of the report.", unit="s", example=2.1)
    source: str | None = described(
        "Function that made it.", example="dynamics.analysis.run_analysis"
    )
    status: str = described(
        "'ok', 'partial' (a branch or probe was lost: a cycle may be missing, see message) or "
        "'failed'.",
        example="ok",
        default="ok",
    )
    report: AnalysisReport | None = described(
        "The full stability report of the design (branches, Hopf points, fold curves for the "
        "nominal design); null when failed.",
        default=None,
    )


@dataclass
class DesignReport(JsonResult):
    """Re-verified metrics of one design (a fresh full-model sweep, never a surrogate value).

    design: edge names and units. max_swing_deg per axle and max_amplitude_deg overall;
    protocol_coexistence_kmh per axle and its total length; over_limit_length_kmh: speeds with
    amplitude above the limit. sweep: speed grid [lo, hi, step] (km/h), excitations (deg), cases.
    hopf_points: friction-excluded Hopf points (with sensitivities); hopf_points_friction_included
    likewise with the friction law linearised. margin: see :class:`MarginInfo`.
    fold_coexistence_kmh / trigger_threshold_deg / stability_report: from the stability report
    (folds of cycles) when it ran, else None. goals: each goal met or not.
    """

    design: dict[str, float] = described(
        "Design values by edge name, each in its parameter's edge unit (caster_deg in deg, "
        "stiffnesses in N/m; see GET /v1/models): the design this report is about.",
        example={"k_t1": 560000},
    )
    max_swing_deg: dict[str, float] = described(
        "Axle -> largest steady kingpin amplitude of its wheels over the verification sweep.",
        unit="deg",
        example={"axle1": 3.2, "axle2": 9.1},
    )
    max_amplitude_deg: float = described(
        "Largest steady kingpin amplitude over all wheels.", unit="deg", example=9.1
    )
    protocol_coexistence_kmh: dict[str, list[list[float]]] = described(
        "Axle -> speed intervals [lo, hi] where the two excitations end on different attractors.",
        unit="km/h",
        example={"axle1": [[14.5, 54.0]], "axle2": []},
    )
    coexistence_length_kmh: float = described(
        "Total length of the protocol-coexistence intervals inside the operating range.",
        unit="km/h",
        example=39.5,
    )
    over_limit_length_kmh: float = described(
        "Length of the speeds where the amplitude exceeds the limit.", unit="km/h", example=0
    )
    failed_cases: list[str] = described(
        "Cases of the sweep without an amplitude, with the reason.", example=[]
    )
    unconverged_cases: int = described(
        "Cases that did not converge within the time cap (count).", example=0
    )
    sweep: SweepGrid = described(
        "The verification sweep: grid, excitations, cases, fidelity.",
        example={
            "speeds_kmh": [5, 100, 0.5],
            "excitations_deg": [2, 10],
            "cases": 382,
            "fidelity": "verify",
        },
    )
    hopf_points: list[HopfInfo] = described(
        "Friction-excluded Hopf points of straight running, with sensitivities."
    )
    hopf_points_friction_included: list[HopfInfo] = described(
        "Hopf points of straight running with the friction law linearised as is.", example=[]
    )
    margin: MarginInfo = described("The friction-excluded Hopf margin of this design.")
    fold_coexistence_kmh: list[list[float]] | None = described(
        "Speed intervals [lo, hi] with more than one attractor from the stability report (folds "
        "of cycles); null when it did not run.",
        unit="km/h",
        example=[[14.5, 54.2]],
    )
    trigger_threshold_deg: ThresholdSummary | None = described(
        "Smallest disturbance that triggers shimmy (the unstable cycle), from the stability "
        "report; null when there is none.",
        example={"min_deg": 2.48, "at_speed_kmh": 34.7, "speeds_kmh": [14.5, 54.2]},
    )
    stability_report: StabilitySummary | None = described(
        "The stability report of this design summarised (status 'ok', 'partial' or 'failed'); "
        "null when it did not run."
    )
    goals: dict[str, bool] = described(
        "Goal -> met (bool) for this design.", example={"no_coexistence": True}
    )
    distance: float = described("Weighted relative change from nominal (dimensionless).", example=0)
    amplitude_curves: AmplitudeCurves | None = described(
        "Steady amplitude vs speed per axle and excitation from the verification sweep (the "
        "design review's amplitude curves).",
        example={
            "speeds_kmh": [5.0, 5.5],
            "excitations_deg": [2, 10],
            "axles": {"axle1": [[0.0, 0.0], [0.0, 3.1]]},
        },
        default=None,
    )
