"""Linear stability of straight running over a speed range, in one call: the spectral abscissa
on a grid (the equilibrium curve) and the refined Hopf points, for one friction treatment."""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ..model import Model
from ..params import ParamSet
from .core import parameter_vector, spectral_abscissa
from .hopf import HopfPoint, find_hopf_points

__all__ = ["EquilibriumStability", "equilibrium_stability", "HOPF_V_MIN"]

#: Lowest speed (m/s) of the Hopf scan: at v = 0 the tyre terms vanish and pairs degenerate.
HOPF_V_MIN = 0.05
#: Largest |f(0)| (SI rates) for which x = 0 counts as an equilibrium.
EQUILIBRIUM_TOL = 1e-9


class EquilibriumStability:
    """Straight running x = 0 over speed, one friction treatment ("included": the model as
    given; "excluded": friction parameters at 0).

    speeds (n,) m/s and max_real (n,) 1/s: the spectral abscissa on the grid; hopf_points: the
    refined Hopf points in the range (every complex pair crossing, with ``other_unstable``);
    hopf: (speed m/s, omega rad/s) of those where straight running itself changes stability;
    is_equilibrium False (with ``message``) when x = 0 is not an equilibrium of the model.
    """

    def __init__(
        self,
        speeds: np.ndarray,
        max_real: np.ndarray,
        hopf_points: list[HopfPoint],
        friction: str = "included",
        is_equilibrium: bool = True,
        message: str = "ok",
    ) -> None:
        self.speeds = np.asarray(speeds, dtype=float)
        self.max_real = np.asarray(max_real, dtype=float)
        self.hopf_points = list(hopf_points)
        self.friction = friction
        self.is_equilibrium = is_equilibrium
        self.message = message

    @property
    def hopf(self) -> list[tuple[float, float]]:
        """(speed m/s, omega rad/s) of the Hopf points where x = 0 changes stability."""
        return [(h.speed, h.omega) for h in self.hopf_points if not h.other_unstable]

    def _edges(self) -> list[float]:
        """Where the abscissa changes sign: Hopf points, else the grid crossing (a real
        eigenvalue through 0 is no Hopf point but still changes stability)."""
        edges = [v for v, _ in self.hopf]
        s, a = self.speeds, self.max_real
        for k in np.nonzero(np.sign(a[:-1]) * np.sign(a[1:]) < 0)[0]:
            if not any(s[k] <= v <= s[k + 1] for v in edges):
                edges.append(float(s[k] + a[k] / (a[k] - a[k + 1]) * (s[k + 1] - s[k])))
        return sorted(edges)

    def stable_intervals(self) -> list[tuple[float, float]]:
        """Speed intervals (m/s) where x = 0 is linearly stable, edges at stability changes."""
        if not self.is_equilibrium or self.speeds.size == 0:
            return []
        edges = [float(self.speeds[0]), *self._edges(), float(self.speeds[-1])]
        out = []
        for a, b in zip(edges[:-1], edges[1:]):
            if np.interp(0.5 * (a + b), self.speeds, self.max_real) < 0:
                out.append((a, b))
        return out

    def stable_at(self, speed: float) -> bool:
        return any(a <= speed <= b for a, b in self.stable_intervals())


def equilibrium_stability(
    model: Model,
    ps: ParamSet | None,
    v_min: float,
    v_max: float,
    n: int = 120,
    friction: str = "included",
    speeds_ms: np.ndarray | None = None,
    n_hopf_grid: int = 201,
) -> EquilibriumStability:
    """Straight-running stability on [v_min, v_max] (m/s): abscissa on ``n`` equally spaced
    speeds (or on ``speeds_ms``) and the Hopf points (:func:`find_hopf_points` on
    ``n_hopf_grid`` speeds from max(v_min, HOPF_V_MIN))."""
    if not (0.0 <= v_min < v_max):
        raise ParameterError("speed", f"need 0 <= v_min < v_max, got {v_min}, {v_max}")
    vs = np.linspace(v_min, v_max, max(n, 2)) if speeds_ms is None else np.asarray(speeds_ms)
    P = np.array([parameter_vector(model, ps, v, friction) for v in vs])
    f0 = np.asarray(model.f(np.zeros((model.nx, len(vs))), P.T))  # one column per speed
    is_eq = bool(np.max(np.abs(f0)) < EQUILIBRIUM_TOL)
    if not is_eq:
        return EquilibriumStability(
            vs, np.zeros(vs.size), [], friction, False, "x = 0 is not an equilibrium of this model"
        )
    mr = spectral_abscissa(model, ps, vs, friction)
    lo = max(v_min, HOPF_V_MIN)
    hopf = (
        find_hopf_points(model, ps, lo, v_max, friction, n_grid=n_hopf_grid) if lo < v_max else []
    )
    return EquilibriumStability(vs, mr, hopf, friction)
