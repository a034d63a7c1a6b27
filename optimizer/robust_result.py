"""The ``robust`` block of a robust recommendation (edge units): the uncertain box, the scaled
distance to the critical manifold, its closest point and normal, the manifold's trace through
it, the brute-force audits of the robust design and of the per-μ design, and the Hopf check.

Built by :func:`optimizer.robust_recommend.recommend_robust`; each field documents itself
(:func:`dynamics.described.described`). JSON through ``Recommendation.to_dict()``.
"""

from __future__ import annotations

from dataclasses import dataclass

from dynamics.described import described

from .audit import AuditResult

__all__ = [
    "BoxParameter",
    "NlpInfo",
    "ClosestCritical",
    "ManifoldNormal",
    "ManifoldTrace",
    "PerMu",
    "NominalAudit",
    "FrictionIncludedCheck",
    "HopfInBox",
    "DesignStep",
    "RobustResult",
]


@dataclass
class BoxParameter:
    """One uncertain parameter of the box (its edge unit)."""

    lo: float = described("Lowest value (edge unit, see unit).", example=40)
    hi: float = described("Highest value (edge unit).", example=65)
    centre: float = described("Centre of the interval (edge unit).", example=52.5)
    half_width: float = described(
        "Half the interval's width (edge unit), the scaling unit.", example=12.5
    )
    unit: str = described("Edge unit of the parameter ('-': dimensionless).", example="N·m")
    source: str = described(
        "Where the interval comes from: mu_range, uncertain or calibration.", example="uncertain"
    )


@dataclass
class NlpInfo:
    """The NLP solve that located the closest critical point."""

    solver: str = described("Solver.", example="ipopt")
    status: str = described("Solver status.", example="Solve_Succeeded")
    iterations: int = described("Iterations (count).", example=14)


@dataclass
class ClosestCritical:
    """The closest point of the critical manifold (where coexistence or shimmy begins)."""

    kind: str = described("Which critical set: a fold-curve tip or an edge fold.", example="tip")
    parameters: dict[str, float] = described(
        "The point's uncertain parameters by label (each in its edge unit, see box).",
        example={"mu": 0.52, "M": 47.1},
    )
    scaled: dict[str, float] = described(
        "The point in box-scaled coordinates ((value − centre)/half_width, dimensionless).",
        example={"mu": -0.9, "M": -1.1},
    )
    speed_kmh: float = described("Speed of the critical cycle.", unit="km/h", example=29.2)
    period_s: float = described("Period of the critical cycle.", unit="s", example=0.61)
    frequency_hz: float | None = described("Its frequency.", unit="Hz", example=1.64)
    critical: bool = described("The point is on the critical manifold (converged).", example=True)
    side_known: bool = described("Which side of it is safe is known.", example=True)
    kkt_angle_deg: float | None = described(
        "Angle between the point's offset and the manifold normal (0 at a true closest point).",
        unit="deg",
        example=0.3,
    )
    nlp: NlpInfo = described("The NLP solve.")
    message: str = described("Notes.", example="")


@dataclass
class ManifoldNormal:
    """The manifold's normal at the closest point."""

    scaled: dict[str, float] = described(
        "Unit normal in box-scaled coordinates (dimensionless).", example={"mu": 0.6, "M": 0.8}
    )
    unscaled: dict[str, float] = described(
        "The normal per edge unit of each parameter, normalised (see units).",
        example={"mu": 0.99, "M": 0.01},
    )
    units: dict[str, str] = described("Unit of each unscaled component.", example={"M": "per N·m"})
    points_to: str = described("What lies in the normal's direction.", example="coexistence")


@dataclass
class ManifoldTrace:
    """The critical curve through the closest point (two uncertain parameters only)."""

    kind: str = described("Critical set traced (as closest_critical.kind).", example="tip")
    scaled: list[list[float]] = described(
        "Points of the curve in box-scaled coordinates (dimensionless), [s1, s2] each.",
        example=[[-1.2, 0.4], [-1.1, 0.5]],
    )
    speed_kmh: list[float] = described(
        "Speed of the critical cycle at each point.", unit="km/h", example=[29.2, 29.4]
    )
    message: str = described("How the trace ended.", example="left the extended box")


@dataclass
class PerMu:
    """Where the nominal (per-μ) design of the comparison audit comes from."""

    mu: list[float] | None = described(
        "Adhesion it was designed for (dimensionless).", example=[0.8]
    )
    status: str | None = described("That recommendation's status.", example="ok")
    source: str = described("optimizer.recommend, or given.", example="optimizer.recommend")


@dataclass(kw_only=True)
class NominalAudit(AuditResult):
    """The same audit of the per-μ design (the recommendation at the top of the adhesion
    range, or the design given), for comparison."""

    per_mu: PerMu = described("Where that design comes from.")


@dataclass
class FrictionIncludedCheck:
    """Straight running's stability with friction at the box's centre and corners."""

    max_real_per_s: float = described("Largest Re λ found.", unit="1/s", example=-0.4)
    unstable_points: list[dict[str, float]] = described(
        "Box points (labels, edge units) where straight running is unstable.", example=[]
    )
    checked: str = described("What was checked.", example="box centre and corners, 40 speeds")
    exists: bool = described(
        "A friction-included Hopf instability exists in the box.", example=False
    )


@dataclass
class HopfInBox:
    """Hopf check of the robust design over the box."""

    friction_included: FrictionIncludedCheck = described("With kingpin friction.")
    friction_excluded: str = described("Where the friction-excluded Hopf points are reported.")


@dataclass
class DesignStep:
    """One design the search evaluated."""

    design: dict[str, float] = described(
        "The design by edge name (edge units).", example={"k_t1": 700000.0}
    )
    distance: float | None = described(
        "Its scaled distance to the critical manifold (dimensionless).", example=1.3
    )


@dataclass
class RobustResult:
    """A robust recommendation: one design for the whole uncertain box, with its distance to
    the critical manifold and brute-force audits of it and of the per-μ design."""

    box: dict[str, BoxParameter] = described("The uncertain box by parameter label.")
    required_distance: float = described(
        "Required scaled distance to the critical manifold (√n for n parameters, dimensionless).",
        example=1.414,
    )
    distance: float | None = described(
        "Achieved scaled distance (dimensionless; negative: the nominal point is unsafe).",
        example=1.52,
    )
    met: bool = described("The required distance is reached.", example=True)
    closest_critical: ClosestCritical | None = described(
        "The closest critical point; null if none."
    )
    normal: ManifoldNormal | None = described("The manifold normal there; null if none.")
    distance_gradient: dict[str, float] | None = described(
        "d distance / d design variable, per edge unit of each variable.",
        example={"caster_deg": 0.4},
    )
    limiting: list[str] = described(
        "Design variables at a bound that limit the distance.", example=[]
    )
    manifold: ManifoldTrace | None = described(
        "The critical curve (two parameters only); else null."
    )
    audit: AuditResult = described("Brute-force audit of the robust design.")
    nominal_audit: NominalAudit = described("The same audit of the per-μ design.")
    hopf: HopfInBox = described("Hopf check over the box.")
    design_path: list[DesignStep] = described("The designs the search evaluated, in order.")
    method: str = described("How the point and the design were found.")
    status: str = described(
        "Outcome: ok, nominal_ok, distance_unreachable, audit_failed or no_critical_point.",
        example="ok",
    )
    message: str = described("In words.", example="distance 1.52 >= 1.41 reached; audit clean")
