"""The FMU's variables: the project's edge names and units, one table for the XML and the C.

Real variables in value-reference order: every model parameter except the adhesion parameters
(edge name and unit, causality parameter), ``excitation_deg`` (parameter: the initial kingpin
angle of every wheel, the sweep protocol's excitation), ``speed_kmh`` and ``mu1``..``muK`` (one
adhesion input per adhesion parameter of the model, in the model's order), the outputs (the
recorded outputs that are states, in edge units: kingpin angles in deg, rates in deg/s), and
for Model Exchange the states (SI) and their derivatives.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import casadi as ca

from ..model import Model
from ..params import ParamSet
from ..sweep import EXCITATION_MAX_DEG, SPEED_MAX_KMH
from ..units import edge_output

__all__ = ["Variable", "VariableTable", "variable_table", "START_SPEED_KMH", "START_EXCITATION_DEG"]

#: Start value of the speed input (km/h) and of the excitation parameter (deg).
START_SPEED_KMH = 65.0
START_EXCITATION_DEG = 10.0


@dataclass(frozen=True)
class Variable:
    """One FMI Real variable. start/lo/hi in the variable's unit (None: not given); index:
    position in the model's parameter vector (parameters, mu inputs), output vector (outputs)
    or state vector (states, derivatives); factor: SI value = edge value * factor for
    parameters, edge value = SI value * factor for outputs."""

    name: str
    causality: str
    variability: str
    unit: str
    description: str
    start: float | None = None
    lo: float | None = None
    hi: float | None = None
    index: int = -1
    factor: float = 1.0
    derivative_of: int | None = None  # value reference of the state (derivatives)


@dataclass(frozen=True)
class VariableTable:
    """The variables in value-reference order and where each group starts."""

    variables: tuple[Variable, ...]
    n_params: int
    n_mu: int
    n_out: int
    with_states: bool

    @property
    def vr_excitation(self) -> int:
        return self.n_params

    @property
    def vr_speed(self) -> int:
        return self.n_params + 1

    @property
    def vr_mu(self) -> int:
        return self.n_params + 2

    @property
    def n_in(self) -> int:
        """Variables that can be set (parameters and inputs)."""
        return self.n_params + 2 + self.n_mu

    @property
    def vr_out(self) -> int:
        return self.n_in

    def by_name(self) -> dict[str, Variable]:
        return {v.name: v for v in self.variables}


def _unit_token(unit: str) -> str:
    """An edge unit as a name suffix: deg -> deg, deg/s -> deg_s, m/s² -> m_s2."""
    return re.sub(r"[^0-9A-Za-z]+", "_", unit.replace("²", "2")).strip("_")


def state_outputs(model: Model) -> list[tuple[int, int]]:
    """(output index, state index) of the recorded outputs that are states, in output order
    (a derived signal such as a lateral acceleration is left out)."""
    x, _, _, y = model.symbols
    states = {str(x[i]): i for i in range(model.nx)}
    out = []
    for j in range(model.ny):
        yj = y[j]
        if yj.is_symbolic() and str(yj) in states:
            out.append((j, states[str(yj)]))
    return out


def variable_table(model: Model, ps: ParamSet, with_states: bool) -> VariableTable:
    """The FMU's variables for ``model`` with the start values of ``ps``."""
    adhesion = set(model.adhesion_params)
    vs: list[Variable] = []
    for i, s in enumerate(model.params):
        if s.name in adhesion:
            continue
        vs.append(
            Variable(
                s.edge_name,
                "parameter",
                "fixed",
                s.edge_unit or s.unit,
                s.description,
                s.to_edge(ps.values[s.name]),
                s.to_edge(s.lo),
                s.to_edge(s.hi),
                index=i,
                factor=s.edge_factor,
            )
        )
    n_params = len(vs)
    vs.append(
        Variable(
            "excitation_deg",
            "parameter",
            "fixed",
            "deg",
            "initial kingpin angle of every wheel (the sweep protocol's excitation)",
            START_EXCITATION_DEG,
            -EXCITATION_MAX_DEG,
            EXCITATION_MAX_DEG,
        )
    )
    vs.append(
        Variable(
            "speed_kmh",
            "input",
            "continuous",
            "km/h",
            "forward speed",
            START_SPEED_KMH,
            0.0,
            SPEED_MAX_KMH,
        )
    )
    for k, name in enumerate(model.adhesion_params, start=1):
        s = model.params[model.index(name)]
        vs.append(
            Variable(
                f"mu{k}",
                "input",
                "continuous",
                s.unit,
                f"road adhesion: {s.description} (parameter {s.name})",
                ps.values[name],
                s.lo,
                s.hi,
                index=model.index(name),
            )
        )
    outs = state_outputs(model)
    for j, i in outs:
        name = model.output_names[j]
        unit, fac = edge_output(model.output_units.get(name, "-"))
        vs.append(
            Variable(
                f"{name}_{_unit_token(unit)}" if unit not in ("-", "") else name,
                "output",
                "continuous",
                unit,
                f"state {model.state_names[i]} in {unit}",
                index=j,
                factor=fac,
            )
        )
    if with_states:
        bounds = model.state_bounds or (1e3,) * model.nx
        units = _state_units(model)
        n0 = len(vs)
        for i, name in enumerate(model.state_names):
            vs.append(
                Variable(
                    name, "local", "continuous", units[i], f"state (|x| <= {bounds[i]:g})", index=i
                )
            )
        for i, name in enumerate(model.state_names):
            vs.append(
                Variable(
                    f"der({name})",
                    "local",
                    "continuous",
                    _rate_unit(units[i]),
                    f"time derivative of {name}",
                    index=i,
                    derivative_of=n0 + i,
                )
            )
    return VariableTable(tuple(vs), n_params, len(model.adhesion_params), len(outs), with_states)


def _state_units(model: Model) -> list[str]:
    """SI unit of each state: an output's unit where the state is recorded, "rad" for a
    wheel, a rate's unit from the state it is the rate of, else "-" (unknown, not given)."""
    units = ["-"] * model.nx
    for j, i in state_outputs(model):
        units[i] = model.output_units.get(model.output_names[j], "-")
    for w in model.wheels:
        units[model.state_index(w)] = "rad"
    x, _, xdot, _ = model.symbols
    for i in range(model.nx):
        # q' = v: the state v is the rate of q
        if xdot[i].is_symbolic():
            k = next((m for m in range(model.nx) if ca.is_equal(xdot[i], x[m])), None)
            if k is not None and units[i] != "-" and units[k] == "-":
                units[k] = _rate_unit(units[i])
    return units


def _rate_unit(unit: str) -> str:
    if unit in ("-", ""):
        return "-"
    if unit.endswith("/s"):
        return unit + "²" if "/" not in unit[:-2] else f"{unit}/s"
    return f"{unit}/s"
