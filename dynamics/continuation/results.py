"""Result types of the continuation: branch points, special points, branches, reports.

A branch point is a :class:`~dynamics.orbits.PeriodicOrbit` plus the orientation of the branch
there and its kind; the special points of branches and fold curves are
:class:`~.special.SpecialPoint` objects. Results carry a **status string** with a message,
never a bare integer:

* ``"complete"`` (:data:`BRANCH_COMPLETE`): both ends ended normally (speed or parameter
  boundary, closed loop, shrank to an equilibrium or Hopf point, period limit);
* ``"incomplete"`` (:data:`BRANCH_INCOMPLETE`): an end was lost (corrector failure) or hit the
  point limit;
* ``"failed"`` (:data:`BRANCH_FAILED`): the start point could not be computed.

:data:`STATUS_CODES` maps them onto the integers the analysis JSON has always shown.
Speeds are m/s inside; names ending ``_kmh`` are km/h.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..linear import EquilibriumStability
from ..orbits import PeriodicOrbit
from ..units import KMH
from .special import FOLD, SpecialPoint

__all__ = [
    "Branch",
    "BRANCH_COMPLETE",
    "BRANCH_FAILED",
    "BRANCH_INCOMPLETE",
    "BranchPoint",
    "FoldCurve",
    "POINT_INTERPOLATED",
    "RUN_STATUSES",
    "StabilityReport",
    "STATUS_CODES",
    "ThresholdCurve",
]

#: Both ends ended normally: boundary, closed loop, shrank to equilibrium, period limit.
BRANCH_COMPLETE = "complete"
#: An end was lost (corrector failure) or hit the point limit.
BRANCH_INCOMPLETE = "incomplete"
#: The start point could not be computed.
BRANCH_FAILED = "failed"
#: Every status of a branch, fold curve or stability report.
RUN_STATUSES = (BRANCH_COMPLETE, BRANCH_INCOMPLETE, BRANCH_FAILED)
#: The integer codes of those statuses (as the analysis JSON shows them).
STATUS_CODES = {BRANCH_COMPLETE: 0, BRANCH_INCOMPLETE: 1, BRANCH_FAILED: 2}
#: Status of a special point whose refinement failed: interpolated between two branch points.
POINT_INTERPOLATED = "interpolated"


@dataclass
class BranchPoint(PeriodicOrbit):
    """One cycle on a branch: a :class:`~dynamics.orbits.PeriodicOrbit` (speed m/s, period s,
    amplitudes (ny,) SI, multipliers (nx-1,), x0 (nx,), ...) plus dv_ds, the speed component of
    the unit tangent (orientation of the branch), and kind: "" (regular), "LPC", "PD", "NS",
    "BP" (special point inserted in the branch) or "HB" (zero-amplitude end at a Hopf point).
    An interpolated special point has converged False and status "interpolated"."""

    dv_ds: float = 0.0
    kind: str = ""

    @property
    def speed_kmh(self) -> float:
        return self.speed / KMH


@dataclass
class Branch:
    """A branch of cycles in speed, points ordered along the arclength.

    status: "complete" / "incomplete" / "failed" (module docstring); message: both ends' reasons
    ("reached boundary v = … km/h", "closed loop (isola)", "cycle shrank to equilibrium at …",
    "branch lost: corrector failed at v = … km/h", …). scale (nx,): state scales used.
    """

    points: list[BranchPoint]
    special: list[SpecialPoint]
    status: str
    message: str
    end_messages: tuple[str, str] = ("", "")
    scale: np.ndarray = field(default_factory=lambda: np.zeros(0))
    closed: bool = False
    output_names: tuple[str, ...] = ()

    @property
    def speed(self) -> np.ndarray:
        return np.array([p.speed for p in self.points])

    @property
    def speed_kmh(self) -> np.ndarray:
        return self.speed / KMH

    @property
    def period_s(self) -> np.ndarray:
        return np.array([p.period_s for p in self.points])

    @property
    def amplitude(self) -> np.ndarray:
        """(n, ny) max |y| per output (SI)."""
        return np.array([p.amplitude for p in self.points]).reshape(len(self.points), -1)

    @property
    def stable(self) -> np.ndarray:
        return np.array([p.stable for p in self.points], dtype=bool)

    @property
    def floquet_max_abs(self) -> np.ndarray:
        return np.array([p.floquet_max_abs for p in self.points])

    @property
    def folds(self) -> list[SpecialPoint]:
        return [s for s in self.special if s.kind == FOLD]

    def crossings(self, speed: float) -> list[tuple[BranchPoint, BranchPoint, float]]:
        """Consecutive point pairs (a, b) whose speeds bracket ``speed`` (m/s), with the
        fraction f of the way from a to b: speed = a.speed + f (b.speed − a.speed)."""
        out = []
        for a, b in zip(self.points[:-1], self.points[1:]):
            if (a.speed - speed) * (b.speed - speed) > 0 or a.speed == b.speed:
                continue
            out.append((a, b, (speed - a.speed) / (b.speed - a.speed)))
        return out

    def segments(self) -> list[tuple[float, float, bool]]:
        """(v_lo, v_hi, stable) per pair of consecutive points; a special point takes the
        stability of its regular neighbour."""
        out = []
        for a, b in zip(self.points[:-1], self.points[1:]):
            if a.kind and not b.kind:
                st = b.stable
            elif b.kind and not a.kind:
                st = a.stable
            else:
                st = a.stable and b.stable
            out.append((min(a.speed, b.speed), max(a.speed, b.speed), st))
        return out


@dataclass
class ThresholdCurve:
    """Trigger threshold: amplitude of the saddle cycle (one unstable multiplier) vs speed,
    where straight running is stable. segments: list of (speed_kmh (k,), amplitude (k, ny))
    along the branches, sorted by speed."""

    segments: list[tuple[np.ndarray, np.ndarray]]
    output_names: tuple[str, ...] = ()

    def at(self, speed_kmh: float) -> np.ndarray | None:
        """Smallest saddle-cycle amplitude (ny,) at a speed (linear interpolation), or None."""
        best = None
        for v, a in self.segments:
            if len(v) < 2 or not (v[0] <= speed_kmh <= v[-1]):
                continue
            amp = np.array([np.interp(speed_kmh, v, a[:, j]) for j in range(a.shape[1])])
            if best is None or amp.max() < best.max():
                best = amp
        return best


@dataclass
class StabilityReport:
    """Everything about cycles and straight running in [v_min, v_max] (m/s) for one ps."""

    model: str
    v_min: float
    v_max: float
    equilibrium: EquilibriumStability
    branches: list[Branch]
    coexistence_kmh: list[tuple[float, float]]
    threshold: ThresholdCurve
    folds_kmh: list[float]
    special: list[SpecialPoint]
    elapsed_s: float
    status: str
    message: str


@dataclass
class FoldCurve:
    """Fold of cycles continued in (speed, parameter): speed (k,) m/s, value (k,) SI,
    period_s (k,), amplitude (k, ny); status "complete" if both ends ended normally.
    states (k, nx): a point of each fold cycle (on its phase section), scale (nx,): the state
    scales the curve was computed with (both None where not computed); they let a point be
    refined again (:func:`dynamics.continuation.tips.refine_tip`). tips: the curve's turning
    points in the parameter, detected during its run (kind "tip", :mod:`.tips`)."""

    param: str
    speed: np.ndarray
    value: np.ndarray
    period_s: np.ndarray
    amplitude: np.ndarray
    status: str
    message: str
    states: np.ndarray | None = None
    scale: np.ndarray | None = None
    tips: list[SpecialPoint] = field(default_factory=list)

    @property
    def speed_kmh(self) -> np.ndarray:
        return self.speed / KMH
