"""Continuation of limit-cycle branches in speed and of their folds in a design plane.

Pseudo-arclength continuation (predictor along the tangent, chord/Newton corrector on the
shooting system of :mod:`dynamics.orbits` plus the arclength condition, step-size control) of
z = (W·x0, T, v): it passes folds of cycles. Detected on the way: folds of cycles (LPC, sign change
of dv/ds, refined by Newton on the minimally augmented system), period doubling (PD, a real
multiplier through −1) and Neimark–Sacker (NS, a complex pair through the unit circle), refined by
secant steps along the branch. From the branches: the speed intervals where several attractors
coexist (:func:`coexistence_kmh`), the trigger threshold (the saddle cycle's amplitude,
:func:`trigger_threshold`) and :func:`stability_report`, which finds all branches in a speed
range. Two-parameter fold curves (:func:`continue_fold`, :func:`fold_curves`) continue the LPC in
(speed, design parameter) with the minimally augmented system [shooting; g = 0], where g is the
bordered-system test function of the shooting Jacobian.

Modules: :mod:`.settings` (every tuning number, :class:`ContinuationSettings`), :mod:`.results`
(result types, status strings), :mod:`.special` (the one special-point type, its kinds and
statuses), :mod:`.systems` (cycle and fold systems), :mod:`.pac` (the one pseudo-arclength
engine), :mod:`.events` (LPC/PD/NS detection and refinement, Hopf ends), :mod:`.branches`
(one-parameter runs), :mod:`.report` (all branches, coexistence, threshold, stability report),
:mod:`.folds` (fold curves), :mod:`.tips` (tips of fold curves: the tip and edge-fold systems,
detection during the curve's run, refinement), :mod:`.critical` (normal vectors and manifolds
of critical points). Straight running's linear stability comes from :mod:`dynamics.linear`.

Speeds are m/s inside; names ending ``_kmh`` are km/h.
"""

from __future__ import annotations

from ..linear import EquilibriumStability, equilibrium_stability
from .branches import branch_from_hopf, continue_cycles, cycles_at
from .folds import continue_fold, fold_curves
from .report import coexistence_kmh, find_branches, stability_report, trigger_threshold
from .results import (
    BRANCH_COMPLETE,
    BRANCH_FAILED,
    BRANCH_INCOMPLETE,
    RUN_STATUSES,
    STATUS_CODES,
    Branch,
    BranchPoint,
    FoldCurve,
    StabilityReport,
    ThresholdCurve,
)
from .settings import DEFAULT, ContinuationSettings
from .special import SpecialPoint

__all__ = [
    "BRANCH_COMPLETE",
    "BRANCH_INCOMPLETE",
    "BRANCH_FAILED",
    "RUN_STATUSES",
    "STATUS_CODES",
    "ContinuationSettings",
    "DEFAULT",
    "BranchPoint",
    "SpecialPoint",
    "Branch",
    "EquilibriumStability",
    "ThresholdCurve",
    "StabilityReport",
    "FoldCurve",
    "continue_cycles",
    "branch_from_hopf",
    "cycles_at",
    "equilibrium_stability",
    "find_branches",
    "coexistence_kmh",
    "trigger_threshold",
    "stability_report",
    "continue_fold",
    "fold_curves",
]
