"""The model contract of :class:`dynamics.model.Model` as executable checks.

:func:`structural_violations` reads the metadata only (names, units, ranges, bounds; no equation
is evaluated) and runs whenever a model is registered. :func:`numeric_violations` evaluates the
equations at random valid parameter sets, speeds and states (CasADi VM, no compilation).
:func:`check_model` runs both. Each finding is a :class:`Violation` naming the model and the rule
number of the contract in the ``Model`` docstring.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .errors import ModelContractError, ParameterError
from .model import AMPLITUDE_MEASURES, Model, VehiclePathStates
from .params import ParamSet, ParamSpec
from .units import DEG, EDGE_UNITS, KMH

__all__ = [
    "RULES",
    "Violation",
    "check_model",
    "numeric_violations",
    "require_contract",
    "structural_violations",
]

#: Rule number -> short title (the numbered list of the ``Model`` docstring).
RULES: dict[int, str] = {
    1: "name",
    2: "SI units",
    3: "speed last",
    4: "equations",
    5: "straight running",
    6: "wheels",
    7: "outputs",
    8: "adhesion",
    9: "friction",
    10: "design",
    11: "excitation",
    12: "state bounds",
    13: "amplitude measure",
    14: "presets and path",
}
#: Speeds (m/s) of the numerical checks are drawn from [0, SPEED_MAX].
SPEED_MAX = 400.0 * KMH
#: Excitation (rad) of the excitation and state-bound checks.
EXCITATION = 10.0 * DEG
#: Absolute tolerance on f(0, p) (SI rates): straight running is an exact equilibrium.
EQUILIBRIUM_ATOL = 1e-9


@dataclass(frozen=True)
class Violation:
    """One broken rule: model name, rule number (see :data:`RULES`) and what is wrong."""

    model: str
    rule: int
    message: str

    def __str__(self) -> str:
        return f"rule {self.rule} ({RULES[self.rule]}): {self.message}"


class _Findings(list):
    def __init__(self, model: Model) -> None:
        super().__init__()
        self.name = str(getattr(model, "name", "?"))

    def add(self, rule: int, message: str) -> None:
        self.append(Violation(self.name, rule, message))


# --------------------------------------------------------------------------- structural
def _finite(*values: float) -> bool:
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)


def _check_params(m: Model, out: _Findings) -> dict[str, ParamSpec]:
    specs: dict[str, ParamSpec] = {}
    edge_names: set[str] = set()
    for s in m.params:
        if not isinstance(s, ParamSpec):
            out.add(2, f"parameter {s!r} is not a ParamSpec")
            continue
        if s.name in specs:
            out.add(2, f"parameter {s.name!r} declared twice")
        specs[s.name] = s
        if not (isinstance(s.unit, str) and s.unit.strip()):
            out.add(2, f"parameter {s.name!r} has no unit string (use '-' if dimensionless)")
        if not _finite(s.lo, s.default, s.hi) or not s.lo <= s.default <= s.hi:
            out.add(2, f"parameter {s.name!r}: default {s.default} not in a finite [lo, hi]")
        if not (s.description.strip() and s.group.strip()):
            out.add(2, f"parameter {s.name!r} needs a description and a group")
        if s.edge_unit is not None:
            if s.edge_unit not in EDGE_UNITS:
                out.add(2, f"parameter {s.name!r}: edge unit {s.edge_unit!r} not in EDGE_UNITS")
            elif s.unit != EDGE_UNITS[s.edge_unit][0]:
                si = EDGE_UNITS[s.edge_unit][0]
                out.add(2, f"parameter {s.name!r}: edge unit {s.edge_unit} needs SI unit {si}")
            edge_names.add(s.edge_name)
    clash = sorted(edge_names & set(specs))
    if clash:
        out.add(2, f"edge names equal to other parameters' names: {clash}")
    return specs


def _check_wheels(m: Model, out: _Findings) -> None:
    states = set(m.state_names)
    if len(states) != len(m.state_names) or not states:
        out.add(6, "state_names must be non-empty and unique")
    if not m.wheels:
        out.add(6, "no wheels declared (the kingpin-angle states)")
    for w in m.wheels:
        if w not in states:
            out.add(6, f"wheel {w!r} is not a state")
    if tuple(m.output_names[: len(m.wheels)]) != tuple(m.wheels):
        out.add(6, f"the first outputs {m.output_names[: len(m.wheels)]} must be the wheels")
    for w in m.wheels:
        if m.output_units.get(w) != "rad":
            out.add(6, f"wheel output {w!r} must have unit 'rad'")
    grouped = [w for ws in m.axles.values() for w in ws]
    if sorted(grouped) != sorted(m.wheels):
        out.add(6, f"axles {dict(m.axles)} must hold every wheel exactly once")


def _check_outputs(m: Model, out: _Findings) -> None:
    if len(set(m.output_names)) != len(m.output_names):
        out.add(7, "output_names must be unique")
    for name in m.output_names:
        unit = m.output_units.get(name)
        if not (isinstance(unit, str) and unit.strip()):
            out.add(7, f"output {name!r} has no unit in output_units")
    extra = sorted(set(m.output_units) - set(m.output_names))
    if extra:
        out.add(7, f"output_units names unknown outputs {extra}")


def _check_design(m: Model, specs: dict[str, ParamSpec], out: _Findings) -> None:
    for name in m.design_variables:
        if name not in specs:
            out.add(10, f"design variable {name!r} is not a parameter")
        elif name in m.adhesion_params:
            out.add(10, f"design variable {name!r} is an adhesion parameter")
    dv = [specs[n] for n in m.design_variables if n in specs]
    by_edge = {s.edge_name: s for s in dv}
    for s in dv:
        if s.edge_name not in m.design_bounds:
            out.add(10, f"design variable {s.name!r} has no default bound {s.edge_name!r}")
    for key, pair in m.design_bounds.items():
        s = by_edge.get(key)
        if s is None:
            out.add(10, f"design bound {key!r} is not the edge name of a design variable")
            continue
        try:
            lo, hi = (float(v) for v in pair)
        except (TypeError, ValueError):
            out.add(10, f"design bound {key!r} must be (lo, hi), got {pair!r}")
            continue
        if not (_finite(lo, hi) and lo < hi):
            out.add(10, f"design bound {key!r} = ({lo:g}, {hi:g}) needs finite lo < hi")
        elif not (s.lo <= s.from_edge(lo) and s.from_edge(hi) <= s.hi):
            out.add(10, f"design bound {key!r} = ({lo:g}, {hi:g}) leaves the valid range")
    if m.caster_param is not None:
        s = specs.get(m.caster_param)
        if s is None or s.unit != "rad":
            out.add(10, f"caster_param {m.caster_param!r} must name a parameter in rad")


def structural_violations(m: Model) -> list[Violation]:
    """Rules 1, 2 and 6–14 from the metadata alone (nothing evaluated or compiled)."""
    out = _Findings(m)
    if not (isinstance(m.name, str) and re.fullmatch(r"[a-z][a-z0-9_]*", m.name)):
        out.add(1, f"name {m.name!r} must match [a-z][a-z0-9_]*")
    if not (str(m.title).strip() and str(m.description).strip()):
        out.add(1, "title and description must be non-empty")
    specs = _check_params(m, out)
    _check_wheels(m, out)
    _check_outputs(m, out)
    if not m.adhesion_params:
        out.add(8, "no adhesion parameter declared")
    for name in m.adhesion_params:
        if name not in specs:
            out.add(8, f"adhesion parameter {name!r} is not a parameter")
        elif specs[name].unit != "-":
            out.add(8, f"adhesion parameter {name!r} must be dimensionless ('-')")
    for name in m.friction_params:
        if name not in specs:
            out.add(9, f"friction parameter {name!r} is not a parameter")
        elif not specs[name].lo <= 0.0 <= specs[name].hi:
            out.add(9, f"friction parameter {name!r}: 0 must be a valid value")
    _check_design(m, specs, out)
    if m.state_bounds is not None:
        b = list(m.state_bounds)
        if len(b) != m.nx or not all(_finite(v) and v > 0 for v in b):
            out.add(12, f"state_bounds needs {m.nx} finite positive limits, got {len(b)}")
    if m.amplitude_measure not in AMPLITUDE_MEASURES:
        out.add(13, f"amplitude_measure {m.amplitude_measure!r} not in {AMPLITUDE_MEASURES}")
    for preset in m.presets:
        try:
            m.param_set(preset=preset)
        except ParameterError as exc:
            out.add(14, f"preset {preset!r}: {exc}")
    vp = m.vehicle_path
    if vp is not None and not (isinstance(vp, VehiclePathStates) and set(vp) <= set(m.state_names)):
        out.add(14, f"vehicle_path {vp!r} must be VehiclePathStates of two states")
    return list(out)


def require_contract(m: Model) -> Model:
    """Raise :class:`ModelContractError` listing the structural violations of ``m``."""
    found = structural_violations(m)
    if found:
        raise ModelContractError(str(m.name), [str(v) for v in found])
    return m


# --------------------------------------------------------------------------- numerical
def _draw(spec: ParamSpec, rng: np.random.Generator) -> float:
    """A value inside the spec's range: log-uniform over wide positive ranges."""
    lo, hi = spec.lo, spec.hi
    if lo > 0 and hi / lo > 100:
        return float(min(hi, max(lo, math.exp(rng.uniform(math.log(lo), math.log(hi))))))
    return float(rng.uniform(lo, hi))


def _parameter_sets(m: Model, samples: int, rng: np.random.Generator) -> list[ParamSet]:
    ref = m.param_set()
    out = [ref, ref.copy(**{n: 0.0 for n in m.friction_params})]
    for _ in range(samples):
        out.append(m.param_set({s.name: _draw(s, rng) for s in m.params}))
    return out


def numeric_violations(m: Model, samples: int = 4, seed: int = 0) -> list[Violation]:
    """Rules 3, 4, 5, 6, 11 and 12 with the equations evaluated: ``samples`` random valid
    parameter sets (plus the reference one, with and without friction), random speeds in
    [0, 400] km/h and random states."""
    out = _Findings(m)
    try:
        x, pf, xdot, y = m.symbols
        f, h = m.f, m.h
    except Exception as exc:  # noqa: BLE001 - a model's own error is the finding
        out.add(4, f"building the equations failed: {type(exc).__name__}: {exc}")
        return list(out)
    if y.numel() != m.ny:
        out.add(4, f"outputs return {y.numel()} of {m.ny} signals")
        return list(out)
    if ca.jacobian(xdot, pf[m.n_params]).nnz() == 0:
        out.add(3, "the equations do not depend on the speed (last entry of p)")
    rng = np.random.default_rng(seed)
    zero = np.zeros(m.nx)
    wheel_idx = [m.state_index(w) for w in m.wheels if w in m.state_names]
    nw = len(wheel_idx)
    seen: set[int] = set()  # one finding per rule: the first parameter set that breaks it
    for k, ps in enumerate(_parameter_sets(m, samples, rng)):
        what = "reference set" if k == 0 else "friction off" if k == 1 else f"random set {k - 1}"
        for v in (0.0, float(rng.uniform(0.0, SPEED_MAX))):
            r = np.asarray(f(zero, m.pvec(ps, v))).ravel()
            if 5 not in seen and not (
                np.all(np.isfinite(r)) and np.max(np.abs(r)) <= EQUILIBRIUM_ATOL
            ):
                i = int(np.argmax(np.where(np.isfinite(r), np.abs(r), np.inf)))
                out.add(5, f"f(0) != 0 at {what}, v = {v:.3g} m/s: {m.state_names[i]}' = {r[i]:g}")
                seen.add(5)
        if 6 in seen or nw != len(m.wheels):
            continue
        xs = rng.normal(scale=0.05, size=m.nx)
        yv = np.asarray(h(xs, m.pvec(ps, float(rng.uniform(0, SPEED_MAX))))).ravel()
        if not np.allclose(yv[:nw], xs[wheel_idx], rtol=1e-14, atol=0.0):
            out.add(6, f"the first {nw} outputs are not the wheel states {m.wheels} at {what}")
            seen.add(6)
    _check_excitation(m, out, wheel_idx)
    return list(out)


def _check_excitation(m: Model, out: _Findings, wheel_idx: list[int]) -> None:
    ps = m.param_set()
    try:
        x0 = m.excite(EXCITATION, ps)
        x00 = m.excite(0.0, ps)
    except Exception as exc:  # noqa: BLE001
        out.add(11, f"excitation raised {type(exc).__name__}: {exc}")
        return
    if x0.shape != (m.nx,) or not np.all(np.isfinite(x0)):
        out.add(11, f"excitation must return a finite state of shape ({m.nx},), got {x0.shape}")
        return
    if not np.allclose(x0[wheel_idx], EXCITATION, rtol=1e-12, atol=0.0):
        out.add(11, "excitation(A) must set every wheel's kingpin angle to A")
    if x00.shape != (m.nx,) or np.any(x00 != 0.0):
        out.add(11, "excitation(0) must be straight running x = 0")
    bounds = np.asarray(m.state_bounds or [1e3] * m.nx, dtype=float)
    if bounds.shape == x0.shape and np.any(np.abs(x0) >= bounds):
        out.add(12, "the 10 deg excitation lies outside state_bounds")


def check_model(m: Model, numeric: bool = True, samples: int = 4, seed: int = 0):
    """Every violation of the contract by ``m`` (structural, then numerical); [] if none."""
    found = structural_violations(m)
    if numeric:
        found += numeric_violations(m, samples, seed)
    return found
