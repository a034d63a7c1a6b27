"""Tyre and friction laws shared by the models, written once over CasADi symbols.

Every function here takes and returns CasADi expressions (``casadi.SX``/``MX``) or floats; the
same expressions feed the generated C simulator, the exact Jacobians and the optimizer.
"""

from __future__ import annotations

import math

import casadi as ca

from .params import ParamSpec, param_table

__all__ = [
    "MAGIC_FORMULA_SHAPE",
    "magic_formula",
    "adhesion_scaled_magic_formula",
    "stribeck_smoothed",
    "hysteretic",
]

RAD2DEG = 180.0 / math.pi

#: Parameters (group "tyre") of the shape coefficients a4..a8 and C of :func:`magic_formula`: the
#: classic Bakker–Nyborg–Pacejka (1987) passenger-car set, Table 1 of the dual-axle paper, which
#: the whole-vehicle spec uses too. The load and stiffness coefficients a1..a3 stay in each
#: model's own table.
MAGIC_FORMULA_SHAPE: tuple[ParamSpec, ...] = param_table(
    """
    [tyre]
    mf_a4 - 1.82   0.01 10 - magic formula a4
    mf_a5 - 0.208  1e-3 10 - magic formula a5
    mf_a6 - 0      -10  10 - magic formula a6
    mf_a7 - -0.354 -10  10 - magic formula a7
    mf_a8 - 0.707  -10  10 - magic formula a8
    mf_C  - 1.3    0.5  3  - magic formula shape factor C
    """
)


def magic_formula(alpha, fz_n, coeffs, c_shape=1.3, mu=1.0):
    """Pacejka-89 lateral force (N) with the road-adhesion modification of the dual-axle spec.

    alpha: slip angle (rad); fz_n: vertical load (N); coeffs: (a1..a8) in Pacejka units (Fz kN,
    alpha deg). mu: adhesion coefficient; mu = 1 leaves the formula unchanged:
    B* = (2-mu) B, C* = (5-mu)/4 C, D* = mu D, E* = E.
    """
    a1, a2, a3, a4, a5, a6, a7, a8 = coeffs
    fz = fz_n / 1000.0
    d = a1 * fz**2 + a2 * fz
    b = a3 * ca.sin(a4 * ca.atan(a5 * fz)) / (c_shape * d)
    e = a6 * fz**2 + a7 * fz + a8
    bs = (2.0 - mu) * b
    cs = (5.0 - mu) / 4.0 * c_shape
    ds = mu * d
    x = alpha * RAD2DEG
    return ds * ca.sin(cs * ca.atan(bs * (1.0 - e) * x + e * ca.atan(bs * x)))


adhesion_scaled_magic_formula = magic_formula


def stribeck_smoothed(omega, mu_k, mu_s, kappa, sigma_r):
    """Smoothed Stribeck friction coefficient (dimensionless) at relative rate omega (rad/s).

    mu(w) = mu_k [1 + (mu_s/mu_k - 1) exp(-kappa |w|)] tanh(sigma_r w).
    """
    return (
        mu_k
        * (1.0 + (mu_s / mu_k - 1.0) * ca.exp(-kappa * ca.fabs(omega)))
        * ca.tanh(sigma_r * omega)
    )


def hysteretic(omega, a_f, mu_k, mu_sa, mu_sd, v_a, v_d, sigma_r, eps_h):
    """Hysteretic friction coefficient of the whole-vehicle spec (section 7.5).

    omega: sliding rate (rad/s); a_f: filtered kingpin acceleration (rad/s^2), a memory state.
    The accelerating branch (w·a_f > 0) follows mu_a, the decelerating one the lower mu_d.
    """
    w = ca.fabs(omega)
    mu_a = mu_k + (mu_sa - mu_k) * ca.exp(-w / v_a)
    mu_d = mu_k + (mu_sd - mu_k) * ca.exp(-w / v_d)
    weight = 0.5 * (1.0 + ca.tanh(omega * a_f / eps_h))
    return ca.tanh(sigma_r * omega) * (weight * mu_a + (1.0 - weight) * mu_d)
