"""Every tuning number of the continuation in one frozen, documented dataclass.

In the spirit of BifurcationKit's ``ContinuationPar``: the algorithms in this package read their
step sizes, tolerances, iteration caps, stop rules and probe counts from a
:class:`ContinuationSettings`; none is an inline literal there. Change one with
``dataclasses.replace(DEFAULT, ds_max=1.0)`` and pass it as ``settings=``.

Units: "arclength" is the weighted norm of z = (W x0, T, v[, q]) with weights 1/nx per scaled
state, 1/T0² (period), 1/speed_scale² and 1/q_scale²; its speed part is in m/s. Amplitudes are
SI (rad for kingpin angles); fractions and ratios are dimensionless.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, NamedTuple

__all__ = ["ContinuationSettings", "DEFAULT", "ALIASES", "StepLimits", "TINY", "AMPLITUDE_FLOOR"]

#: Division guard (not a tuning number): denominators are floored at this.
TINY = 1e-300
#: Amplitude floor (SI) of relative amplitude comparisons (not a tuning number).
AMPLITUDE_FLOOR = 1e-12


class StepLimits(NamedTuple):
    """Step control of one kind of run: initial, smallest and largest step (arclength), and the
    maximum number of points per direction."""

    ds: float
    ds_min: float
    ds_max: float
    max_points: int


@dataclass(frozen=True)
class ContinuationSettings:
    """Tuning of the pseudo-arclength continuation of cycles and of their folds."""

    # ---- step control: cycle branches in speed
    #: Initial step of a cycle branch (arclength; speed part m/s).
    ds: float = 0.1
    #: Smallest step of a cycle branch before it is declared lost (arclength).
    ds_min: float = 0.001
    #: Largest step of a cycle branch (arclength).
    ds_max: float = 2.0
    #: Maximum number of points of a cycle branch per direction.
    max_points: int = 300
    # ---- step control: fold curves in (speed, parameter)
    #: Initial step of a fold curve (arclength).
    fold_ds: float = 0.3
    #: Smallest step of a fold curve before it is declared lost (arclength).
    fold_ds_min: float = 0.001
    #: Largest step of a fold curve (arclength).
    fold_ds_max: float = 1.5
    #: Maximum number of points of a fold curve per direction.
    fold_max_points: int = 200
    # ---- step-size control and acceptance of a step (shared)
    #: Target predictor error (arclength norm of corrected − predicted point).
    predictor_error: float = 0.02
    #: Largest step growth factor per step (also the factor when the predictor was exact).
    step_factor_max: float = 2.0
    #: Smallest step change factor per accepted step.
    step_factor_min: float = 0.5
    #: Corrector iterations from which the step may not grow beyond slow_step_factor.
    slow_corrector_iterations: int = 8
    #: Largest step factor after a slow corrector.
    slow_step_factor: float = 0.7
    #: Step factor after a rejected step.
    step_cut: float = 0.5
    #: The corrector starts from the Euler predictor plus the parabola through the previous
    #: point, unless that term exceeds this × ds (arclength); 0 turns it off. The step control
    #: still measures the Euler predictor's error, so the step sizes keep their meaning.
    quadratic_predictor_max: float = 0.25
    #: Acceptance tests (tangent angle, secant, size jump) apply to steps > this × ds_min.
    guard_step_factor: float = 4.0
    #: Smallest cosine (arclength inner product) between consecutive unit tangents.
    min_tangent_cos: float = 0.8
    #: Smallest cosine between the secant of a step and the tangent it started from.
    min_secant_cos: float = 0.9
    #: Largest ratio (either way) of the scaled cycle size between consecutive points.
    max_size_ratio: float = 2.0
    # ---- arclength weights
    #: Speed scale of the arclength weights (m/s).
    speed_scale: float = 1.0
    #: Parameter scale of fold curves = (parameter range) / this.
    param_scale_divisions: float = 30.0
    # ---- end rules of cycle branches
    #: A cycle below this fraction of max(branch maximum, reference) amplitude has shrunk.
    shrink: float = 0.02
    #: A branch ends when the period exceeds this multiple of the start period.
    period_factor: float = 10.0
    #: Folds of cycles smaller than this fraction of the branch maximum are not counted for
    #: the closed-loop rule and, near a Hopf point, end the branch (passed through it).
    small_fold_fraction: float = 0.1
    #: A shrinking branch ends at a Hopf point of x = 0 closer than this (m/s).
    hopf_match_speed: float = 1.0
    #: Closed loop: amplitude at the start speed within this fraction of the start amplitude.
    loop_amplitude_rtol: float = 0.02
    #: Closed loop: period at the start speed within this fraction of the start period.
    loop_period_rtol: float = 0.01
    #: Closed loop: folds passed before a return to the start speed can close a branch.
    loop_min_folds: int = 2
    # ---- closed-curve rule of fold curves
    #: Points of a fold curve before it may close.
    curve_close_min_points: int = 5
    #: Closed curve: parameter within this many steps × q_scale of the start value.
    curve_close_param_steps: float = 0.5
    #: Closed curve: speed within this fraction of max(start speed, floor) of the start.
    curve_close_speed_rtol: float = 0.05
    #: Speed floor of the closed-curve test (m/s).
    curve_close_speed_floor: float = 1.0
    #: A fold lies on a computed curve if closer than this (speed m/s, parameter / q_scale).
    curve_match_tol: float = 0.1
    # ---- detection and refinement of special points
    #: Refine special points (LPC by Newton, PD/NS by secant); False: interpolate them.
    refine: bool = True
    #: A multiplier is real if |imag| <= this × max(1, |μ|).
    real_multiplier_tol: float = 1e-9
    #: Newton iterations of the fold (LPC) refinement on the minimally augmented system.
    fold_newton_max_iter: int = 12
    #: Fold refinement: tolerance of the shooting residual (∞-norm, scaled).
    fold_residual_tol: float = 1e-9
    #: Fold refinement: tolerance of the test function g.
    fold_test_tol: float = 1e-8
    #: A refined fold may lie this far outside its bracketing points (m/s).
    fold_bracket_margin: float = 0.5
    #: Step of the directional difference of the shooting Jacobian in the fold system.
    fold_jacobian_step: float = 1e-6
    #: Secant iterations of the PD / NS refinement.
    crossing_max_iter: int = 5
    #: PD / NS refinement stops when |test function| is below this.
    crossing_tol: float = 1e-6
    # ---- telling cycles and intervals apart (results)
    #: cycles_at: two cycles are one if amplitudes agree within rtol × max amplitude + atol.
    same_cycle_rtol: float = 1e-6
    #: cycles_at: absolute amplitude tolerance (SI) of that test.
    same_cycle_atol: float = 1e-9
    #: Coexistence intervals closer than this (km/h) are merged.
    interval_merge_kmh: float = 1e-12
    # ---- corrector (chord with Broyden updates, then Newton)
    #: Residual ∞-norm tolerance of the corrector (scaled shooting residual).
    corrector_tol: float = 1e-8
    #: Tolerance of the arclength / boundary condition, relative to max(1, max |a|).
    constraint_tol: float = 1e-9
    #: Iteration cap of the corrector.
    corrector_max_iter: int = 12
    #: Residual ratio above which a chord step counts as slow (fresh Jacobian).
    chord_slow_ratio: float = 0.7
    #: Residual ratio above which the corrector gives up.
    chord_fail_ratio: float = 2.0
    #: Fresh Jacobians per corrector call before a slow corrector gives up.
    corrector_max_jacobians: int = 3
    #: Iteration cap of the corrector that puts the start on the fold (fold curves).
    fold_start_max_iter: int = 15
    #: Iteration cap of the corrector of the small start cycles near a Hopf point.
    hopf_start_max_iter: int = 20
    # ---- seeding: Hopf starts
    #: Wheel amplitude of the first small cycle started near a Hopf point (rad).
    hopf_amplitude_rad: float = math.radians(0.05)
    #: An eigenvalue is oscillatory if its imaginary part exceeds this (rad/s).
    hopf_min_frequency: float = 1e-6
    #: State scales of a Hopf start are those of a cycle of this wheel amplitude (rad).
    hopf_scale_amplitude_rad: float = math.radians(1.0)
    #: Floor of those state scales, relative to the largest one.
    hopf_scale_floor: float = 0.001
    #: A branch ends at a Hopf point if its "HB" point is closer than this (m/s).
    hopf_branch_match: float = 0.001
    # ---- seeding: probe simulations
    #: Probe speeds across the range.
    n_probe: int = 12
    #: Initial excitations of the probes (rad).
    probe_excitations_rad: tuple[float, ...] = (math.radians(10.0),)
    #: Simulated time of a probe (s).
    t_probe: float = 30.0
    #: Amplitude window of a probe (s; at most half of t_probe).
    probe_window_s: float = 3.0
    #: Probe speeds keep this fraction of the range from either end.
    probe_margin: float = 0.02
    #: A probe below this fraction of the largest probe amplitude has decayed.
    probe_decayed_fraction: float = 0.001
    #: A probe whose last window is below this fraction of the previous one is decaying.
    probe_decaying_ratio: float = 0.5
    #: Recorded time after a probe for the Poincaré seed (s).
    probe_record_s: float = 5.0
    #: A probe whose cycle shooting cannot converge runs on this much longer (s): if it then
    #: decays (last window below probe_decaying_ratio of its first), it was a slow transient
    #: (the ghost of a nearby fold of cycles), not a lost cycle.
    probe_recheck_s: float = 60.0
    #: Newton iteration cap of the shooting from a probe seed.
    probe_shoot_max_iter: int = 15
    #: A probe lies on a known branch if its amplitudes are within this fraction.
    probe_match_rtol: float = 0.05
    #: A shot cycle lies on a known branch if its amplitudes are within this fraction ...
    orbit_match_rtol: float = 0.1
    #: ... and its period within this fraction.
    orbit_match_period_rtol: float = 0.02
    #: Speeds of the straight-running stability grid.
    n_eq: int = 120
    #: Absolute floor of the largest probe amplitude (rad).
    probe_amplitude_floor: float = 1e-9
    # ---- tips of fold curves and edge folds (critical manifolds, :mod:`.tips`)
    #: Step of the directional difference of the fold system's Jacobian in the tip system
    #: (along h's unit null vector in z = (W x0, T, v)).
    tip_jacobian_step: float = 1e-5
    #: Newton iterations of a tip (or edge-fold) refinement.
    tip_newton_max_iter: int = 15
    #: Step halvings of a Newton step of the tip (or edge-fold) refinement that does not
    #: lower the residual.
    tip_newton_backtracks: int = 4
    #: Tip refinement: tolerance of the residual ∞-norm (shooting rows, g and h).
    tip_tol: float = 1e-8
    #: Side test of a critical point: speed offset (fraction of the point's speed, floored at
    #: tip_side_speed_floor m/s) of the two fold points that tell which side has the folds.
    tip_side_speed_fraction: float = 0.02
    #: Floor of that speed offset (m/s).
    tip_side_speed_floor: float = 0.01
    #: Side test of an edge fold: step along the fold's null vector (scaled state units).
    edge_side_step: float = 0.02

    @property
    def branch_steps(self) -> StepLimits:
        """Step control of cycle branches."""
        return StepLimits(self.ds, self.ds_min, self.ds_max, self.max_points)

    @property
    def fold_steps(self) -> StepLimits:
        """Step control of fold curves."""
        return StepLimits(self.fold_ds, self.fold_ds_min, self.fold_ds_max, self.fold_max_points)

    def with_(self, **overrides: Any) -> ContinuationSettings:
        """These settings with the given fields replaced. Also takes the functions' legacy
        keyword names (:data:`ALIASES`); None values are ignored; an unknown name is a
        TypeError."""
        kw = {ALIASES.get(k, k): v for k, v in overrides.items() if v is not None}
        return replace(self, **kw) if kw else self


#: Legacy keyword names of the public functions -> settings fields.
ALIASES = {"excitations_rad": "probe_excitations_rad", "amplitude_rad": "hopf_amplitude_rad"}

#: The default settings.
DEFAULT = ContinuationSettings()
