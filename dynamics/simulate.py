"""Ensemble simulation and steady-state (attractor) amplitudes.

Contract (after scipy's ``solve_ivp``): every call returns a result object that carries a status
per case and a message; a case that fails (non-finite state, state bound exceeded, wall-time cap)
is reported for that case with its reason and never contributes NaN to a result.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .csim import (
    LANES,
    STATUS_BOUND,
    STATUS_NONFINITE,
    STATUS_OK,
    STATUS_TIMEOUT,
    load_library,
    omp_threads,
)
from .model import Model

__all__ = [
    "DT",
    "CaseGrid",
    "EnsembleResult",
    "SteadyState",
    "case_grid",
    "lane_quantum",
    "simulate",
    "steady_state",
    "trajectory",
]

#: Default RK4 step (s): adequate per the spec (errors ~1e-5 deg; RK4 diverges at 4 ms).
DT = 1e-3

_REASONS = {
    STATUS_NONFINITE: "diverged: non-finite state",
    STATUS_BOUND: "diverged: a state left its physical bound",
    STATUS_TIMEOUT: "stopped: per-case wall-time cap reached",
}


def lane_quantum(nthreads: int | None = None) -> int:
    """Cases that fill every SIMD lane of every thread once (the simulator integrates cases in
    blocks of :data:`dynamics.csim.LANES`, one block per thread at a time); ensembles that are
    a multiple of it waste no lane."""
    return LANES * omp_threads(nthreads)


@dataclass
class CaseGrid:
    """Cases of an ensemble: the product variants × adhesion sets × speeds × excitations.

    x0 (n, nx), p (n, np_full); index (n, 4) gives for each case the position in
    (variants, mu_sets, speeds, excitations); shape is the length of each axis.
    """

    x0: np.ndarray
    p: np.ndarray
    index: np.ndarray
    shape: tuple[int, int, int, int]

    def reshape(self, values: np.ndarray) -> np.ndarray:
        """(n, ...) per-case values → (variants, mu_sets, speeds, excitations, ...)."""
        return values.reshape(self.shape + values.shape[1:])


def case_grid(model: Model, variants, speeds_ms, excitations_rad, mu_sets=(None,)) -> CaseGrid:
    """Build the ensemble of every combination (variants: ParamSets; mu_sets: one μ for all
    wheels, a per-wheel sequence, or None to keep each variant's adhesion)."""
    x0, p, idx = [], [], []
    for a, ps in enumerate(variants):
        for b, mu in enumerate(mu_sets):
            psm = model.with_adhesion(ps, mu)
            for c, v in enumerate(speeds_ms):
                pv = model.pvec(psm, float(v))
                for d, amp in enumerate(excitations_rad):
                    x0.append(model.excite(float(amp), psm))
                    p.append(pv)
                    idx.append((a, b, c, d))
    shape = (len(variants), len(mu_sets), len(speeds_ms), len(excitations_rad))
    return CaseGrid(np.array(x0), np.array(p), np.array(idx, dtype=int), shape)


@dataclass
class EnsembleResult:
    """Result of :func:`simulate` for n cases.

    xf (n, nx): final states. window_max/window_min (n, nwin, ny): output extrema per window.
    status (n,): 0 ok, else a failure code; message (n,): reason text; t_fail (n,): time of
    failure (s) or -1. t_stop (n,): where a decayed case stopped early (s), else -1 (None
    without early stop).
    """

    xf: np.ndarray
    window_max: np.ndarray
    window_min: np.ndarray
    status: np.ndarray
    message: list[str]
    t_fail: np.ndarray
    window: float
    record: np.ndarray | None = None
    t_stop: np.ndarray | None = None

    @property
    def ok(self) -> np.ndarray:
        return self.status == STATUS_OK


def simulate(
    model: Model,
    x0: np.ndarray,
    p: np.ndarray,
    t_end: float,
    dt: float = DT,
    window: float = 3.0,
    nthreads: int | None = None,
    record_every: int = 0,
    max_seconds: float = 0.0,
    stop_decayed: float = 0.0,
) -> EnsembleResult:
    """Integrate n cases with fixed-step RK4 in generated C, in SIMD lanes and in parallel.

    x0: (n, nx) initial states; p: (n, np_full) parameter vectors (speed last). t_end: horizon
    (s), rounded to whole windows. record_every: store the state every k steps (0: none).
    max_seconds: wall-time cap per case (0: none). stop_decayed > 0 (rad): a case whose wheel
    amplitude stayed below it over two windows, not growing, has decayed onto the equilibrium
    and stops there (its later windows repeat the last one; ``t_stop`` says where).
    """
    x0 = np.atleast_2d(np.asarray(x0, dtype=float))
    p = np.atleast_2d(np.asarray(p, dtype=float))
    if p.shape[0] == 1 and x0.shape[0] > 1:
        p = np.repeat(p, x0.shape[0], axis=0)
    win_steps = max(1, int(round(window / dt)))
    nwin = max(1, int(math.ceil(t_end / (win_steps * dt) - 1e-9)))
    nsteps = nwin * win_steps
    lib = load_library(model)
    bounds = np.asarray(model.state_bounds or [1e3] * model.nx, dtype=float)
    xf, ymax, ymin, status, fail, rec = lib.run(
        x0,
        p,
        dt,
        nsteps,
        win_steps,
        bounds,
        max_seconds,
        omp_threads(nthreads),
        record_every,
        stop_decayed,
        len(model.wheels),
    )
    msg = [_REASONS.get(int(s), "ok") for s in status]
    ok = status == STATUS_OK
    t_fail = np.where(ok, -1.0, fail * dt)
    t_stop = np.where(ok & (fail >= 0), (fail + 1) * dt, -1.0) if stop_decayed > 0 else None
    return EnsembleResult(xf, ymax, ymin, status, msg, t_fail, win_steps * dt, rec, t_stop)


@dataclass
class SteadyState:
    """Steady (attractor) amplitudes of n cases.

    amplitude (n, ny): max|y| over the final window (SI, rad for kingpin angles), 0 where failed.
    half_p2p (n, ny): half peak-to-peak over the final window. converged (n,): the last two
    windows agree within tolerance. failed (n,): the case diverged or hit a cap; message (n,)
    says why ("converged", "not converged after T s", "diverged: ..."). t_end (n,): simulated
    time (s). xf (n, nx): final states.
    """

    amplitude: np.ndarray
    half_p2p: np.ndarray
    converged: np.ndarray
    failed: np.ndarray
    message: list[str]
    t_end: np.ndarray
    xf: np.ndarray


def _window_amp(wmax: np.ndarray, wmin: np.ndarray) -> np.ndarray:
    return np.maximum(np.abs(wmax), np.abs(wmin))


def steady_state(
    model: Model,
    x0: np.ndarray,
    p: np.ndarray,
    dt: float = DT,
    t_min: float = 30.0,
    window: float = 3.0,
    t_extend: float = 15.0,
    t_max: float = 120.0,
    atol: float = math.radians(1e-3),
    rtol: float = 5e-4,
    floor: float = math.radians(1e-4),
    nthreads: int | None = None,
    progress: Callable[[float], None] | None = None,
    max_seconds: float = 0.0,
    early_stop: bool = True,
) -> SteadyState:
    """Run cases until the amplitude of every wheel agrees between two successive windows.

    Unconverged cases are continued from their final state by ``t_extend`` seconds, up to
    ``t_max``. Tolerance: |A_k - A_{k-1}| <= atol + rtol·A_k (rad), for all wheel outputs; a case
    whose amplitude is below ``floor`` (rad) in both windows has decayed to straight running.
    early_stop: such a case stops at the first window where that holds (and its amplitude is
    not growing) instead of at the end of the stage; t_end is then the time it stopped.
    progress(fraction) is called after each stage.
    """
    x0 = np.atleast_2d(np.asarray(x0, dtype=float))
    p = np.atleast_2d(np.asarray(p, dtype=float))
    n = x0.shape[0]
    nw = len(model.wheels)
    amp = np.zeros((n, model.ny))
    hp2p = np.zeros((n, model.ny))
    conv = np.zeros(n, dtype=bool)
    failed = np.zeros(n, dtype=bool)
    msg = ["not converged"] * n
    t_end = np.zeros(n)
    xf = x0.copy()
    active = np.arange(n)
    horizon = max(t_min, 2 * window)
    while active.size:
        res = simulate(
            model,
            xf[active],
            p[active],
            horizon,
            dt,
            window,
            nthreads,
            max_seconds=max_seconds,
            stop_decayed=floor if early_stop else 0.0,
        )
        ran = np.full(active.size, res.window_max.shape[1] * res.window)
        if res.t_stop is not None:
            ran = np.where(res.t_stop > 0, res.t_stop, ran)
        t_end[active] += ran
        xf[active] = res.xf
        ok = res.ok
        wmax = np.where(ok[:, None, None], res.window_max, 0.0)  # failed cases carry +-inf
        wmin = np.where(ok[:, None, None], res.window_min, 0.0)
        a = _window_amp(wmax, wmin)
        last, prev = a[:, -1, :], a[:, -2, :] if a.shape[1] > 1 else a[:, -1, :]
        amp[active] = last
        hp2p[active] = 0.5 * (wmax[:, -1, :] - wmin[:, -1, :])
        w_last, w_prev = last[:, :nw], prev[:, :nw]
        agree = np.all(np.abs(w_last - w_prev) <= atol + rtol * w_last, axis=1)
        decayed = np.all((w_last < floor) & (w_prev < floor), axis=1)
        done_now = ok & (agree | decayed)
        for k, i in enumerate(active):
            if not ok[k]:
                failed[i] = True
                msg[i] = f"{res.message[k]} at t = {t_end[i] - horizon + res.t_fail[k]:.2f} s"
            elif done_now[k]:
                conv[i] = True
                msg[i] = "converged"
            else:
                msg[i] = f"not converged after {t_end[i]:.0f} s"
        keep = ok & ~done_now & (t_end[active] + t_extend <= t_max + 1e-9)
        active = active[keep]
        horizon = t_extend
        if progress is not None:
            progress(1.0 - active.size / max(n, 1) * 0.5 if active.size else 1.0)
    amp[failed] = 0.0
    hp2p[failed] = 0.0
    return SteadyState(amp, hp2p, conv, failed, msg, t_end, xf)


def trajectory(
    model: Model,
    x0: np.ndarray,
    p: np.ndarray,
    t_end: float,
    dt: float = DT,
    record_every: int = 10,
) -> tuple[np.ndarray, np.ndarray, str]:
    """One trajectory: times (k,), states (k, nx) every ``record_every`` steps, status message.

    The first row is the initial state. On failure the record stops at the failure time.
    """
    res = simulate(
        model, x0[None, :], p[None, :], t_end, dt, window=t_end, record_every=record_every
    )
    rec = res.record[0]
    t = (np.arange(rec.shape[0]) + 1) * record_every * dt
    if not res.ok[0]:
        keep = t < res.t_fail[0]
        t, rec = t[keep], rec[keep]
    t = np.concatenate([[0.0], t])
    rec = np.vstack([x0[None, :], rec])
    return t, rec, res.message[0]
