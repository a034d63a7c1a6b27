"""The published schema of a robust recommendation's ``robust`` block (edge units; built by
:func:`optimizer.robust_recommend.recommend_robust` as plain JSON): the uncertain box, the
distance to the critical manifold, its closest point and normal, the manifold's trace, both
audits and the Hopf check, each field described with its unit. :func:`field_docs.publish`
puts it on ``Recommendation.robust`` in the OpenAPI document; a test validates a real result
against it."""

from __future__ import annotations

from pydantic import BaseModel, Field

from ..schemas import DEG_UNIT, KMH_UNIT, OUT, unit_extra

__all__ = ["RobustResult", "AuditOut", "NominalAuditOut"]


def _f(desc: str, unit: str | None = None, **kw):
    return Field(description=desc, json_schema_extra=unit_extra(unit) if unit else None, **kw)


class BoxParameter(BaseModel):
    """One uncertain parameter of the box (its edge unit)."""

    model_config = OUT
    lo: float = _f("Lowest value (edge unit, see unit). Example: 40.")
    hi: float = _f("Highest value (edge unit). Example: 65.")
    centre: float = _f("Centre of the interval (edge unit). Example: 52.5.")
    half_width: float = _f(
        "Half the interval's width (edge unit), the scaling unit. Example: 12.5."
    )
    unit: str = _f("Edge unit of the parameter ('-': dimensionless). Example: 'N·m'.")
    source: str = _f("Where the interval comes from: mu_range, uncertain or calibration.")


class NlpInfo(BaseModel):
    """The NLP solve that located the closest critical point."""

    model_config = OUT
    solver: str = _f("Solver. Example: 'ipopt'.")
    status: str = _f("Solver status. Example: 'Solve_Succeeded'.")
    iterations: int = _f("Iterations (count). Example: 14.")


class ClosestCritical(BaseModel):
    """The closest point of the critical manifold (where coexistence or shimmy begins)."""

    model_config = OUT
    kind: str = _f("Which critical set: a fold-curve tip or an edge fold. Example: 'tip'.")
    parameters: dict[str, float] = _f(
        "The point's uncertain parameters by label (each in its edge unit, see box). "
        "Example: {'mu': 0.52, 'M': 47.1}."
    )
    scaled: dict[str, float] = _f(
        "The point in box-scaled coordinates ((value − centre)/half_width, dimensionless). "
        "Example: {'mu': -0.9, 'M': -1.1}."
    )
    speed_kmh: float = _f("Speed of the critical cycle. Unit: km/h. Example: 29.2.", KMH_UNIT)
    period_s: float = _f("Period of the critical cycle. Unit: s. Example: 0.61.", "s")
    frequency_hz: float | None = _f("Its frequency. Unit: Hz. Example: 1.64.", "Hz")
    critical: bool = _f("The point is on the critical manifold (converged). Example: true.")
    side_known: bool = _f("Which side of it is safe is known. Example: true.")
    kkt_angle_deg: float | None = _f(
        "Angle between the point's offset and the manifold normal (0 at a true closest "
        "point). Unit: deg. Example: 0.3.",
        DEG_UNIT,
    )
    nlp: NlpInfo = _f("The NLP solve.")
    message: str = _f("Notes. Example: ''.")


class NormalOut(BaseModel):
    """The manifold's normal at the closest point."""

    model_config = OUT
    scaled: dict[str, float] = _f(
        "Unit normal in box-scaled coordinates (dimensionless). Example: {'mu': 0.6, 'M': 0.8}."
    )
    unscaled: dict[str, float] = _f(
        "The normal per edge unit of each parameter, normalised (see units). "
        "Example: {'mu': 0.99, 'M': 0.01}."
    )
    units: dict[str, str] = _f("Unit of each unscaled component. Example: {'M': 'per N·m'}.")
    points_to: str = _f("What lies in the normal's direction. Example: 'coexistence'.")


class ManifoldTrace(BaseModel):
    """The critical curve through the closest point (two uncertain parameters only)."""

    model_config = OUT
    kind: str = _f("Critical set traced (as closest_critical.kind). Example: 'tip'.")
    scaled: list[list[float]] = _f(
        "Points of the curve in box-scaled coordinates (dimensionless), [s1, s2] each. "
        "Example: [[-1.2, 0.4], [-1.1, 0.5]]."
    )
    speed_kmh: list[float] = _f(
        "Speed of the critical cycle at each point. Unit: km/h. Example: [29.2, 29.4].", KMH_UNIT
    )
    message: str = _f("How the trace ended. Example: 'left the extended box'.")


class AuditOut(BaseModel):
    """Brute-force audit of one design over box × speeds (edge units)."""

    model_config = OUT
    design: dict[str, float] = _f(
        "The design audited by edge name (each in its edge unit). Example: {'caster_deg': 1.2}."
    )
    samples: int = _f("Sobol samples over box × speeds (count). Example: 2048.")
    corner_points: int = _f("Box corners × corner speeds (count). Example: 80.")
    cases: int = _f("Simulations: points × excitations (count). Example: 4256.")
    excitations_deg: list[float] = _f(
        "Initial excitations of each point. Unit: deg. Example: [2, 10].", DEG_UNIT
    )
    amplitude_limit_deg: float = _f("Shimmy limit. Unit: deg. Example: 1.", DEG_UNIT)
    shimmy: int = _f("Points where an excitation ends above the limit (count). Example: 0.")
    coexistence: int = _f("Points where the excitations end on different attractors (count).")
    worst_amplitude_deg: float | None = _f(
        "Largest settled amplitude found. Unit: deg. Example: 0.", DEG_UNIT
    )
    worst_at: dict[str, float] = _f(
        "Where: uncertain labels (edge units) and speed_kmh. Example: {'mu': 0.8, 'speed_kmh': 40}."
    )
    failed: int = _f("Cases the simulator could not finish (count). Example: 0.")
    unconverged: int = _f("Cases that did not settle (count). Example: 0.")
    seed: int = _f("Sobol seed. Example: 0.")
    runner: str = _f("Chunk runner that ran the cases. Example: 'ProcessPoolRunner'.")
    wall_seconds: float = _f("Wall time. Unit: s. Example: 95.", "s")
    flagged_scaled: list[list[float | bool]] = _f(
        "Up to 400 (MAX_FLAGGED) flagged points [s_1..s_n (box-scaled), speed_kmh, shimmy, "
        "coexistence] (the last two true/false). Example: [[0.98, -0.96, 29.7, true, true]]."
    )


class PerMu(BaseModel):
    """Where the nominal (per-μ) design of the comparison audit comes from."""

    model_config = OUT
    mu: list[float] | None = _f("Adhesion it was designed for (dimensionless). Example: [0.8].")
    status: str | None = _f("That recommendation's status. Example: 'ok'.")
    source: str = _f("optimizer.recommend, or given. Example: 'optimizer.recommend'.")


class NominalAuditOut(AuditOut):
    """The same audit of today's per-μ design, for comparison."""

    per_mu: PerMu = _f("Where that design comes from.")


class FrictionIncludedCheck(BaseModel):
    """Straight running's stability with friction at the box's centre and corners."""

    model_config = OUT
    max_real_per_s: float = _f("Largest Re λ found. Unit: 1/s. Example: -0.4.", "1/s")
    unstable_points: list[dict[str, float]] = _f(
        "Box points (labels, edge units) where straight running is unstable. Example: []."
    )
    checked: str = _f("What was checked. Example: 'box centre and corners, 40 speeds'.")
    exists: bool = _f("A friction-included Hopf instability exists in the box. Example: false.")


class HopfInBox(BaseModel):
    """Hopf check of the robust design over the box."""

    model_config = OUT
    friction_included: FrictionIncludedCheck = _f("With kingpin friction.")
    friction_excluded: str = _f("Where the friction-excluded Hopf points are reported.")


class DesignStep(BaseModel):
    """One design the search evaluated."""

    model_config = OUT
    design: dict[str, float] = _f("The design by edge name (edge units). Example: {'k_t1': 7e5}.")
    distance: float | None = _f(
        "Its scaled distance to the critical manifold (dimensionless). Example: 1.3."
    )


class RobustResult(BaseModel):
    """A robust recommendation: one design for the whole uncertain box, with its distance to
    the critical manifold and brute-force audits of it and of today's per-μ design."""

    model_config = OUT
    box: dict[str, BoxParameter] = _f("The uncertain box by parameter label.")
    required_distance: float = _f(
        "Required scaled distance to the critical manifold (√n for n parameters, "
        "dimensionless). Example: 1.414."
    )
    distance: float | None = _f(
        "Achieved scaled distance (dimensionless; negative: the nominal point is unsafe). "
        "Example: 1.52."
    )
    met: bool = _f("The required distance is reached. Example: true.")
    closest_critical: ClosestCritical | None = _f("The closest critical point; null if none.")
    normal: NormalOut | None = _f("The manifold normal there; null if none.")
    distance_gradient: dict[str, float] | None = _f(
        "d distance / d design variable, per edge unit of each variable. "
        "Example: {'caster_deg': 0.4}."
    )
    limiting: list[str] = _f("Design variables at a bound that limit the distance. Example: [].")
    manifold: ManifoldTrace | None = _f("The critical curve (two parameters only); else null.")
    audit: AuditOut = _f("Brute-force audit of the robust design.")
    nominal_audit: NominalAuditOut = _f("The same audit of today's per-μ design.")
    hopf: HopfInBox = _f("Hopf check over the box.")
    design_path: list[DesignStep] = _f("The designs the search evaluated, in order.")
    method: str = _f("How the point and the design were found.")
    status: str = _f(
        "Outcome: ok, nominal_ok, distance_unreachable, audit_failed or no_critical_point. "
        "Example: 'ok'."
    )
    message: str = _f("In words. Example: 'distance 1.52 >= 1.41 reached; audit clean'.")
