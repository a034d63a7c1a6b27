"""The periodic-orbit result type, its status strings and the two ways of filling it in.

A result is data, never an exception: ``status`` is one of :data:`ORBIT_STATUSES` and
``message`` says why; a failed result holds the last iterate (or zeros), never NaN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from ..model import Model
from .floquet import floquet_multipliers, orbit_amplitude
from .shooter import Shooter

__all__ = [
    "converged_orbit",
    "failed_orbit",
    "ORBIT_BAD_SEED",
    "ORBIT_CONVERGED",
    "ORBIT_DIVERGED",
    "ORBIT_EQUILIBRIUM",
    "ORBIT_MAX_ITER",
    "ORBIT_STATUSES",
    "PeriodicOrbit",
]

#: Newton converged; the fields describe the orbit.
ORBIT_CONVERGED = "converged"
#: Iteration limit reached before the residual tolerance.
ORBIT_MAX_ITER = "iteration_limit"
#: Integration or Newton failure (singular Jacobian, rejected step).
ORBIT_DIVERGED = "diverged"
#: Newton collapsed onto an equilibrium (vector field ≈ 0 on the solution).
ORBIT_EQUILIBRIUM = "equilibrium"
#: The seed is unusable (shape, non-finite, non-positive period, at rest).
ORBIT_BAD_SEED = "bad_seed"
#: Every status an orbit result can carry.
ORBIT_STATUSES = (
    ORBIT_CONVERGED,
    ORBIT_MAX_ITER,
    ORBIT_DIVERGED,
    ORBIT_EQUILIBRIUM,
    ORBIT_BAD_SEED,
)


@dataclass
class PeriodicOrbit:
    """A periodic orbit at one speed.

    speed (m/s); period_s (s); x0 (nx,) point on the orbit (on the phase section);
    amplitude (ny,): max |y| over the cycle per model output (SI, rad for kingpin angles),
    half_p2p (ny,); multipliers (nx-1,) complex non-trivial Floquet multipliers, by decreasing
    modulus; trivial_multiplier ≈ 1 (check); floquet_max_abs: largest non-trivial modulus;
    stable: all non-trivial |multipliers| < 1; n_unstable: how many are outside the unit circle.
    converged False means the fields hold the last iterate (or zeros) and ``message`` says why;
    status: one of :data:`ORBIT_STATUSES` ("converged", "iteration_limit", "diverged",
    "equilibrium", "bad_seed"); n_steps: RK4 steps per period of the record.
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
    status: str
    message: str
    iterations: int
    residual: float = 0.0
    n_steps: int = 0
    output_names: tuple[str, ...] = ()

    def amplitude_of(self, name: str) -> float:
        """Amplitude (max |y|, SI) of the named output."""
        return float(self.amplitude[self.output_names.index(name)])


O = TypeVar("O", bound=PeriodicOrbit)


def failed_orbit(
    model: Model,
    speed: float,
    T: float,
    x0: np.ndarray,
    status: str,
    message: str,
    iterations: int = 0,
    residual: float = 0.0,
) -> PeriodicOrbit:
    """A failed result: the last iterate x0 (zeros where not finite or of the wrong shape),
    zero amplitudes, no multipliers, status and message."""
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


def converged_orbit(
    shooter: Shooter,
    p: np.ndarray,
    x0: np.ndarray,
    T: float,
    m: int,
    M: np.ndarray,
    scale: np.ndarray,
    iterations: int = 0,
    residual: float = 0.0,
    message: str = "converged",
    cls: type[O] = PeriodicOrbit,
    **extra: Any,
) -> O:
    """A converged orbit at p (np_full,) through x0 (nx,) with period T (s) on m segments:
    Floquet multipliers from the monodromy M (nx, nx) with state scales (nx,), amplitudes on the
    RK4 grid. ``cls`` (a subclass such as a branch point) and ``extra`` add fields."""
    model = shooter.model
    _, _, Y = shooter.trajectory(x0, T, p, m)
    amp, hp = orbit_amplitude(Y)
    mult, triv = floquet_multipliers(M, shooter.rhs(x0, p), scale)
    mods = np.abs(mult)
    n_uns = int(np.sum(mods > 1.0))
    return cls(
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
        **extra,
    )
