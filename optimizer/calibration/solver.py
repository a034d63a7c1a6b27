"""Gauss–Newton / Levenberg–Marquardt with a Sobol multistart.

Each start runs ``scipy.optimize.least_squares`` (method "trf", bounds in θ, ``x_scale="jac"``)
with the exact Jacobian of :class:`.residuals.Problem`. Starts: the nominal values, then
``n_starts − 1`` points of a scrambled, seeded Sobol sequence in the θ box. A run that reaches
a known optimum (χ² within ``best_share_rtol · max(1, χ²*)`` of it and Gauss–Newton distance
(θ − θ*)ᵀJᵀJ(θ − θ*) below ``join_distance``) stops there and counts as converged to it: it
would only repeat that run's last steps. ``best_share`` is the share of starts whose final χ²
is within ``best_share_rtol · max(1, χ²_best)`` of the best.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares, minimize, minimize_scalar
from scipy.stats import qmc

from .residuals import Problem
from .settings import CalibrationSettings

__all__ = [
    "StartRun",
    "Multistart",
    "start_points",
    "fit_multistart",
    "fit_derivative_free",
    "least_squares_run",
    "refit_fixed",
    "run_start",
    "summarise",
]


@dataclass
class StartRun:
    """One start: θ start (dim,), final θ (dim,), χ², status ("converged", "joined",
    "evaluation_limit", "failed"), evaluations, message."""

    start: np.ndarray
    theta: np.ndarray
    chi2: float
    status: str
    nfev: int
    message: str


@dataclass
class Multistart:
    """All runs, the index of the best, how many converged, best_share."""

    runs: list[StartRun]
    best: int
    converged: int
    best_share: float

    @property
    def theta(self) -> np.ndarray:
        return self.runs[self.best].theta

    @property
    def chi2(self) -> float:
        return self.runs[self.best].chi2


class _Joined(Exception):  # noqa: N818 (control flow, never leaves this module)
    def __init__(self, index: int, theta: np.ndarray) -> None:
        self.index, self.theta = index, theta


def start_points(problem: Problem, settings: CalibrationSettings) -> np.ndarray:
    """(n_starts, k) start θ: the nominal start, then scrambled Sobol points in the box."""
    sp = problem.space
    n = max(1, int(settings.n_starts))
    pts = [sp.scaled_start]
    if n > 1:
        m = int(math.ceil(math.log2(n - 1))) if n > 2 else 0
        u = qmc.Sobol(d=sp.dim, scramble=True, seed=settings.seed).random_base2(m)[: n - 1]
        pts += list(sp.scaled_lo + u * (sp.scaled_hi - sp.scaled_lo))
    return np.array(pts)


def least_squares_run(fun, jac, x0, lo, hi, s: CalibrationSettings, max_nfev: int | None = None):
    """One bounded least-squares run (trf, ``x_scale="jac"``, the settings' tolerances) of the
    residuals ``fun`` with Jacobian ``jac`` from x0 clipped to [lo, hi]; scipy's result."""
    x0 = np.clip(x0, lo, hi)
    return least_squares(
        fun,
        x0,
        jac=jac,
        bounds=(lo, hi),
        method="trf",
        x_scale="jac",
        ftol=s.ftol,
        xtol=s.xtol,
        gtol=s.gtol,
        max_nfev=max_nfev or s.max_nfev,
    )


def fit_multistart(
    problem: Problem,
    settings: CalibrationSettings,
    progress: Callable[[float], None] | None = None,
) -> Multistart:
    """Least squares from every start (module docstring)."""
    sp = problem.space
    lo, hi = sp.scaled_lo, sp.scaled_hi
    optima: list[tuple[np.ndarray, float, np.ndarray]] = []  # θ*, χ²*, JᵀJ
    runs: list[StartRun] = []
    starts = start_points(problem, settings)
    tol = settings.best_share_rtol
    for i, th0 in enumerate(starts):
        nfev = [0]

        def fun(th: np.ndarray, nfev: list[int] = nfev) -> np.ndarray:
            nfev[0] += 1
            ev = problem.evaluate(th)
            for j, (ts, cs, H) in enumerate(optima):
                d = th - ts
                if ev.chi2 <= cs + tol * max(1.0, cs) and float(d @ H @ d) < (
                    settings.join_distance * max(1.0, cs)
                ):
                    raise _Joined(j, th.copy())
            return ev.r

        try:
            res = least_squares_run(fun, problem.jacobian, th0, lo, hi, settings)
            th = np.asarray(res.x, dtype=float)
            chi2 = problem.evaluate(th).chi2
            status = {0: "evaluation_limit", -1: "failed"}.get(int(res.status), "converged")
            run = StartRun(th0.copy(), th, chi2, status, nfev[0], str(res.message))
            if status == "converged":
                J = problem.jacobian(th)
                optima.append((th.copy(), chi2, J.T @ J))
        except _Joined as j:
            ts, cs, _ = optima[j.index]
            run = StartRun(
                th0.copy(),
                ts.copy(),
                cs,
                "joined",
                nfev[0],
                "joined the optimum of an earlier start",
            )
        runs.append(run)
        if progress is not None:
            progress((i + 1) / len(starts))
    return summarise(runs, tol)


def summarise(runs: list[StartRun], tol: float) -> Multistart:
    """The multistart of these runs: the best χ², the converged count and best_share (the
    share of runs within tol · max(1, χ²_best) of the best)."""
    chis = np.array([r.chi2 for r in runs])
    best = int(np.argmin(chis))
    cb = chis[best]
    share = float(np.mean(chis <= cb + tol * max(1.0, cb)))
    conv = sum(r.status in ("converged", "joined") for r in runs)
    return Multistart(runs, best, conv, share)


def run_start(problem: Problem, th0: np.ndarray, settings: CalibrationSettings) -> StartRun:
    """One least-squares run from th0 (k,) to convergence, without joining other starts."""
    sp = problem.space
    res = least_squares_run(
        problem.residuals, problem.jacobian, th0, sp.scaled_lo, sp.scaled_hi, settings
    )
    th = np.asarray(res.x, dtype=float)
    status = {0: "evaluation_limit", -1: "failed"}.get(int(res.status), "converged")
    return StartRun(th0.copy(), th, problem.evaluate(th).chi2, status, res.nfev, str(res.message))


def refit_fixed(
    problem: Problem,
    k: int,
    value: float,
    theta0: np.ndarray,
    settings: CalibrationSettings,
) -> tuple[np.ndarray, float]:
    """Best θ with θ_k fixed at ``value`` (the others re-fitted from theta0); (θ, χ²)."""
    sp = problem.space
    if sp.dim == 1:
        th = np.array([value], dtype=float)
        return th, problem.evaluate(th).chi2
    others = [i for i in range(sp.dim) if i != k]

    def full(th_o: np.ndarray) -> np.ndarray:
        th = np.empty(sp.dim)
        th[others] = th_o
        th[k] = value
        return th

    if problem.derivative_free:
        lo, hi = sp.scaled_lo[others], sp.scaled_hi[others]
        res = minimize(
            lambda t: problem.evaluate(full(np.clip(t, lo, hi))).chi2,
            np.asarray(theta0, dtype=float)[others],
            method="Nelder-Mead",
            options={"maxfev": settings.dfo_max_evaluations, "xatol": settings.dfo_xatol},
        )
        th = full(np.clip(res.x, lo, hi))
        return th, problem.evaluate(th).chi2

    res = least_squares_run(
        lambda t: problem.residuals(full(t)),
        lambda t: problem.jacobian(full(t))[:, others],
        np.asarray(theta0, dtype=float)[others],
        sp.scaled_lo[others],
        sp.scaled_hi[others],
        settings,
    )
    th = full(np.asarray(res.x, dtype=float))
    return th, problem.evaluate(th).chi2


def fit_derivative_free(
    problem: Problem,
    settings: CalibrationSettings,
    progress: Callable[[float], None] | None = None,
) -> Multistart:
    """Piecewise-constant residuals (protocol rows): χ² at every start (nominal + Sobol), then
    a bounded Brent search around the best scan point in one parameter, or Nelder–Mead (θ
    clipped to the box) from the best start in several. ``best_share``: share of the starts
    whose χ² is within best_share_rtol of the final best (how often a start alone finds it)."""
    sp = problem.space
    lo, hi = sp.scaled_lo, sp.scaled_hi
    starts = start_points(problem, settings)
    chis = []
    for i, th in enumerate(starts):
        chis.append(problem.evaluate(th).chi2)
        if progress is not None:
            progress(0.6 * (i + 1) / len(starts))
    runs = [
        StartRun(t.copy(), t.copy(), c, "scanned", 1, "scan point") for t, c in zip(starts, chis)
    ]
    i0 = int(np.argmin(chis))
    if sp.dim == 1:
        order = np.argsort(starts[:, 0])
        pos = int(np.nonzero(order == i0)[0][0])
        a = starts[order[pos - 1], 0] if pos > 0 else lo[0]
        b = starts[order[pos + 1], 0] if pos + 1 < len(order) else hi[0]
        res = minimize_scalar(
            lambda t: problem.evaluate(np.array([t])).chi2,
            bounds=(a, b),
            method="bounded",
            options={"xatol": settings.dfo_xatol, "maxiter": settings.dfo_max_evaluations},
        )
        th = np.array([float(res.x)])
        msg = f"Brent in [{a:.4g}, {b:.4g}] (θ)"
    else:
        res = minimize(
            lambda t: problem.evaluate(np.clip(t, lo, hi)).chi2,
            starts[i0],
            method="Nelder-Mead",
            options={"maxfev": settings.dfo_max_evaluations, "xatol": settings.dfo_xatol},
        )
        th = np.clip(res.x, lo, hi)
        msg = "Nelder-Mead from the best start"
    c = problem.evaluate(th).chi2
    if c > chis[i0]:
        th, c = starts[i0].copy(), chis[i0]
    runs.append(StartRun(starts[i0].copy(), th, c, "converged", int(res.nfev), msg))
    if progress is not None:
        progress(1.0)
    tol = settings.best_share_rtol * max(1.0, c)
    share = float(np.mean(np.array(chis) <= c + tol))
    return Multistart(runs, len(runs) - 1, 1, share)
