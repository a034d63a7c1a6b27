"""Periodic orbits (limit cycles) by shooting, with Floquet stability.

The period map is classical RK4 with N = m·K fixed steps of size h = T/N, built in CasADi once per
model and compiled to C (:func:`dynamics.csim.compile_external`, disk cache): a segment of K steps
returns the end state and its exact sensitivities with respect to the initial state, the step size
and two parameter directions (speed and one design parameter). Composing m segments gives the
monodromy matrix; the Newton loop over (x0, T) runs in numpy on (nx+1)-sized systems.

Phase condition: the initial point lies on the hyperplane through a reference point orthogonal to
the (scaled) flow there. Floquet multipliers are the eigenvalues of the Poincaré map of that
section, so the trivial multiplier is removed exactly; the eigenvalue of the monodromy closest to 1
is kept as a check. Every result carries ``status``/``message``; failures are never exceptions and
never NaN.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from functools import cache

import casadi as ca
import numpy as np

from .csim import compile_external
from .model import Model
from .params import ParamSet
from .simulate import DT, simulate, trajectory

__all__ = [
    "DT_MAX",
    "STEPS_PER_SEGMENT",
    "ORBIT_CONVERGED",
    "ORBIT_MAX_ITER",
    "ORBIT_DIVERGED",
    "ORBIT_EQUILIBRIUM",
    "ORBIT_BAD_SEED",
    "OrbitSeed",
    "PeriodicOrbit",
    "Shooter",
    "get_shooter",
    "floquet_multipliers",
    "orbit_scale",
    "orbit_amplitude",
    "seed_from_trajectory",
    "seed_from_simulation",
    "shoot",
    "find_orbit",
]

#: Largest RK4 step of the period map (s); the spec's 1 ms gives amplitude errors ~1e-5 deg.
DT_MAX = 1e-3
#: RK4 steps per compiled segment; N = m·K steps per period.
STEPS_PER_SEGMENT = 32

ORBIT_CONVERGED = 0
ORBIT_MAX_ITER = 1
ORBIT_DIVERGED = 2
ORBIT_EQUILIBRIUM = 3
ORBIT_BAD_SEED = 4


# --------------------------------------------------------------------------- compiled period map
def _c_ident(name: str) -> str:
    return re.sub(r"\W", "_", name)


def _build(model: Model, K: int, tag: str) -> list[ca.Function]:
    """CasADi functions of one model: K-step segment with sensitivities, trajectory, rhs."""
    x, pf, xdot, y = model.symbols
    nx, npf = model.nx, model.np_full
    nc = nx + 3  # sensitivity columns: x0 (nx), step size h, two parameter directions
    # one RK4 stage: k = f(x), dk = f_x S + f_p D (parameter columns only)
    S = ca.SX.sym("S", nx, nc)
    D = ca.SX.sym("D", npf, 2)
    dk = ca.mtimes(ca.jacobian(xdot, x), S) + ca.horzcat(ca.SX(nx, nx + 1), ca.jtimes(xdot, pf, D))
    stage = ca.Function(f"{tag}_stage", [x, S, pf, D], [xdot, dk])

    # one RK4 step of state and sensitivities, written out in SX (compact generated C)
    hs = ca.SX.sym("h")
    eh = ca.DM.zeros(1, nc)
    eh[nx] = 1.0
    k1, K1 = stage(x, S, pf, D)
    k2, K2 = stage(x + 0.5 * hs * k1, S + 0.5 * hs * K1 + 0.5 * ca.mtimes(k1, eh), pf, D)
    k3, K3 = stage(x + 0.5 * hs * k2, S + 0.5 * hs * K2 + 0.5 * ca.mtimes(k2, eh), pf, D)
    k4, K4 = stage(x + hs * k3, S + hs * K3 + ca.mtimes(k3, eh), pf, D)
    ks = k1 + 2 * k2 + 2 * k3 + k4
    xn = x + hs / 6 * ks
    Sn = S + hs / 6 * (K1 + 2 * K2 + 2 * K3 + K4) + ca.mtimes(ks, eh) / 6
    step0 = ca.Function(f"{tag}_step0", [x, S, hs, pf, D], [xn, Sn])
    XS = ca.SX.sym("xs", nx * (nc + 1))
    o1, o2 = step0(XS[:nx], ca.reshape(XS[nx:], nx, nc), hs, pf, D)
    step = ca.Function(f"{tag}_step", [XS, hs, pf, D], [ca.vertcat(o1, ca.vec(o2))])

    X = ca.MX.sym("x", nx)
    h = ca.MX.sym("h")
    P = ca.MX.sym("p", npf)
    DD = ca.MX.sym("D", npf, 2)
    s0 = ca.vec(ca.horzcat(ca.DM.eye(nx), ca.DM.zeros(nx, 3)))
    out = step.fold(K)(ca.vertcat(X, s0), h, P, DD)
    seg_sens = ca.Function(
        f"{tag}_seg_sens", [X, h, P, DD], [out[:nx], ca.reshape(out[nx:], nx, nc)]
    )

    # value-only RK4 step with outputs, K steps with every state recorded
    f = ca.Function("f", [x, pf], [xdot])
    hy = ca.Function("hy", [x, pf], [y])
    a1 = f(x, pf)
    a2 = f(x + 0.5 * hs * a1, pf)
    a3 = f(x + 0.5 * hs * a2, pf)
    a4 = f(x + hs * a3, pf)
    xv = x + hs / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
    stepv = ca.Function(f"{tag}_stepv", [x, hs, pf], [xv, hy(xv, pf)])
    traj = stepv.mapaccum(K)
    Xs, Ys = traj(X, h, P)
    seg_traj = ca.Function(f"{tag}_seg_traj", [X, h, P], [Xs, Ys])
    stepx = ca.Function(f"{tag}_stepx", [x, hs, pf], [xv])
    seg_end = ca.Function(f"{tag}_seg_end", [X, h, P], [stepx.fold(K)(X, h, P)])
    rhs = ca.Function(f"{tag}_rhs", [x, pf], [xdot, hy(x, pf)])
    return [seg_sens, seg_traj, seg_end, rhs]


class Shooter:
    """Compiled RK4 period map of one model (compiled once per model, cached on disk).

    A period T is integrated with m segments of K steps, h = T/(m·K). All states SI, shapes
    (nx,); p is the full parameter vector (np_full,), speed last.
    """

    def __init__(
        self, model: Model, steps_per_segment: int = STEPS_PER_SEGMENT, dt_max: float = DT_MAX
    ) -> None:
        self.model = model
        self.K = int(steps_per_segment)
        self.dt_max = float(dt_max)
        tag = f"orb_{_c_ident(model.name)}_{self.K}"
        fns = compile_external(_build(model, self.K, tag), tag)
        self._sens = fns[f"{tag}_seg_sens"]
        self._traj = fns[f"{tag}_seg_traj"]
        self._end = fns[f"{tag}_seg_end"]
        self._rhs = fns[f"{tag}_rhs"]
        self.nx, self.ny = model.nx, model.ny

    def segments_for(self, period: float) -> int:
        """Number of segments m so that h = T/(mK) is at most 0.92·dt_max."""
        return max(1, int(math.ceil(period / (self.K * 0.92 * self.dt_max))))

    def mesh_ok(self, period: float, m: int) -> bool:
        """True if the step h = T/(mK) lies in [0.4, 1]·dt_max (or m = 1 and h is small)."""
        h = period / (m * self.K)
        return h <= self.dt_max and (h >= 0.4 * self.dt_max or m == 1)

    def rhs(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Vector field f(x, p), shape (nx,)."""
        return np.asarray(self._rhs(x, p)[0]).ravel()

    def flow(self, x0: np.ndarray, T: float, p: np.ndarray, m: int) -> np.ndarray:
        """State after time T (m segments), shape (nx,)."""
        h = T / (m * self.K)
        x = np.asarray(x0, dtype=float)
        for _ in range(m):
            x = self._end(x, h, p)
        return np.asarray(x).ravel()

    def trajectory(self, x0: np.ndarray, T: float, p: np.ndarray, m: int):
        """Orbit record: t (N+1,), states X (N+1, nx), outputs Y (N+1, ny)."""
        h = T / (m * self.K)
        x = np.asarray(x0, dtype=float)
        xs_all = [x[None, :]]
        ys_all = [np.asarray(self._rhs(x, p)[1]).ravel()[None, :]]
        for _ in range(m):
            xs, ys = self._traj(x, h, p)
            xs, ys = np.asarray(xs).T, np.asarray(ys).T
            xs_all.append(xs)
            ys_all.append(ys)
            x = xs[-1]
        t = np.arange(m * self.K + 1) * h
        return t, np.vstack(xs_all), np.vstack(ys_all)

    def flow_jac(
        self, x0: np.ndarray, T: float, p: np.ndarray, m: int, D: np.ndarray | None = None
    ):
        """State after T and its exact derivatives.

        Returns (xT (nx,), M = dxT/dx0 (nx, nx), dxT/dT (nx,), dxT/dD (nx, 2)); D (np_full, 2)
        are two parameter directions (default: speed and nothing).
        """
        if D is None:
            D = np.zeros((self.model.np_full, 2))
            D[-1, 0] = 1.0
        N = m * self.K
        h = T / N
        x = np.asarray(x0, dtype=float)
        M = np.eye(self.nx)
        dh = np.zeros(self.nx)
        dD = np.zeros((self.nx, 2))
        nx = self.nx
        for _ in range(m):
            xs, Ss = self._sens(x, h, p, D)
            x = np.asarray(xs).ravel()
            Ss = np.asarray(Ss)
            A = Ss[:, :nx]
            M = A @ M
            dh = A @ dh + Ss[:, nx]
            dD = A @ dD + Ss[:, nx + 1 :]
        return x, M, dh / N, dD


@cache
def _shooter_cache(model: Model, K: int, dt_max: float) -> Shooter:
    return Shooter(model, K, dt_max)


def get_shooter(
    model: Model, steps_per_segment: int = STEPS_PER_SEGMENT, dt_max: float = DT_MAX
) -> Shooter:
    """The compiled :class:`Shooter` of a model (one per model and settings per process)."""
    return _shooter_cache(model, int(steps_per_segment), float(dt_max))


# --------------------------------------------------------------------------- Floquet and sizes
def floquet_multipliers(M: np.ndarray, f0: np.ndarray, scale: np.ndarray | None = None):
    """Non-trivial Floquet multipliers and the trivial one.

    M (nx, nx): monodromy; f0 (nx,): vector field at the orbit point; scale (nx,): state scales.
    The non-trivial multipliers (nx-1,) are the eigenvalues of the Poincaré map of the section
    orthogonal to the (scaled) flow, sorted by decreasing modulus; the trivial one is the
    eigenvalue of M closest to 1 (a check: it should be ≈ 1).
    """
    w = np.ones(M.shape[0]) if scale is None else 1.0 / np.asarray(scale)
    Ms = (w[:, None] * M) / w[None, :]
    n = w * f0
    nrm = np.linalg.norm(n)
    ev_all = np.linalg.eigvals(Ms)
    trivial = complex(ev_all[np.argmin(np.abs(ev_all - 1.0))])
    if not np.isfinite(nrm) or nrm == 0.0:
        return ev_all[np.argsort(-np.abs(ev_all))], trivial
    n = n / nrm
    # orthonormal basis Q of the section n^perp
    q, _ = np.linalg.qr(np.column_stack([n, np.eye(len(n))]))
    Q = q[:, 1:]
    ev = np.linalg.eigvals(Q.T @ Ms @ Q)
    return ev[np.argsort(-np.abs(ev))], trivial


def orbit_scale(X: np.ndarray, rel_floor: float = 1e-3) -> np.ndarray:
    """State scales (nx,) from an orbit record X (k, nx): max |x_i|, floored at rel_floor·max."""
    s = np.max(np.abs(X), axis=0)
    top = float(np.max(s)) if s.size else 1.0
    return np.maximum(s, rel_floor * top if top > 0 else 1.0)


def _peak(y: np.ndarray) -> float:
    """Maximum of a periodic sampled signal with parabolic refinement around the sample peak."""
    i = int(np.argmax(y))
    n = len(y)
    a, b, c = y[(i - 1) % n], y[i], y[(i + 1) % n]
    den = a - 2 * b + c
    if den >= 0:
        return float(b)
    pk = 0.5 * (a - c) / den
    return float(b - 0.25 * (a - c) * pk)


def orbit_amplitude(Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(max |y|, half peak-to-peak), each (ny,), of one period of outputs Y (N+1, ny)."""
    Yc = Y[:-1] if Y.shape[0] > 2 else Y
    ymax = np.array([_peak(Yc[:, j]) for j in range(Yc.shape[1])])
    ymin = -np.array([_peak(-Yc[:, j]) for j in range(Yc.shape[1])])
    return np.maximum(np.abs(ymax), np.abs(ymin)), 0.5 * (ymax - ymin)


# --------------------------------------------------------------------------- results
@dataclass
class OrbitSeed:
    """Initial guess for shooting: a point x0 (nx,) near the cycle and a period estimate (s)."""

    x0: np.ndarray
    period_s: float
    ok: bool
    message: str
    amplitude: np.ndarray = field(default_factory=lambda: np.zeros(0))


@dataclass
class PeriodicOrbit:
    """A periodic orbit at one speed.

    speed (m/s); period_s (s); x0 (nx,) point on the orbit (on the phase section);
    amplitude (ny,): max |y| over the cycle per model output (SI, rad for kingpin angles),
    half_p2p (ny,); multipliers (nx-1,) complex non-trivial Floquet multipliers, by decreasing
    modulus; trivial_multiplier ≈ 1 (check); floquet_max_abs: largest non-trivial modulus;
    stable: all non-trivial |multipliers| < 1; n_unstable: how many are outside the unit circle.
    converged False means the fields hold the last iterate (or zeros) and ``message`` says why;
    status: 0 converged, 1 iteration limit, 2 integration/Newton failure, 3 collapsed to an
    equilibrium, 4 bad seed.
    """

    speed: float
    period_s: float
    x0: np.ndarray
    amplitude: np.ndarray
    half_p2p: np.ndarray
    multipliers: np.ndarray
    trivial_multiplier: complex
    floquet_max_abs: float
    stable: bool
    n_unstable: int
    converged: bool
    status: int
    message: str
    iterations: int
    residual: float = 0.0
    n_steps: int = 0
    output_names: tuple[str, ...] = ()

    def amplitude_of(self, name: str) -> float:
        """Amplitude (max |y|, SI) of the named output."""
        return float(self.amplitude[self.output_names.index(name)])


def _failed(
    model: Model,
    speed: float,
    T: float,
    x0: np.ndarray,
    status: int,
    message: str,
    iterations: int = 0,
    residual: float = 0.0,
) -> PeriodicOrbit:
    x0 = np.asarray(x0, dtype=float)
    x0 = np.where(np.isfinite(x0), x0, 0.0) if x0.shape == (model.nx,) else np.zeros(model.nx)
    T = float(T) if math.isfinite(T) and T > 0 else 0.0
    residual = float(residual) if math.isfinite(residual) else 0.0
    return PeriodicOrbit(
        speed=float(speed),
        period_s=T,
        x0=x0,
        amplitude=np.zeros(model.ny),
        half_p2p=np.zeros(model.ny),
        multipliers=np.zeros(0, dtype=complex),
        trivial_multiplier=0j,
        floquet_max_abs=0.0,
        stable=False,
        n_unstable=0,
        converged=False,
        status=status,
        message=message,
        iterations=iterations,
        residual=residual,
        output_names=tuple(model.output_names),
    )


def _make_orbit(
    shooter: Shooter,
    p: np.ndarray,
    x0: np.ndarray,
    T: float,
    m: int,
    M: np.ndarray,
    scale: np.ndarray,
    iterations: int,
    residual: float,
    message: str = "converged",
) -> PeriodicOrbit:
    """Converged orbit result: Floquet multipliers from M, amplitudes on the RK4 grid."""
    model = shooter.model
    _, _, Y = shooter.trajectory(x0, T, p, m)
    amp, hp = orbit_amplitude(Y)
    mult, triv = floquet_multipliers(M, shooter.rhs(x0, p), scale)
    mods = np.abs(mult)
    n_uns = int(np.sum(mods > 1.0))
    return PeriodicOrbit(
        speed=float(p[-1]),
        period_s=float(T),
        x0=np.asarray(x0, dtype=float).copy(),
        amplitude=amp,
        half_p2p=hp,
        multipliers=mult,
        trivial_multiplier=triv,
        floquet_max_abs=float(mods[0]) if mods.size else 0.0,
        stable=n_uns == 0,
        n_unstable=n_uns,
        converged=True,
        status=ORBIT_CONVERGED,
        message=message,
        iterations=iterations,
        residual=float(residual),
        n_steps=m * shooter.K,
        output_names=tuple(model.output_names),
    )


# --------------------------------------------------------------------------- seeds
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
    Y = np.asarray(model.h.map(X.shape[0])(X.T, p)).T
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
            f"not settled on a cycle (range {r1:.3g} -> {r2:.3g} over the record)",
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


# --------------------------------------------------------------------------- Newton shooting
def shoot(
    model: Model,
    ps: ParamSet,
    speed: float,
    x0: np.ndarray,
    period_s: float,
    tol: float = 1e-9,
    max_iter: int = 30,
    scale: np.ndarray | None = None,
    equilibrium_tol: float = 1e-6,
    allow_cover_fix: bool = True,
) -> PeriodicOrbit:
    """Periodic orbit at a fixed speed (m/s) by Newton shooting from a seed (x0 (nx,), T s).

    Unknowns (x0, T); equations φ_T(x0) − x0 = 0 and the phase condition
    <W f(x_ref), W (x0 − x_ref)> = 0 with x_ref the seed, W = 1/scale (scale from the seed's
    orbit unless given). Converged when the scaled residual ∞-norm is below tol. Collapse to an
    equilibrium is detected when the scaled vector field at x0 is below ``equilibrium_tol``. A
    solution that is a multiple cover of a shorter cycle (the orbit returns to x0 early) is
    re-solved with the shorter period.
    """
    p = model.pvec(ps, speed)
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (model.nx,) or not np.all(np.isfinite(x0)):
        return _failed(model, speed, period_s, x0, ORBIT_BAD_SEED, "bad seed: x0 not finite/shape")
    if not (math.isfinite(period_s) and period_s > 0):
        return _failed(model, speed, 0.0, x0, ORBIT_BAD_SEED, "bad seed: period must be > 0")
    sh = get_shooter(model)
    m = sh.segments_for(period_s)
    if scale is None:
        _, Xs, _ = sh.trajectory(x0, period_s, p, m)
        if not np.all(np.isfinite(Xs)):
            return _failed(
                model,
                speed,
                period_s,
                x0,
                ORBIT_BAD_SEED,
                "bad seed: integration of the seed is non-finite",
            )
        scale = orbit_scale(Xs)
    W = 1.0 / scale
    nx = model.nx
    f_ref = W * sh.rhs(x0, p)
    nrm = np.linalg.norm(f_ref)
    if not nrm > equilibrium_tol:
        return _failed(
            model,
            speed,
            period_s,
            x0,
            ORBIT_BAD_SEED,
            "bad seed: the seed is an equilibrium (vector field ≈ 0)",
        )
    n = f_ref / nrm
    xi_ref = W * x0
    xi, T = xi_ref.copy(), float(period_s)

    def resid(xi_, T_):
        xT = sh.flow(xi_ / W, T_, p, m)
        return np.concatenate([W * xT - xi_, [n @ (xi_ - xi_ref)]])

    r = resid(xi, T)
    rn = float(np.max(np.abs(r))) if np.all(np.isfinite(r)) else math.inf
    if not math.isfinite(rn):
        return _failed(model, speed, T, x0, ORBIT_BAD_SEED, "bad seed: integration non-finite")
    M = None
    it = 0
    last_step = math.inf
    for it in range(1, max_iter + 1):
        xT, M, dT, _ = sh.flow_jac(xi / W, T, p, m)
        Ms = (W[:, None] * M) / W[None, :]
        A = np.zeros((nx + 1, nx + 1))
        A[:nx, :nx] = Ms - np.eye(nx)
        A[:nx, nx] = W * dT
        A[nx, :nx] = n
        try:
            du = -np.linalg.solve(A, r)
        except np.linalg.LinAlgError:
            return _failed(
                model,
                speed,
                T,
                xi / W,
                ORBIT_DIVERGED,
                f"singular shooting Jacobian at iteration {it}",
                it,
                rn,
            )
        lam = 1.0
        for _ in range(8):
            T_new = T + lam * du[nx]
            if T_new > 0:
                r_new = resid(xi + lam * du[:nx], T_new)
                rn_new = float(np.max(np.abs(r_new))) if np.all(np.isfinite(r_new)) else math.inf
                if rn_new < max(rn, 1e-300) * (1.0 - 0.1 * lam) or rn_new < tol:
                    break
            lam *= 0.5
        else:
            return _failed(
                model,
                speed,
                T,
                xi / W,
                ORBIT_DIVERGED,
                f"Newton step rejected at iteration {it} (residual {rn:.2e})",
                it,
                rn,
            )
        xi, T, r, rn = xi + lam * du[:nx], T_new, r_new, rn_new
        last_step = lam * float(np.max(np.abs(du)))
        if rn < tol:
            if not sh.mesh_ok(T, m):  # period changed: re-mesh and polish
                m = sh.segments_for(T)
                r = resid(xi, T)
                rn = float(np.max(np.abs(r)))
                if rn >= tol:
                    continue
            break
    else:
        return _failed(
            model,
            speed,
            T,
            xi / W,
            ORBIT_MAX_ITER,
            f"no convergence in {max_iter} iterations (residual {rn:.2e})",
            it,
            rn,
        )
    x_sol = xi / W
    fs = np.linalg.norm(W * sh.rhs(x_sol, p))
    if fs < equilibrium_tol * max(1.0, nrm) or T < 1e-6:
        return _failed(
            model,
            speed,
            T,
            x_sol,
            ORBIT_EQUILIBRIUM,
            "collapsed to an equilibrium (vector field ≈ 0 on the solution)",
            it,
            rn,
        )
    T_min = _first_return(sh, x_sol, T, p, m, scale)
    if T_min is not None and allow_cover_fix:
        orb = shoot(
            model,
            ps,
            speed,
            x_sol,
            T_min,
            tol,
            max_iter,
            scale,
            equilibrium_tol,
            allow_cover_fix=False,
        )
        if orb.converged:
            orb.message = f"converged (seed period {T:.4g} s was a {T / T_min:.0f}-fold cover)"
            return orb
    if last_step > 1e-6:  # monodromy at the converged point
        _, M, _, _ = sh.flow_jac(x_sol, T, p, m)
    return _make_orbit(sh, p, x_sol, T, m, M, scale, it, rn)


def _first_return(
    sh: Shooter,
    x0: np.ndarray,
    T: float,
    p: np.ndarray,
    m: int,
    scale: np.ndarray,
    tol: float = 0.03,
) -> float | None:
    """Time of an early return (t < 0.9 T) of the orbit to within tol (scaled) of x0, i.e. the
    solution is a multiple cover of a shorter cycle; None if there is none."""
    t, X, _ = sh.trajectory(x0, T, p, m)
    d = np.max(np.abs(X - x0) / scale, axis=1)
    n = len(t)
    inner = np.arange(n // 20, int(0.9 * n))
    if inner.size == 0:
        return None
    cand = inner[d[inner] < tol]
    if cand.size == 0:
        return None
    # local minimum around the first candidate cluster
    first = cand[cand < cand[0] + n // 20]
    i = int(first[np.argmin(d[first])])
    return float(t[i])


def find_orbit(
    model: Model,
    ps: ParamSet,
    speed: float,
    excitation_rad: float = math.radians(10.0),
    t_settle: float = 30.0,
    t_record: float = 5.0,
    tol: float = 1e-9,
) -> PeriodicOrbit:
    """Attracting cycle reached from an initial excitation: simulation seed, then shooting."""
    seed = seed_from_simulation(model, ps, speed, excitation_rad, t_settle, t_record)
    if not seed.ok:
        return _failed(
            model,
            speed,
            seed.period_s,
            seed.x0,
            ORBIT_BAD_SEED,
            f"no seed from simulation: {seed.message}",
        )
    return shoot(model, ps, speed, seed.x0, seed.period_s, tol=tol)
