"""Exact parameter sensitivities of a converged periodic orbit: period and amplitudes.

The orbit solves the shooting system F(ξ, T, p) = [W φ_T(ξ/W; p) − ξ; <n, ξ − ξ_ref>] = 0
(:class:`dynamics.orbits.ShootingSystem`). By the implicit-function theorem

    d(ξ, T)/dq = −F_(ξ,T)⁻¹ F_q,        F_q = [W ∂φ_T/∂q; 0],

with F_(ξ,T) and ∂φ_T/∂q from the compiled period map's exact sensitivities (parameter
directions q are columns of the full parameter vector, two per pass). The amplitude
A = max_t |y_j(t)| is differentiated by the envelope theorem: at the peak time t* the time
derivative vanishes, so dA/dq = sign(y_j(t*)) · [Φ(t*) dx0/dq + ∂x(t*)/∂q]_j at fixed t*, with
Φ(t*) and ∂x(t*)/∂q the state sensitivities at the peak
(:meth:`dynamics.orbits.Shooter.flow_jac_at`). For the "half_p2p" measure the same is done at
the maximum and the minimum. Units: SI (rad for kingpin angles, s for the period).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import Model
from .floquet import orbit_scale
from .result import PeriodicOrbit
from .shooter import get_shooter

__all__ = ["OrbitSensitivity", "orbit_sensitivity", "peak_time"]


@dataclass
class OrbitSensitivity:
    """Derivatives of one orbit w.r.t. k parameter directions (columns of ``directions``).

    period (k,): dT/dq (s per unit q); x0 (nx, k): dx0/dq of the orbit point on the section
    through ``orbit.x0``; amplitude (nw, k): d(amplitude)/dq per wheel output in the model's
    amplitude measure (rad per unit q); amplitude_value (nw,): the amplitudes those derivatives
    belong to (the sampled peaks, rad).
    """

    period: np.ndarray
    x0: np.ndarray
    amplitude: np.ndarray
    amplitude_value: np.ndarray


def peak_time(y: np.ndarray, h: float) -> tuple[float, float]:
    """(t*, y(t*)) of the maximum of one sampled period y (N,) with step h (s), refined by a
    parabola through the peak sample and its neighbours (periodic); t* in [0, N h)."""
    n = len(y)
    i = int(np.argmax(y))
    a, b, c = y[(i - 1) % n], y[i], y[(i + 1) % n]
    den = a - 2 * b + c
    off = 0.0 if den >= 0 else 0.5 * (a - c) / den
    val = float(b) if den >= 0 else float(b - 0.25 * (a - c) * off)
    return ((i + off) * h) % (n * h), val


def orbit_sensitivity(
    model: Model,
    orbit: PeriodicOrbit,
    p: np.ndarray,
    directions: np.ndarray,
    scale: np.ndarray | None = None,
) -> OrbitSensitivity:
    """Exact dT/dq, dx0/dq and d(amplitude)/dq of a converged orbit at p (np_full,).

    directions (np_full, k): parameter directions (e.g. unit vectors of the fitted parameters,
    scaled by the value for log coordinates). The mesh is the orbit's (n_steps RK4 steps).
    scale (nx,): state scales of the phase section (default: from the orbit); the period and
    amplitude derivatives do not depend on it.
    """
    sh = get_shooter(model)
    D_all = np.asarray(directions, dtype=float).reshape(model.np_full, -1)
    k = D_all.shape[1]
    T, x0 = float(orbit.period_s), np.asarray(orbit.x0, dtype=float)
    m = max(1, orbit.n_steps // sh.K) if orbit.n_steps else sh.segments_for(T)
    t, X, Y = sh.trajectory(x0, T, p, m)
    W = 1.0 / (orbit_scale(X) if scale is None else np.asarray(scale, dtype=float))
    f = W * sh.rhs(x0, p)
    n = f / np.linalg.norm(f)
    h = T / (m * sh.K)
    nw = max(1, len(model.wheels))
    wheel_states = [model.state_index(w) for w in model.wheels[:nw]]
    # peak (and trough) instants of every wheel output, with the sign of the peak value
    peaks: list[list[tuple[float, float]]] = []
    values = np.zeros(nw)
    for j in range(nw):
        y = Y[:-1, j]
        t_hi, y_hi = peak_time(y, h)
        t_lo, y_lo = peak_time(-y, h)
        if model.amplitude_measure == "half_p2p":
            peaks.append([(t_hi, 0.5), (t_lo, -0.5)])
            values[j] = 0.5 * (y_hi + y_lo)
        elif y_hi >= y_lo:
            peaks.append([(t_hi, 1.0)])
            values[j] = y_hi
        else:
            peaks.append([(t_lo, -1.0)])
            values[j] = y_lo
    times = np.array([tt for pk in peaks for tt, _ in pk])
    dT = np.zeros(k)
    dx0 = np.zeros((model.nx, k))
    dA = np.zeros((nw, k))
    nx = model.nx
    for c0 in range(0, k, 2):
        cols = list(range(c0, min(c0 + 2, k)))
        D = np.zeros((model.np_full, 2))
        D[:, : len(cols)] = D_all[:, cols]
        (xT, M, dxT, dxD), pts = sh.flow_jac_at(x0, times, T, p, m, D)
        A = np.zeros((nx + 1, nx + 1))
        A[:nx, :nx] = (W[:, None] * M) / W[None, :] - np.eye(nx)
        A[:nx, nx] = W * dxT
        A[nx, :nx] = n
        rhs = np.zeros((nx + 1, 2))
        rhs[:nx] = -W[:, None] * dxD
        sol = np.linalg.solve(A, rhs)
        dxi, dTc = sol[:nx], sol[nx]
        dx0c = dxi / W[:, None]
        dT[cols] = dTc[: len(cols)]
        dx0[:, cols] = dx0c[:, : len(cols)]
        i = 0
        for j, pk in enumerate(peaks):
            s = wheel_states[j]
            for _, sign in pk:
                _, Phi, S = pts[i]
                i += 1
                dy = Phi[s] @ dx0c + S[s]
                dA[j, cols] += sign * dy[: len(cols)]
    return OrbitSensitivity(dT, dx0, dA, values)
