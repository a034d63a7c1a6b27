"""Linear stability of straight running x = 0 on a speed grid (moved here unchanged).

Placeholder module: the lead is moving linear stability into one core in :mod:`dynamics.linear`
and will replace this module by an import from there. The continuation uses only
``EquilibriumStability.hopf`` (list of (speed m/s, ω rad/s)), ``stable_intervals()``,
``stable_at(v)`` and ``is_equilibrium``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ..model import Model
from ..params import ParamSet

__all__ = ["EquilibriumStability", "equilibrium_stability"]


@dataclass
class EquilibriumStability:
    """Linear stability of straight running x = 0 on a speed grid (friction as in ps).

    speeds (n,) m/s; max_real (n,) 1/s: largest real part of the Jacobian's eigenvalues;
    hopf: refined crossings [(speed m/s, angular frequency rad/s)].
    """

    speeds: np.ndarray
    max_real: np.ndarray
    hopf: list[tuple[float, float]]
    is_equilibrium: bool = True
    message: str = "ok"

    def stable_intervals(self) -> list[tuple[float, float]]:
        """Speed intervals (m/s) where x = 0 is linearly stable, edges at Hopf points."""
        if not self.is_equilibrium:
            return []
        edges = [float(self.speeds[0])] + [h[0] for h in self.hopf] + [float(self.speeds[-1])]
        out = []
        for a, b in zip(edges[:-1], edges[1:]):
            mid = 0.5 * (a + b)
            if np.interp(mid, self.speeds, self.max_real) < 0:
                out.append((a, b))
        return out

    def stable_at(self, speed: float) -> bool:
        return any(a <= speed <= b for a, b in self.stable_intervals())


def equilibrium_stability(
    model: Model, ps: ParamSet, v_min: float, v_max: float, n: int = 120
) -> EquilibriumStability:
    """Eigenvalues of the Jacobian at x = 0 on a speed grid; Hopf points refined by Brent."""
    vs = np.linspace(v_min, v_max, max(n, 2))
    P = np.array([model.pvec(ps, v) for v in vs])
    x0 = np.zeros(model.nx)
    f0 = np.asarray(model.f.map(len(vs))(np.zeros((model.nx, len(vs))), P.T))
    is_eq = bool(np.max(np.abs(f0)) < 1e-9)
    Js = np.asarray(model.jac_x.map(len(vs))(np.zeros((model.nx, len(vs))), P.T))
    Js = Js.reshape(model.nx, len(vs), model.nx).transpose(1, 0, 2)

    def maxre(v):
        lam = np.linalg.eigvals(np.asarray(model.jac_x(x0, model.pvec(ps, v))))
        return float(np.max(lam.real))

    mr = np.array([np.max(np.linalg.eigvals(J).real) for J in Js])
    hopf = []
    for i in range(len(vs) - 1):
        if mr[i] * mr[i + 1] < 0:
            vh = brentq(maxre, vs[i], vs[i + 1], xtol=1e-8)
            lam = np.linalg.eigvals(np.asarray(model.jac_x(x0, model.pvec(ps, vh))))
            om = float(abs(lam[np.argmax(lam.real)].imag))
            hopf.append((float(vh), om))
    msg = "ok" if is_eq else "x = 0 is not an equilibrium of this model"
    return EquilibriumStability(vs, mr, hopf, is_eq, msg)
