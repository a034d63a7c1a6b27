"""Towed caster wheel with an elastic (relaxed) tyre: 1 DOF + tyre lag, 3 states, SI units.

A wheel swivels about a vertical kingpin that moves straight ahead at speed v; the tyre contact
point trails the kingpin by the caster length e. ψ is the swivel (kingpin) angle, α the tyre
slip angle with first-order relaxation (relaxation length σ, stretched-string/single contact
point model), F_y the lateral tyre force saturating at μ F_z, M_f the smoothed dry friction at
the kingpin::

    x = [ψ, ψ', α]
    J ψ''  = −k ψ − c ψ' − e F_y(α) − M_f(ψ')
    σ α'   = v (sin ψ − α cos ψ) + e ψ'
    F_y(α) = μ F_z tanh(C_α α / (μ F_z)),     M_f(ψ') = M tanh(σ_r ψ')

The friction torque amplitude M is the friction parameter: with M = 0 ("friction excluded")
the linearisation is that of the frictionless mechanism, whose Hopf speeds have the closed form
of :func:`hopf_speeds` (derivation in README.md).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import casadi as ca
import numpy as np

from dynamics import Model, ParamSet
from dynamics.params import param_table

__all__ = ["MODEL", "PARAMS", "STATES", "characteristic_coefficients", "hopf_speeds"]

PARAMS = param_table(
    """
    # name unit default lo hi symbol description
    [inertia]
    J       kg·m²     1.0    0.01   100  -    wheel and fork inertia about the kingpin
    [stiffness]
    k       N·m/rad   1000   0      1e5  -    torsional stiffness of the kingpin (design variable)
    [damping]
    c       N·m·s/rad 22     0      1e4  -    viscous kingpin damping
    [geometry]
    e       m         0.1    0      0.5  -    caster length: contact point behind the kingpin
        (design variable)
    [tyre]
    sigma   m         0.3    0.05   2    σ    tyre relaxation length
    C_alpha N/rad     5e4    1e3    1e6  C_α  tyre cornering stiffness
    Fz      N         3000   100    1e5  F_z  vertical load on the tyre
    [adhesion]
    mu      -         0.8    0.1    1.2  μ    road adhesion (tyre force saturates at μ F_z)
    [friction]
    M       N·m       2.0    0      1e3  -    kingpin dry friction torque amplitude
    sigma_r s/rad     50     0.1    1e4  σ_r  tanh smoothing slope of the dry friction
    """
)

STATES = ("psi", "psi_dot", "alpha")


def equations(x, p, v):
    """Rates (SI) of x = [ψ (rad), ψ' (rad/s), α (rad)]; v forward speed (m/s)."""
    psi, w, alpha = x[0], x[1], x[2]
    sat = p["mu"] * p["Fz"]
    fy = sat * ca.tanh(p["C_alpha"] * alpha / sat)
    mf = p["M"] * ca.tanh(p["sigma_r"] * w)
    wdot = (-p["k"] * psi - p["c"] * w - p["e"] * fy - mf) / p["J"]
    alpha_dot = (v * (ca.sin(psi) - alpha * ca.cos(psi)) + p["e"] * w) / p["sigma"]
    return [w, wdot, alpha_dot]


def outputs(x, p, v, xdot):
    """Recorded signals: ψ (rad, the kingpin angle), α (rad), F_y (N)."""
    sat = p["mu"] * p["Fz"]
    return [x[0], x[2], sat * ca.tanh(p["C_alpha"] * x[2] / sat)]


def excitation(amplitude: float, ps: ParamSet) -> np.ndarray:
    """Initial swivel angle ψ = A (rad), at rest, tyre undeformed (α = 0)."""
    return np.array([amplitude, 0.0, 0.0])


def characteristic_coefficients(
    values: Mapping[str, float], speed: float, friction: str = "excluded"
) -> tuple[float, float, float, float]:
    """(a3, a2, a1, a0) of a3 λ³ + a2 λ² + a1 λ + a0, the linearisation at x = 0.

    values: SI parameter values by name; speed (m/s). friction "included" adds the smoothed
    friction's linear damping M σ_r to c; "excluded" is M = 0.
    """
    J, k, e, s, C = (values[n] for n in ("J", "k", "e", "sigma", "C_alpha"))
    c = values["c"] + (values["M"] * values["sigma_r"] if friction == "included" else 0.0)
    v = float(speed)
    return J * s, c * s + J * v, c * v + C * e * e + k * s, v * (k + C * e)


def hopf_speeds(
    values: Mapping[str, float], friction: str = "excluded"
) -> list[tuple[float, float]]:
    """Closed-form Hopf points [(speed m/s, ω rad/s)] of straight running, by increasing speed.

    Routh–Hurwitz for the cubic: a2 a1 = a3 a0 is the quadratic J c v² + B v + c σ (C_α e² + k σ)
    = 0 with B = c² σ + J C_α e (e − σ); stability is lost at the smaller root and regained at
    the larger one (both exist iff B < 0 and B² > 4 J c² σ (C_α e² + k σ)); ω² = a0 / a2.
    No Hopf point at a positive speed without damping (c = 0: unstable at every v > 0 if e < σ).
    """
    J, k, e, s, C = (values[n] for n in ("J", "k", "e", "sigma", "C_alpha"))
    c = values["c"] + (values["M"] * values["sigma_r"] if friction == "included" else 0.0)
    if c <= 0.0:
        return []
    b = c * c * s + J * C * e * (e - s)
    disc = b * b - 4.0 * J * c * c * s * (C * e * e + k * s)
    if b >= 0.0 or disc <= 0.0:
        return []
    root = math.sqrt(disc)
    out = []
    for v in ((-b - root) / (2.0 * J * c), (-b + root) / (2.0 * J * c)):
        _, a2, _, a0 = characteristic_coefficients(values, v, friction)
        out.append((v, math.sqrt(a0 / a2)))
    return out


MODEL = Model(
    name="towed_wheel",
    title="Towed caster wheel with elastic tyre (example plug-in)",
    description=(
        "A caster wheel towed at constant speed: swivel about the kingpin with torsional "
        "stiffness and damping, caster length, first-order relaxed tyre slip with a force "
        "saturating at the road adhesion, smoothed dry friction at the kingpin. Its linear "
        "stability boundary has a closed form (Routh-Hurwitz on a cubic)."
    ),
    params=PARAMS,
    state_names=STATES,
    equations=equations,
    output_names=("psi", "alpha", "F_y"),
    outputs=outputs,
    wheels=("psi",),
    axles={"wheel": ("psi",)},
    adhesion_params=("mu",),
    excitation=excitation,
    friction_params=("M",),
    design_variables=("e", "k"),
    design_bounds={"e": (0.02, 0.25), "k": (200.0, 5000.0)},
    caster_param=None,
    presets={"reference": {}},
    state_bounds=(math.pi / 2, 1e3, math.pi / 2),
    output_units={"psi": "rad", "alpha": "rad", "F_y": "N"},
)
