"""Confidence of a fit: Wald intervals, profile likelihoods, correlation, goodness of fit.

**χ² scaling (stated once, used everywhere).** Each row carries its σ, so the residuals are
standardised and the covariance is the unscaled Gauss–Newton one, C = (JᵀJ)⁻¹ in θ; s² = χ²/dof
is reported beside it as the check of the σ (s² ≫ 1: the σ are too small or the model cannot
follow the data) and is *not* folded into the intervals. Wald 95 %: θ̂ ± 1.96 √C_kk, mapped back
to parameter units (exp for log-space parameters, so the interval is asymmetric there). A
direction of JᵀJ with eigenvalue below ``flat_eigenvalue`` × the largest is flat: parameters with
weight in it get no Wald interval.

**Profiles.** For each parameter θ_k is fixed on a sequence of points stepping away from θ̂_k,
the others re-fitted (warm-started from the previous point), until χ² − χ²_min crosses the
threshold χ²(0.95, 1) = 3.841 (then refined by a secant on √Δχ², within ``profile_tol``), or the
bound is reached. A side that reaches its bound below the threshold is *flat*: no interval end
is reported on it and the parameter is not identifiable from these data, that side named.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.stats import chi2 as chi2_dist

from .residuals import Problem
from .settings import CalibrationSettings
from .solver import refit_fixed

__all__ = ["Wald", "wald", "Profile", "profile", "goodness_of_fit", "Z95"]

#: Normal quantile of a two-sided 95 % interval.
Z95 = 1.959963984540054


@dataclass
class Wald:
    """Gauss–Newton covariance in θ (k, k), standard errors se (k,) (inf where flat), the
    correlation matrix (k, k) (nan where undefined) and the flat directions' count."""

    cov: np.ndarray
    se: np.ndarray
    corr: np.ndarray
    n_flat: int


def wald(J: np.ndarray, settings: CalibrationSettings) -> Wald:
    """Covariance (JᵀJ)⁻¹ (unscaled, module docstring) from the standardised Jacobian J (n, k)."""
    k = J.shape[1]
    H = J.T @ J
    lam, V = np.linalg.eigh(H)
    top = float(np.max(lam)) if lam.size else 0.0
    flat = lam <= settings.flat_eigenvalue * max(top, 1e-300)
    inv = np.where(flat, 0.0, 1.0 / np.where(flat, 1.0, lam))
    cov = (V * inv) @ V.T
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    touched = np.any(np.abs(V[:, flat]) > 1e-6, axis=1) if flat.any() else np.zeros(k, bool)
    se = np.where(touched, np.inf, se)
    corr = np.full((k, k), np.nan)
    for i in range(k):
        for j in range(k):
            if np.isfinite(se[i]) and np.isfinite(se[j]) and se[i] > 0 and se[j] > 0:
                corr[i, j] = cov[i, j] / (se[i] * se[j])
    return Wald(cov, se, corr, int(flat.sum()))


@dataclass
class Profile:
    """Profile likelihood of one parameter: θ points (m,), Δχ² (m,) sorted by θ; the 95 %
    crossings in θ (None on a flat side); flat_side None, "lower", "upper" or "both"; notes."""

    k: int
    theta: np.ndarray
    delta_chi2: np.ndarray
    lo: float | None
    hi: float | None
    flat_side: str | None
    notes: list[str] = field(default_factory=list)

    @property
    def identifiable(self) -> bool:
        return self.lo is not None and self.hi is not None


def _side(
    problem: Problem,
    k: int,
    theta_hat: np.ndarray,
    chi2_min: float,
    se: float,
    sign: int,
    s: CalibrationSettings,
) -> tuple[list[tuple[float, float]], float | None, list[str]]:
    """One side of a profile: points (θ_k, Δχ²) and the crossing θ_k (None: flat)."""
    sp = problem.space
    thr = s.profile_threshold
    t0 = float(theta_hat[k])
    bound = float(sp.scaled_hi[k] if sign > 0 else sp.scaled_lo[k])
    room = abs(bound - t0)
    notes: list[str] = []
    pts: list[tuple[float, float]] = []
    if room <= 1e-12 * max(1.0, abs(t0)):
        return pts, None, notes
    step = Z95 * se if math.isfinite(se) and se > 0 else s.profile_first_step
    step = float(min(max(step, 1e-4), s.profile_max_step, room))
    warm = theta_hat.copy()
    a, da = 0.0, 0.0  # bracket: below threshold at distance a
    for _ in range(s.profile_max_points):
        d = min(step, room)
        th, c2 = refit_fixed(problem, k, t0 + sign * d, warm, s)
        delta = c2 - chi2_min
        pts.append((t0 + sign * d, delta))
        if delta < -s.best_share_rtol * max(1.0, chi2_min):
            notes.append(f"profile found a lower χ² ({c2:.6g} < {chi2_min:.6g})")
        if delta >= thr:
            return (
                pts,
                _refine(problem, k, t0, sign, (a, da), (d, delta), th, chi2_min, s, pts),
                notes,
            )
        warm, a, da = th, d, delta
        if d >= room:
            return pts, None, notes
        grow = math.sqrt(thr / delta) * 1.1 if delta > 1e-9 else 3.0
        step = float(min(max(d * min(max(grow, 1.2), 3.0), d + 1e-4), d + s.profile_max_step))
    notes.append(f"profile point limit reached below the threshold ({s.profile_max_points})")
    return pts, None, notes


def _refine(problem, k, t0, sign, lo_pt, hi_pt, warm, chi2_min, s, pts) -> float:
    """Secant (Illinois) on √Δχ² − √threshold between the bracketing distances."""
    thr = math.sqrt(s.profile_threshold)
    (a, fa), (b, fb) = lo_pt, hi_pt
    ga, gb = math.sqrt(max(fa, 0.0)) - thr, math.sqrt(max(fb, 0.0)) - thr
    side = 0
    for _ in range(6):
        if abs(fb - s.profile_threshold) < s.profile_tol:
            return t0 + sign * b
        c = b - gb * (b - a) / (gb - ga) if gb != ga else 0.5 * (a + b)
        if not (min(a, b) < c < max(a, b)):
            c = 0.5 * (a + b)
        th, c2 = refit_fixed(problem, k, t0 + sign * c, warm, s)
        fc = c2 - chi2_min
        pts.append((t0 + sign * c, fc))
        gc = math.sqrt(max(fc, 0.0)) - thr
        if abs(fc - s.profile_threshold) < s.profile_tol:
            return t0 + sign * c
        if gc > 0:
            b, fb, gb = c, fc, gc
            if side == 1:
                ga *= 0.5
            side = 1
        else:
            a, fa, ga = c, fc, gc
            if side == -1:
                gb *= 0.5
            side = -1
        warm = th
    return t0 + sign * (b if abs(fb - s.profile_threshold) < abs(fa - s.profile_threshold) else a)


def profile(
    problem: Problem,
    k: int,
    theta_hat: np.ndarray,
    chi2_min: float,
    se: float,
    settings: CalibrationSettings,
    progress: Callable[[float], None] | None = None,
) -> Profile:
    """Profile likelihood of parameter k around the fit θ̂ (module docstring)."""
    lo_pts, lo, n1 = _side(problem, k, theta_hat, chi2_min, se, -1, settings)
    if progress is not None:
        progress(0.5)
    hi_pts, hi, n2 = _side(problem, k, theta_hat, chi2_min, se, +1, settings)
    t0 = float(theta_hat[k])
    for end, pts_side in ((lo, lo_pts), (hi, hi_pts)):  # one inner point shows the curvature
        if end is None or any(0.3 < (t - t0) / (end - t0) < 0.7 for t, _ in pts_side):
            continue
        mid = 0.5 * (t0 + end)
        _, c2 = refit_fixed(problem, k, mid, theta_hat, settings)
        pts_side.append((mid, c2 - chi2_min))
    pts = sorted(lo_pts + [(float(theta_hat[k]), 0.0)] + hi_pts)
    flat = {(True, True): "both", (True, False): "lower", (False, True): "upper"}.get(
        (lo is None, hi is None)
    )
    return Profile(
        k,
        np.array([p[0] for p in pts]),
        np.array([p[1] for p in pts]),
        lo,
        hi,
        flat,
        n1 + n2,
    )


def goodness_of_fit(chi2: float, n_rows: int, k: int) -> tuple[int, float | None, float | None]:
    """(dof, p-value, s² = χ²/dof); p and s² None when dof <= 0."""
    dof = n_rows - k
    if dof <= 0:
        return dof, None, None
    return dof, float(chi2_dist.sf(chi2, dof)), chi2 / dof
