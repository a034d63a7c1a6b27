"""Initial guesses for shooting: Poincaré-section seeds from simulated trajectories."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..model import Model
from ..params import ParamSet
from ..simulate import DT, simulate, trajectory
from .floquet import orbit_scale

__all__ = ["OrbitSeed", "seed_from_trajectory", "seed_from_simulation"]


@dataclass
class OrbitSeed:
    """Initial guess for shooting: a point x0 (nx,) near the cycle and a period estimate (s)."""

    x0: np.ndarray
    period_s: float
    ok: bool
    message: str
    amplitude: np.ndarray = field(default_factory=lambda: np.zeros(0))


def seed_from_trajectory(
    model: Model, t: np.ndarray, X: np.ndarray, p: np.ndarray, return_tol: float = 0.05
) -> OrbitSeed:
    """Poincaré-section seed from a recorded trajectory that has settled near a cycle.

    t (k,), X (k, nx). The record must not be decaying or growing (output range of the second
    half within 30 % of the first half's, and above 1e-9). The section is an upward crossing
    of the mean of the wheel output with the largest range; the period is the first return
    whose scaled distance to the first crossing is below ``return_tol``, or an earlier near
    return below 0.25 (a slowly settling cycle, not a multiple cover), else the closest one if
    below 0.3.
    """
    if X.shape[0] < 8 or not np.all(np.isfinite(X)):
        return OrbitSeed(np.zeros(model.nx), 0.0, False, "trajectory too short or non-finite")
    # columns repeat the call (CasADi evaluates a function on n-fold inputs n times): the
    # same values as h.map(n), without building a map of the record's length each time
    Y = np.asarray(model.h(X.T, p)).T
    nw = max(1, len(model.wheels))
    rng = np.ptp(Y[:, :nw], axis=0)
    j = int(np.argmax(rng))
    if rng[j] <= 0:
        return OrbitSeed(np.zeros(model.nx), 0.0, False, "trajectory at rest: no cycle")
    yj = Y[:, j]
    half = len(yj) // 2
    r1, r2 = np.ptp(yj[:half]), np.ptp(yj[half:])
    if r2 < 1e-9 or r2 < 0.7 * r1 or r2 > 1.0 / 0.7 * r1:
        return OrbitSeed(
            np.zeros(model.nx),
            0.0,
            False,
            f"not settled on a cycle (kingpin peak-to-peak {math.degrees(r1):.3g} -> "
            f"{math.degrees(r2):.3g} deg over the record)",
        )
    c = yj - 0.5 * (yj.max() + yj.min())
    idx = np.nonzero((c[:-1] < 0) & (c[1:] >= 0))[0]
    if len(idx) < 2:
        return OrbitSeed(np.zeros(model.nx), 0.0, False, "fewer than two section crossings")
    frac = -c[idx] / (c[idx + 1] - c[idx])
    tc = t[idx] + frac * (t[idx + 1] - t[idx])
    xc = X[idx] + frac[:, None] * (X[idx + 1] - X[idx])
    scale = orbit_scale(X[idx[0] :])
    d = np.max(np.abs(xc[1:] - xc[0]) / scale, axis=1)
    good = np.nonzero(d < return_tol)[0]
    near = np.nonzero(d < 0.25)[0]  # first near return: a slowly settling cycle, not a cover
    k = int(good[0]) if good.size else int(near[0]) if near.size else int(np.argmin(d))
    if good.size and near.size and near[0] < good[0]:
        k = int(near[0])
    if d[k] > 0.3:
        return OrbitSeed(
            xc[0],
            float(tc[k + 1] - tc[0]),
            False,
            f"no periodic return (closest scaled distance {d[k]:.2f})",
        )
    amp = np.max(np.abs(Y), axis=0)
    return OrbitSeed(xc[0], float(tc[k + 1] - tc[0]), True, "ok", amp)


def seed_from_simulation(
    model: Model,
    ps: ParamSet,
    speed: float,
    excitation_rad: float = math.radians(10.0),
    t_settle: float = 30.0,
    t_record: float = 5.0,
    x_start: np.ndarray | None = None,
    dt: float = DT,
) -> OrbitSeed:
    """Simulate from the model's excitation (or ``x_start``) for t_settle s, then record
    t_record s and take a Poincaré-section seed (:func:`seed_from_trajectory`)."""
    p = model.pvec(ps, speed)
    x0 = model.excite(excitation_rad, ps) if x_start is None else np.asarray(x_start, float)
    if t_settle > 0:
        res = simulate(model, x0[None, :], p[None, :], t_settle, dt, window=t_settle)
        if not res.ok[0]:
            return OrbitSeed(x0, 0.0, False, f"settling run failed: {res.message[0]}")
        x0 = res.xf[0]
    t, X, msg = trajectory(model, x0, p, t_record, dt, record_every=1)
    if msg != "ok":
        return OrbitSeed(x0, 0.0, False, f"recording run failed: {msg}")
    return seed_from_trajectory(model, t, X, p)
