"""The one special-point type: a point of a branch, a fold curve or a critical manifold.

A :class:`SpecialPoint` is tagged with a **kind** and a **status**, as BifurcationKit's
``SpecialPoint`` is. Kinds:

* on a branch of cycles in speed (:mod:`.events`): :data:`FOLD` (fold of cycles, LPC),
  :data:`PERIOD_DOUBLING` (PD), :data:`TORUS` (Neimark–Sacker, NS), :data:`BRANCH_POINT` (BP,
  a real multiplier through +1 without a fold) and :data:`HOPF` (HB, the zero-amplitude end at
  a Hopf point of straight running); the cycle there is ``cycle``;
* on a fold curve in (speed, parameter) (:mod:`.tips`): :data:`TIP`, where the curve turns back
  in the parameter (an extremum, ``extremum`` "min" or "max");
* on the critical manifold of robust design (:mod:`.critical`, ``optimizer.normal_vector``):
  :data:`TIP` and :data:`EDGE` (a fold at an edge of the operating speed range), with their
  normal vector; the closest critical point of a design adds its scaled position and signed
  distance (``s``, ``normal_scaled``, ``distance``, ``nlp_status``, ``kkt_angle_deg``).

Statuses: :data:`REFINED` (located by Newton, or secant steps, on its defining system),
:data:`ESTIMATED` (interpolated between computed points; ``message`` says why) and
:data:`FAILED` (not located; the fields hold the start). Units: SI inside (speed m/s, period s,
parameters SI); the report layer (:mod:`dynamics.analysis`) converts to edge units.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..orbits import PeriodicOrbit
from ..units import KMH

__all__ = [
    "SpecialPoint",
    "FOLD",
    "PERIOD_DOUBLING",
    "TORUS",
    "BRANCH_POINT",
    "HOPF",
    "TIP",
    "EDGE",
    "KINDS",
    "REFINED",
    "ESTIMATED",
    "FAILED",
    "POINT_STATUSES",
]

#: Kind: a fold of cycles (limit point of cycles) on a branch in speed.
FOLD = "LPC"
#: Kind: a period doubling (a real multiplier through −1).
PERIOD_DOUBLING = "PD"
#: Kind: a torus (Neimark–Sacker) bifurcation (a complex pair through the unit circle).
TORUS = "NS"
#: Kind: a real multiplier through +1 without a fold (a possible branch point).
BRANCH_POINT = "BP"
#: Kind: the zero-amplitude end of a branch at a Hopf point of straight running.
HOPF = "HB"
#: Kind: a tip of a fold curve (an extremum in its parameter), a critical point of robust design.
TIP = "tip"
#: Kind: a fold at an edge of the operating speed range, a critical point of robust design.
EDGE = "edge"
#: Every kind of special point.
KINDS = (FOLD, PERIOD_DOUBLING, TORUS, BRANCH_POINT, HOPF, TIP, EDGE)

#: Status: located by Newton (or secant steps) on the point's defining system.
REFINED = "refined"
#: Status: estimated from the computed points (refinement off or failed, see message).
ESTIMATED = "estimated"
#: Status: not located; the fields hold the start point.
FAILED = "failed"
#: Every status of a special point.
POINT_STATUSES = (REFINED, ESTIMATED, FAILED)


def _empty() -> np.ndarray:
    return np.zeros(0)


def _doc(description: str, unit: str | None = None) -> dict:
    """Field metadata: the description and (where it has one) the unit."""
    return {"description": description} | ({} if unit is None else {"unit": unit})


@dataclass
class SpecialPoint:
    """A special point (see the module docstring for kinds and statuses)."""

    kind: str = field(metadata=_doc("One of KINDS: 'LPC', 'PD', 'NS', 'BP', 'HB', 'tip', 'edge'."))
    status: str = field(metadata=_doc("'refined', 'estimated' or 'failed' (POINT_STATUSES)."))
    speed: float = field(metadata=_doc("Speed of the point.", "m/s"))
    period_s: float = field(metadata=_doc("Period of the cycle there.", "s"))
    x0: np.ndarray = field(metadata=_doc("A state of the cycle there, shape (nx,), SI."))
    message: str = field(default="", metadata=_doc("How the point was located, or why not."))
    params: tuple[str, ...] = field(
        default=(), metadata=_doc("Labels of the free parameters α (a group joined by '+').")
    )
    alpha: np.ndarray = field(
        default_factory=_empty, metadata=_doc("Values of the free parameters, shape (k,), SI.")
    )
    amplitude: np.ndarray = field(
        default_factory=_empty, metadata=_doc("Max |y| over the cycle per output, (ny,), SI.")
    )
    cycle: PeriodicOrbit | None = field(
        default=None,
        metadata=_doc("The cycle there with its Floquet multipliers (points on a branch)."),
    )
    index: int = field(
        default=0,
        metadata=_doc(
            "Index of a computed point: the point's position in Branch.points (on a branch), "
            "or the fold-curve point a tip started from."
        ),
    )
    extremum: str = field(default="", metadata=_doc("A tip's extremum in α: 'min' or 'max'."))
    iterations: int = field(
        default=0, metadata=_doc("Iterations of the solver that located it (Newton or IPOPT).")
    )
    residual: float = field(
        default=0.0, metadata=_doc("Residual ∞-norm of the defining system at the point.")
    )
    scale: np.ndarray | None = field(
        default=None, metadata=_doc("State scales (nx,) of the systems, to warm-start from it.")
    )
    y: np.ndarray | None = field(
        default=None, metadata=_doc("The defining system's unknowns at the point.")
    )
    normal: np.ndarray | None = field(
        default=None,
        metadata=_doc(
            "Unit normal (k,) of the critical manifold in α (SI coordinates), towards the side "
            "with coexisting attractors; zeros where the side is unknown."
        ),
    )
    side_known: bool = field(
        default=False, metadata=_doc("The coexistence side of the critical point was told.")
    )
    critical: bool = field(
        default=False,
        metadata=_doc(
            "The point bounds the region with coexistence inside the speed range (always for "
            "a tip; for an edge fold only if its cycles lie outside the range)."
        ),
    )
    s: np.ndarray | None = field(
        default=None, metadata=_doc("Closest point: α in the box's scaled coordinates, (k,).")
    )
    normal_scaled: np.ndarray | None = field(
        default=None, metadata=_doc("Closest point: the unit normal in scaled coordinates.")
    )
    distance: float = field(
        default=0.0,
        metadata=_doc(
            "Closest point: signed scaled distance (positive: the nominal point is on the "
            "safe side)."
        ),
    )
    nlp_status: str = field(default="", metadata=_doc("Closest point: IPOPT's return status."))
    kkt_angle_deg: float = field(
        default=0.0,
        metadata=_doc(
            "Closest point: angle between the normal and the line to the nominal point (0 at "
            "an exact closest point).",
            "deg",
        ),
    )

    @property
    def refined(self) -> bool:
        """Located on its defining system (status "refined")."""
        return self.status == REFINED

    @property
    def speed_kmh(self) -> float:
        return self.speed / KMH

    @property
    def value(self) -> float:
        """The first free parameter's value (SI): a fold curve's parameter at its tip."""
        return float(self.alpha[0])

    @property
    def multipliers(self) -> np.ndarray:
        """Non-trivial Floquet multipliers (nx-1,) of the cycle (empty without one)."""
        return self.cycle.multipliers if self.cycle is not None else np.zeros(0, complex)

    @property
    def floquet_max_abs(self) -> float:
        """Largest non-trivial Floquet multiplier modulus of the cycle (0 without one)."""
        return float(self.cycle.floquet_max_abs) if self.cycle is not None else 0.0
