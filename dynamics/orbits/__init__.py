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

Modules: :mod:`.shooter` (compiled period map), :mod:`.system` (the scaled shooting system:
residual, Jacobian, phase condition; shared with continuation), :mod:`.floquet` (multipliers,
scales, amplitudes), :mod:`.result` (:class:`PeriodicOrbit` and its status strings),
:mod:`.seeds` (Poincaré-section seeds), :mod:`.newton` (:func:`shoot`, :func:`find_orbit`).
"""

from __future__ import annotations

from .floquet import floquet_multipliers, orbit_amplitude, orbit_scale
from .newton import find_orbit, shoot
from .result import (
    ORBIT_BAD_SEED,
    ORBIT_CONVERGED,
    ORBIT_DIVERGED,
    ORBIT_EQUILIBRIUM,
    ORBIT_MAX_ITER,
    ORBIT_STATUSES,
    PeriodicOrbit,
)
from .seeds import OrbitSeed, seed_from_simulation, seed_from_trajectory
from .shooter import DT_MAX, STEPS_PER_SEGMENT, Shooter, get_shooter
from .system import ShootingSystem

__all__ = [
    "DT_MAX",
    "STEPS_PER_SEGMENT",
    "ORBIT_CONVERGED",
    "ORBIT_MAX_ITER",
    "ORBIT_DIVERGED",
    "ORBIT_EQUILIBRIUM",
    "ORBIT_BAD_SEED",
    "ORBIT_STATUSES",
    "OrbitSeed",
    "PeriodicOrbit",
    "Shooter",
    "ShootingSystem",
    "get_shooter",
    "floquet_multipliers",
    "orbit_scale",
    "orbit_amplitude",
    "seed_from_trajectory",
    "seed_from_simulation",
    "shoot",
    "find_orbit",
]
