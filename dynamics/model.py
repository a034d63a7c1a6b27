"""Model definition and registry.

A :class:`Model` holds the equations written once as a Python function over CasADi symbols.
From that single definition come: the CasADi functions (right-hand side, exact Jacobians, higher
derivatives for the analysis), the generated C code of the ensemble simulator, and the
optimizer's constraints. Models register themselves in :data:`REGISTRY`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import casadi as ca
import numpy as np

from .errors import ModelNotFoundError, ParameterError
from .params import ParamSet, ParamSpec

__all__ = ["Model", "REGISTRY", "register", "get_model", "list_models"]

Equations = Callable[[ca.SX, Mapping[str, ca.SX], ca.SX], Sequence[ca.SX]]
Outputs = Callable[[ca.SX, Mapping[str, ca.SX], ca.SX, Sequence[ca.SX]], Sequence[ca.SX]]


@dataclass(eq=False)
class Model:
    """A shimmy model: parameters, states, equations and metadata for the metrics.

    equations(x, p, v) -> xdot: x is the state (SX, shape (nx,)), p maps parameter names to SX
    scalars (SI), v is the forward speed (m/s). outputs(x, p, v, xdot) -> y: signals recorded by
    the simulator per window (SI), the first ``len(wheels)`` being the kingpin angles (rad).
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
    friction_params: tuple[str, ...] = ("M",)
    design_variables: tuple[str, ...] = ()
    presets: dict[str, dict[str, float]] = field(default_factory=dict)
    state_bounds: tuple[float, ...] | None = None
    output_units: dict[str, str] = field(default_factory=dict)
    amplitude_measure: str = "max_abs"
    #: Optional vehicle-path reconstruction: (model, ps, speed_ms, excitation_rad, t_end) ->
    #: object with t, X, Y, psi arrays (SI), and its plot function (result, path).
    vehicle_path: Callable | None = None
    plot_vehicle_path: Callable | None = None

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
        """Plain description: parameters with name, unit, default, range (edge units)."""
        return {
            "name": self.name,
            "title": self.title,
            "description": self.description,
            "states": list(self.state_names),
            "wheels": list(self.wheels),
            "axles": {k: list(v) for k, v in self.axles.items()},
            "adhesion_params": list(self.adhesion_params),
            "design_variables": list(self.design_variables),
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


REGISTRY: dict[str, Model] = {}


def register(model: Model) -> Model:
    """Add a model to the registry (by its name) and return it."""
    REGISTRY[model.name] = model
    return model


def get_model(name: str = "dual_axle_9dof") -> Model:
    """Look a model up by name; importing :mod:`dynamics.models` fills the registry."""
    from . import models  # noqa: F401  (registers the built-in models)

    try:
        return REGISTRY[name]
    except KeyError:
        raise ModelNotFoundError(
            f"unknown model {name!r}; available: {', '.join(sorted(REGISTRY))}"
        ) from None


def list_models() -> list[str]:
    from . import models  # noqa: F401

    return sorted(REGISTRY)
