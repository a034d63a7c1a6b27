"""Compiled RK4 period map of a model (CasADi, compiled to C once per model, disk cache).

The period map is classical RK4 with N = m·K fixed steps of size h = T/N (m "segments" of K
steps set the mesh). A whole flow — value-only, with a trajectory record, or with the exact
sensitivities with respect to the initial state, the step size and two parameter directions
(speed and one design parameter), i.e. the monodromy matrix — is one compiled call
(:mod:`.cflow`). States SI, shapes (nx,); p is the full parameter vector (np_full,), speed last.
"""

from __future__ import annotations

import math
import re
from functools import cache

import casadi as ca
import numpy as np

from ..csim import compile_external
from ..model import Model
from .cflow import CompiledFlow

__all__ = ["DT_MAX", "STEPS_PER_SEGMENT", "Shooter", "get_shooter"]

#: Largest RK4 step of the period map (s); the spec's 1 ms gives amplitude errors ~1e-5 deg.
DT_MAX = 1e-3
#: RK4 steps per compiled segment; N = m·K steps per period.
STEPS_PER_SEGMENT = 32


def _c_ident(name: str) -> str:
    return re.sub(r"\W", "_", name)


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
        tag = f"orb_{_c_ident(model.name)}"
        self._c = CompiledFlow(model, f"{tag}_flow")
        x, pf, xdot, _ = model.symbols
        self._rhs = compile_external([ca.Function(f"{tag}_rhs", [x, pf], [xdot])], tag)[
            f"{tag}_rhs"
        ]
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
        return np.asarray(self._rhs(x, p)).ravel()

    def flow(self, x0: np.ndarray, T: float, p: np.ndarray, m: int) -> np.ndarray:
        """State after time T (m segments of K steps), shape (nx,)."""
        N = m * self.K
        return self._c.flow(x0, T / N, N, p)

    def trajectory(self, x0: np.ndarray, T: float, p: np.ndarray, m: int):
        """Orbit record: t (N+1,), states X (N+1, nx), outputs Y (N+1, ny)."""
        N = m * self.K
        h = T / N
        X, Y = self._c.trajectory(x0, h, N, p)
        return np.arange(N + 1) * h, X, Y

    def flow_jac(
        self,
        x0: np.ndarray,
        T: float,
        p: np.ndarray,
        m: int,
        D: np.ndarray | None = None,
        ndir: int = 2,
    ):
        """State after T and its exact derivatives (one compiled call over all N = mK steps).

        Returns (xT (nx,), M = dxT/dx0 (nx, nx), dxT/dT (nx,), dxT/dD (nx, 2)); D (np_full, 2)
        are two parameter directions (default: speed and nothing), of which the first ndir
        are computed (the other columns of dxT/dD are zero).
        """
        if D is None:
            D = np.zeros((self.model.np_full, 2))
            D[-1, 0] = 1.0
        N = m * self.K
        nx = self.nx
        xT, S = self._c.flow_sens(x0, T / N, N, p, D, ndir)
        return xT, S[:, :nx].copy(), S[:, nx] / N, S[:, nx + 1 :].copy()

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
        before t by one more segment of K substeps over the remainder (RK4 of step ≤ h/K there),
        so its sensitivities are exact for that integration. Returns (full, points): full =
        (xT, M, dxT/dT, dxT/dD) as :meth:`flow_jac`; points[i] = (x(t_i) (nx,), dx(t_i)/dx0
        (nx, nx), dx(t_i)/dD (nx, 2)) at fixed time t_i.
        """
        if D is None:
            D = np.zeros((self.model.np_full, 2))
            D[-1, 0] = 1.0
        full = self.flow_jac(x0, T, p, m, D)
        nx, N = self.nx, m * self.K
        h = T / N
        seg = self.K * h
        x0 = np.asarray(x0, dtype=float)
        points: list = []
        for t in np.clip(np.asarray(times, dtype=float).ravel(), 0.0, T):
            j = min(int(t // seg), m)
            if j > 0:
                xb, Sb = self._c.flow_sens(x0, h, j * self.K, p, D, 2)
                Mb, dDb = Sb[:, :nx], Sb[:, nx + 1 :]
            else:
                xb, Mb, dDb = x0, np.eye(nx), np.zeros((nx, 2))
            rem = float(t - j * seg)
            if rem <= 1e-15 * max(T, 1.0):
                points.append((np.array(xb, dtype=float), Mb.copy(), dDb.copy()))
                continue
            xr, Sr = self._c.flow_sens(xb, rem / self.K, self.K, p, D, 2)
            A = Sr[:, :nx]
            points.append((np.asarray(xr).ravel(), A @ Mb, A @ dDb + Sr[:, nx + 1 :]))
        return full, points


@cache
def _shooter_cache(model: Model, K: int, dt_max: float) -> Shooter:
    return Shooter(model, K, dt_max)


def get_shooter(
    model: Model, steps_per_segment: int = STEPS_PER_SEGMENT, dt_max: float = DT_MAX
) -> Shooter:
    """The compiled :class:`Shooter` of a model (one per model and settings per process)."""
    return _shooter_cache(model, int(steps_per_segment), float(dt_max))
