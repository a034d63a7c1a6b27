"""Model definition and the model contract.

A :class:`Model` holds the equations written once as a Python function over CasADi symbols.
From that single definition come: the CasADi functions (right-hand side, exact Jacobians, higher
derivatives for the analysis), the generated C code of the ensemble simulator, and the
optimizer's constraints. Models are found through :mod:`dynamics.registry` (entry points); this
module knows nothing of any particular model.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

import casadi as ca
import numpy as np

from .errors import ParameterError
from .params import ParamSet, ParamSpec

__all__ = ["Model", "VehiclePathStates", "AMPLITUDE_MEASURES"]

Equations = Callable[[ca.SX, Mapping[str, ca.SX], ca.SX], Sequence[ca.SX]]
Outputs = Callable[[ca.SX, Mapping[str, ca.SX], ca.SX, Sequence[ca.SX]], Sequence[ca.SX]]

#: Amplitude measures of the sweep protocol (rule 13 of the contract).
AMPLITUDE_MEASURES = ("max_abs", "half_p2p")


class VehiclePathStates(NamedTuple):
    """States from which :mod:`dynamics.vehicle_path` rebuilds the vehicle path: the lateral
    velocity v_y (m/s) and the yaw rate r (rad/s) of the vehicle body."""

    lateral_velocity: str
    yaw_rate: str


@dataclass(eq=False)
class Model:
    """A shimmy model: parameters, states, equations and the metadata the tools read.

    ``equations(x, p, v) -> xdot``: x is the state (SX, shape (nx,)), p maps parameter names to
    SX scalars (SI), v is the forward speed (m/s). ``outputs(x, p, v, xdot) -> y``: signals the
    simulator records per window (SI). ``excitation(A, ps) -> x0`` (nx,): initial state of the
    sweep protocol for an initial kingpin excitation A (rad).

    **The model contract.** Every registered model, built in or installed by another package
    (entry-point group ``shimmy.models``, see :mod:`dynamics.registry`), must satisfy these
    rules; the sweep, the stability report, the optimizer, the CLI and the service rely on them
    and on nothing else. :func:`dynamics.contract.check_model` checks them (its messages cite the
    rule numbers) and ``tests/dynamics/test_model_contract.py`` runs it over every registered
    model; the part that needs no evaluation of the equations (names, units, ranges, bounds) is
    checked whenever a model is registered, and a model that fails it is not registered.

    1. **Name.** ``name`` is a lowercase identifier (``[a-z][a-z0-9_]*``), unique, equal to its
       entry-point name; ``title`` and ``description`` are non-empty plain text.
    2. **SI units.** Every parameter is a :class:`~dynamics.params.ParamSpec` with a unique name,
       a non-empty SI unit string ("-" when dimensionless), a default inside its closed valid
       range [lo, hi], a description and a group. Values are SI inside (rad, m, kg, N, s); the
       only other unit is a declared edge unit, ``ParamSpec.edge_unit`` (a key of
       :data:`dynamics.units.EDGE_UNITS`: "deg" for an angle in rad, shown as ``caster_deg``).
    3. **Speed last.** The full parameter vector (:meth:`pvec`, length ``n_params + 1``) is the
       parameters in the order of ``params`` followed by the forward speed v (m/s) as its last
       entry. The equations receive v separately and depend on it.
    4. **Equations.** ``equations`` returns ``nx`` rates (SI per second) and ``outputs``
       ``len(output_names)`` signals, written with CasADi operations only (``if_else``/``fmax``
       allowed) so that they can be differentiated exactly and emitted as C.
    5. **Straight running.** x = 0 is an equilibrium for every valid parameter set and every
       speed: f(0, p) = 0 (also with the friction parameters at 0).
    6. **Wheels.** ``wheels`` (at least one) names the states that are kingpin (steer) angles in
       rad. The first ``len(wheels)`` outputs are exactly those states in that order (output i =
       state ``wheels[i]``) with output unit "rad"; the sweep's convergence test and every
       amplitude in degrees use them. ``axles`` groups the wheels, every wheel in exactly one
       group (a single-wheel model has one group), for the per-group metrics (protocol
       coexistence, max swing).
    7. **Outputs.** ``output_units`` gives the SI unit of every output; outputs after the wheels
       are vehicle-level signals (rad and rad/s are shown in deg and deg/s at the edges).
    8. **Adhesion.** ``adhesion_params`` (at least one, dimensionless) are the parameters the road
       adhesion μ sets: one μ sets them all, a list sets one each (and, when there is one per
       wheel, one μ per axle sets an axle's wheels).
    9. **Friction.** ``friction_params`` are the parameters whose value 0 switches the kingpin dry
       friction off; the "friction excluded" linearisation (the mechanism's intrinsic shimmy
       tendency) sets them to 0. Each has a valid range that contains 0.
    10. **Design.** ``design_variables`` are the parameters (SI names, never adhesion parameters)
        the optimizer designs by default. ``design_bounds`` gives the default design box of
        *every* design variable by edge name in edge units, e.g. ``{"caster_deg": (0.5, 4.0)}``,
        with lo < hi inside the parameter's valid range. ``caster_param`` names the caster-angle
        parameter (unit rad) to which a recommendation's minimum caster (``min_caster_deg``)
        applies, or is None when the model has no caster angle (the minimum then binds nothing).
    11. **Excitation.** ``excitation(A, ps)`` returns a finite state (nx,) in which every wheel's
        kingpin angle equals A (rad) and the other states are zero or kinematically implied by
        A; ``excitation(0, ps)`` is x = 0.
    12. **State bounds.** ``state_bounds`` is None (1e3 for every state) or nx positive limits on
        |x_i| beyond which the simulator declares divergence; the 10° excitation of the reference
        parameter set lies inside them.
    13. **Amplitude measure.** ``amplitude_measure`` is "max_abs" (max |θ| over the final
        window) or "half_p2p" (half peak-to-peak, for cycles not centred on 0).
    14. **Presets and path.** ``presets`` map a name to valid overrides (SI names);
        ``vehicle_path`` (optional) names the lateral-velocity and yaw-rate states from which
        :mod:`dynamics.vehicle_path` rebuilds the vehicle's path (``shimmy trajectory``).
    """

    name: str
    title: str
    description: str
    params: tuple[ParamSpec, ...]
    state_names: tuple[str, ...]
    equations: Equations
    output_names: tuple[str, ...]
    outputs: Outputs
    wheels: tuple[str, ...]
    axles: dict[str, tuple[str, ...]]
    adhesion_params: tuple[str, ...]
    excitation: Callable[[float, ParamSet], np.ndarray]
    friction_params: tuple[str, ...] = ()
    design_variables: tuple[str, ...] = ()
    design_bounds: dict[str, tuple[float, float]] = field(default_factory=dict)
    caster_param: str | None = None
    presets: dict[str, dict[str, float]] = field(default_factory=dict)
    state_bounds: tuple[float, ...] | None = None
    output_units: dict[str, str] = field(default_factory=dict)
    amplitude_measure: str = "max_abs"
    vehicle_path: VehiclePathStates | None = None

    # ----------------------------------------------------------------- sizes and vectors
    @property
    def nx(self) -> int:
        return len(self.state_names)

    @property
    def n_params(self) -> int:
        return len(self.params)

    @property
    def np_full(self) -> int:
        """Length of the full parameter vector: model parameters then the speed v (m/s)."""
        return len(self.params) + 1

    @property
    def ny(self) -> int:
        return len(self.output_names)

    def param_set(self, overrides: Mapping[str, float] | None = None, preset: str | None = None):
        """Validated :class:`ParamSet` from defaults, an optional preset and overrides."""
        ps = ParamSet(self.params)
        if preset is not None:
            if preset not in self.presets:
                raise ParameterError("preset", f"unknown preset {preset!r} of {self.name}")
            ps.update(self.presets[preset])
        if overrides:
            ps.update(overrides)
        return ps

    def with_adhesion(self, ps: ParamSet, mu: float | Sequence[float] | None) -> ParamSet:
        """Copy of ``ps`` with adhesion set: one value for all wheels or one per wheel."""
        if mu is None:
            return ps
        mus = [mu] if isinstance(mu, (int, float)) else list(mu)
        n = len(self.adhesion_params)
        if len(mus) == 1:
            mus = mus * n
        if len(mus) != n:
            raise ParameterError("mu", f"give 1 or {n} adhesion values, got {len(mus)}")
        return ps.copy(**dict(zip(self.adhesion_params, mus)))

    def pvec(self, ps: ParamSet, speed: float) -> np.ndarray:
        """Full parameter vector (np_full,) for speed (m/s)."""
        if not math.isfinite(speed) or speed < 0:
            raise ParameterError("speed", f"must be finite and >= 0 m/s, got {speed}")
        return np.array(ps.vector() + [float(speed)], dtype=float)

    def index(self, name: str) -> int:
        for i, s in enumerate(self.params):
            if s.name == name:
                return i
        raise ParameterError(name, f"unknown parameter of {self.name}")

    def state_index(self, name: str) -> int:
        return self.state_names.index(name)

    # ----------------------------------------------------------------- symbolic core
    @cached_property
    def symbols(self) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
        """(x, p_full, xdot, y) as CasADi SX column vectors."""
        x = ca.SX.sym("x", self.nx)
        pf = ca.SX.sym("p", self.np_full)
        p = {s.name: pf[i] for i, s in enumerate(self.params)}
        v = pf[self.n_params]
        xdot = list(self.equations(x, p, v))
        if len(xdot) != self.nx:
            raise ValueError(f"{self.name}: equations return {len(xdot)} of {self.nx} rates")
        y = list(self.outputs(x, p, v, xdot))
        return x, pf, ca.vertcat(*xdot), ca.vertcat(*y)

    @cached_property
    def f(self) -> ca.Function:
        """CasADi function f(x, p_full) -> xdot."""
        x, pf, xdot, _ = self.symbols
        return ca.Function("f", [x, pf], [xdot], ["x", "p"], ["xdot"])

    @cached_property
    def h(self) -> ca.Function:
        """CasADi function h(x, p_full) -> y (recorded outputs)."""
        x, pf, _, y = self.symbols
        return ca.Function("h", [x, pf], [y], ["x", "p"], ["y"])

    @cached_property
    def jac_x(self) -> ca.Function:
        """Exact Jacobian df/dx(x, p_full), shape (nx, nx)."""
        x, pf, xdot, _ = self.symbols
        return ca.Function("jac_x", [x, pf], [ca.jacobian(xdot, x)], ["x", "p"], ["J"])

    def rhs(self, x: np.ndarray, p_full: np.ndarray) -> np.ndarray:
        """Numeric right-hand side, shape (nx,). Slow path (CasADi VM), for checks."""
        return np.asarray(self.f(x, p_full)).ravel()

    def excite(self, amplitude_rad: float, ps: ParamSet) -> np.ndarray:
        """Initial state (nx,) for an initial kingpin excitation (rad), per the model spec."""
        return np.asarray(self.excitation(amplitude_rad, ps), dtype=float)

    def info(self) -> dict:
        """Plain description: parameters with name, unit, default, range (edge units), the
        default design box (edge names and units) and the caster parameter (SI name or None)."""
        return {
            "name": self.name,
            "title": self.title,
            "description": self.description,
            "states": list(self.state_names),
            "wheels": list(self.wheels),
            "axles": {k: list(v) for k, v in self.axles.items()},
            "adhesion_params": list(self.adhesion_params),
            "design_variables": list(self.design_variables),
            "design_bounds": {
                k: [float(lo), float(hi)] for k, (lo, hi) in self.design_bounds.items()
            },
            "caster_param": self.caster_param,
            "parameters": [
                {
                    "name": s.edge_name,
                    "si_name": s.name,
                    "unit": s.edge_unit or s.unit,
                    "default": s.to_edge(s.default),
                    "min": s.to_edge(s.lo),
                    "max": s.to_edge(s.hi),
                    "description": s.description,
                    "group": s.group,
                    "symbol": s.symbol,
                }
                for s in self.params
            ],
            "presets": {k: self._preset_edge(d) for k, d in self.presets.items()},
        }

    def _preset_edge(self, values: Mapping[str, float]) -> dict[str, float]:
        ps = ParamSet(self.params)
        out = {}
        for name, value in values.items():
            spec, factor = ps.resolve(name)
            out[spec.edge_name] = spec.to_edge(value * factor)
        return out
