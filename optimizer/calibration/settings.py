"""Every tuning number of the calibration in one frozen, documented dataclass.

Change one with ``CalibrationSettings().with_(n_starts=5)``. Units: seconds of simulated time
(``*_s``), km/h, degrees; "θ" distances are in the solver's coordinates (ln p for log-space
parameters, so 0.01 is a 1 % change).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from scipy.stats import chi2

__all__ = ["CalibrationSettings", "DEFAULT_SETTINGS", "PROFILE_THRESHOLD"]

#: χ²(0.95, 1): the profile-likelihood threshold of a 95 % interval.
PROFILE_THRESHOLD = float(chi2.ppf(0.95, 1))


@dataclass(frozen=True)
class CalibrationSettings:
    """Tuning of the residuals, the solver and the confidence analysis."""

    # ---- multistart and least squares
    #: Starts: the nominal start plus n_starts − 1 scrambled Sobol points in the θ box.
    n_starts: int = 20
    #: Seed of the Sobol scrambling.
    seed: int = 0
    #: Function evaluations per least-squares run.
    max_nfev: int = 40
    #: ftol, xtol and gtol of scipy.optimize.least_squares.
    ftol: float = 1e-8
    xtol: float = 1e-8
    gtol: float = 1e-10
    #: A start whose χ² is within best_share_rtol · max(1, χ²_best) of the best found it.
    best_share_rtol: float = 1e-3
    #: A run joins a known optimum (and stops) when its χ² is within best_share_rtol of it
    #: and its Gauss–Newton distance (θ − θ*)ᵀJᵀJ(θ − θ*) is below this.
    join_distance: float = 1e-3
    # ---- residuals
    #: Standardised residual of a row the model cannot produce (no cycle, no fold in range).
    penalty: float = 30.0
    #: Protocol simulation of the excitation: minimum, extension and maximum time (s).
    settle_min_s: float = 30.0
    settle_extend_s: float = 15.0
    settle_max_s: float = 120.0
    #: Recorded time after the protocol run for the Poincaré seed (s).
    record_s: float = 3.0
    #: Below this amplitude (deg) the excitation has decayed to straight running.
    decayed_deg: float = 1e-3
    #: A cycle is the one the excitation reaches if its amplitude is within this fraction of
    #: the protocol run's settled amplitude.
    match_rtol: float = 0.2
    #: Warm start without a new protocol run when the θ distance (∞-norm) to an evaluation
    #: that was checked by simulation is below this.
    trust_radius: float = 0.03
    #: Shooting tolerance (scaled residual ∞-norm) and Newton iterations.
    shoot_tol: float = 1e-8
    shoot_max_iter: int = 20
    #: Warm entries kept per case.
    cache_size: int = 48
    #: Fold tracking: largest jump of a tracked fold (km/h) before the branch search reruns.
    fold_max_shift_kmh: float = 15.0
    #: Branch search of fold rows: speed range around the data, [lo·f_lo, hi·f_hi] km/h.
    fold_search_lo_factor: float = 0.5
    fold_search_hi_factor: float = 1.5
    # ---- protocol-level rows (piecewise constant: derivative-free path)
    #: Speed grid step (km/h) of the protocol sweeps of protocol rows.
    protocol_speed_step_kmh: float = 1.0
    #: Caster grid step (deg) of the protocol scans of caster_edge_deg rows.
    protocol_caster_step_deg: float = 0.05
    #: Derivative-free path: Brent tolerance (θ) in one parameter; Nelder–Mead evaluations.
    dfo_xatol: float = 2e-3
    dfo_max_evaluations: int = 60
    #: Solver of data with protocol rows: "derivative_free" (the path above on every row) or
    #: "two_stage" (:mod:`.staged`: least squares on the smooth equivalents of the outer edges
    #: and max swings, then every row evaluated by the protocol at that point).
    protocol_method: str = "derivative_free"
    #: Two-stage polish (:func:`.staged.polish_along_profile`): protocol evaluations of the
    #: full χ² along the stage-1 profile of ``polish_parameter`` (None: the first fitted; 0
    #: evaluations: no polish), of which ``polish_scan`` spread over its box.
    polish_evaluations: int = 0
    polish_parameter: str | None = None
    polish_scan: int = 6
    #: Two-stage: also evaluate every row at the start values (the side-by-side table).
    evaluate_start: bool = True
    #: Branch-peak rows (:mod:`.rows.swing`): speed step (km/h) of the three-point peak search
    #: and the largest number of moves of its centre.
    swing_step_kmh: float = 1.0
    swing_max_moves: int = 8
    # ---- confidence intervals
    #: Compute profile likelihoods.
    profiles: bool = True
    #: Profile threshold (χ²(0.95, 1)).
    profile_threshold: float = PROFILE_THRESHOLD
    #: Profile: the crossing is accepted when |Δχ² − threshold| is below this.
    profile_tol: float = 0.05
    #: Profile: largest number of evaluations per side.
    profile_max_points: int = 14
    #: Profile: first step (θ units) when the Wald error is not finite, and the largest step.
    profile_first_step: float = 0.05
    profile_max_step: float = 0.7
    #: Relative eigenvalue of JᵀJ below which a direction counts as flat (Wald undefined).
    flat_eigenvalue: float = 1e-10
    # ---- plots
    #: Model curves: speeds per curve.
    curve_points: int = 30

    def with_(self, **overrides: Any) -> CalibrationSettings:
        """These settings with the given fields replaced (None values ignored)."""
        kw = {k: v for k, v in overrides.items() if v is not None}
        return replace(self, **kw) if kw else self


DEFAULT_SETTINGS = CalibrationSettings()
