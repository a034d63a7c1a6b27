"""Compiled RK4 period map of a model (CasADi, compiled to C once per model, disk cache).

The period map is classical RK4 with N = m·K fixed steps of size h = T/N: a segment of K steps
returns the end state and its exact sensitivities with respect to the initial state, the step size
and two parameter directions (speed and one design parameter). Composing m segments gives the
monodromy matrix. States SI, shapes (nx,); p is the full parameter vector (np_full,), speed last.
"""

from __future__ import annotations

import math
import re
from functools import cache

import casadi as ca
import numpy as np

from ..csim import compile_external
from ..model import Model

__all__ = ["DT_MAX", "STEPS_PER_SEGMENT", "Shooter", "get_shooter"]

#: Largest RK4 step of the period map (s); the spec's 1 ms gives amplitude errors ~1e-5 deg.
DT_MAX = 1e-3
#: RK4 steps per compiled segment; N = m·K steps per period.
STEPS_PER_SEGMENT = 32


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
        return self.flow_jac_at(x0, np.zeros(0), T, p, m, D)[0]

    def flow_jac_at(
        self,
        x0: np.ndarray,
        times: np.ndarray,
        T: float,
        p: np.ndarray,
        m: int,
        D: np.ndarray | None = None,
    ):
        """:meth:`flow_jac` over one period plus exact state sensitivities at inner times.

        times (k,): instants in [0, T] (s). The period runs on the mesh of m segments of K steps
        h = T/(mK); the state at an inner time t is reached from the last segment boundary
        before t by one more compiled segment of K substeps over the remainder (RK4 of step
        ≤ h/K there), so its sensitivities are exact for that integration. Returns (full,
        points): full = (xT, M, dxT/dT, dxT/dD) as :meth:`flow_jac`; points[i] = (x(t_i) (nx,),
        dx(t_i)/dx0 (nx, nx), dx(t_i)/dD (nx, 2)) at fixed time t_i.
        """
        if D is None:
            D = np.zeros((self.model.np_full, 2))
            D[-1, 0] = 1.0
        nx, N = self.nx, m * self.K
        h = T / N
        seg = self.K * h
        times = np.clip(np.asarray(times, dtype=float).ravel(), 0.0, T)
        where = np.minimum((times // seg).astype(int), m)
        x = np.asarray(x0, dtype=float)
        M, dh, dD = np.eye(nx), np.zeros(nx), np.zeros((nx, 2))
        points: list = [None] * len(times)
        for j in range(m + 1):
            for i in np.nonzero(where == j)[0]:
                rem = float(times[i] - j * seg)
                if rem <= 1e-15 * max(T, 1.0):
                    points[i] = (x.copy(), M.copy(), dD.copy())
                    continue
                xs, Ss = self._sens(x, rem / self.K, p, D)
                Ss = np.asarray(Ss)
                A = Ss[:, :nx]
                points[i] = (np.asarray(xs).ravel(), A @ M, A @ dD + Ss[:, nx + 1 :])
            if j == m:
                break
            xs, Ss = self._sens(x, h, p, D)
            x = np.asarray(xs).ravel()
            Ss = np.asarray(Ss)
            A = Ss[:, :nx]
            M = A @ M
            dh = A @ dh + Ss[:, nx]
            dD = A @ dD + Ss[:, nx + 1 :]
        return (x, M, dh / N, dD), points


@cache
def _shooter_cache(model: Model, K: int, dt_max: float) -> Shooter:
    return Shooter(model, K, dt_max)


def get_shooter(
    model: Model, steps_per_segment: int = STEPS_PER_SEGMENT, dt_max: float = DT_MAX
) -> Shooter:
    """The compiled :class:`Shooter` of a model (one per model and settings per process)."""
    return _shooter_cache(model, int(steps_per_segment), float(dt_max))
