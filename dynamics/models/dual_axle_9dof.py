"""9-DOF dual-axle steering mechanism with vehicle-road coupling (spec: dual_axle_9dof.md).

State x = [θ1, θ2, φ1, θ3, θ4, φ2, δ1, δ2, δ3, (their rates), α1..α4], 22 states, SI units.
Wheels: 1 = axle-1 right, 2 = axle-1 left, 3 = axle-2 right, 4 = axle-2 left.
"""

from __future__ import annotations

import math

import numpy as np

from ..laws import MAGIC_FORMULA_SHAPE, magic_formula, stribeck_smoothed
from ..model import Model
from ..params import ParamSet, ParamSpec, param_table

__all__ = ["MODEL", "PARAMS"]


PARAMS: tuple[ParamSpec, ...] = (
    param_table(
        """
    # name unit default lo hi symbol description (deg: values in degrees, SI rad)
    [inertia]
    I1      kg·m²     21.16  1e-3 1e4 I₁   axle-1 wheel inertia about the kingpin
    I2      kg·m²     21.16  1e-3 1e4 I₂   axle-2 wheel inertia about the kingpin
    J1      kg·m²     210.8  1e-3 1e4 J₁   axle-1 inertia about its roll centre
    J2      kg·m²     210.8  1e-3 1e4 J₂   axle-2 inertia about its roll centre
    Ic1     kg·m²     0.38   1e-3 1e4 I_c1 first rocker (drop arm) inertia
    Ic2     kg·m²     0.22   1e-3 1e4 I_c2 intermediate rocker inertia
    Ic3     kg·m²     0.28   1e-3 1e4 I_c3 second rocker inertia
    i_k1    kg·m²     17.2   0    1e3 -    axle-1 wheel spin inertia
    i_k2    kg·m²     17.2   0    1e3 -    axle-2 wheel spin inertia
    [stiffness]
    k_h1    N·m/rad   37790  0    1e7 -    axle-1 tie rod stiffness about the kingpin
    k_h2    N·m/rad   37790  0    1e7 -    axle-2 tie rod stiffness about the kingpin
    k_n     N·m/rad   31360  0    1e7 -    suspension angular stiffness at the roll centre
    k_z1    N/m       8e5    1e3  1e8 -    anterior longitudinal rod stiffness
    k_z2    N/m       8e5    1e3  1e8 -    posterior longitudinal rod stiffness
    k_t1    N/m       5.6e5  1e3  1e8 -    first transition rod stiffness (design variable)
    k_t2    N/m       5.6e5  1e3  1e8 -    second transition rod stiffness (design variable)
    k_t     N·m/rad   21000  0    1e7 -    rocker-to-steering-wheel stiffness
    [tyre]
    k_c     N/m       1.06e6 1e3  1e8 -    tyre vertical stiffness
    rho     N/rad     668000 0    1e8 ρ    tyre lateral stiffness
    [damping]
    c_h1    N·m·s/rad 35     0    1e5 -    axle-1 tie rod damping about the kingpin
    c_h2    N·m·s/rad 35     0    1e5 -    axle-2 tie rod damping about the kingpin
    c_l1    N·m·s/rad 105    0    1e5 -    axle-1 wheel damping about the kingpin
    c_l2    N·m·s/rad 105    0    1e5 -    axle-2 wheel damping about the kingpin
    c_n     N·m·s/rad 1029   0    1e6 -    suspension angular damping
    c_z1    N·s/m     30     0    1e6 -    anterior longitudinal rod damping
    c_z2    N·s/m     30     0    1e6 -    posterior longitudinal rod damping
    c_t1    N·s/m     15     0    1e6 -    first transition rod damping
    c_t2    N·s/m     15     0    1e6 -    second transition rod damping
    c_t     N·m·s/rad 10     0    1e5 -    rocker-to-steering-wheel damping
    [geometry]
    caster  deg       2.5    0    10  γ    kingpin caster angle γ (design variable)
    [tyre]
    f       -         0.02   0    0.2 -    rolling friction coefficient
    [geometry]
    R       m         0.52   0.1  2   -    rolling radius
    [tyre]
    e       m         0.05   0    0.5 -    pneumatic trail
    [geometry]
    h1      m         0.45   0    3   -    axle-1 roll centre height
    h2      m         0.45   0    3   -    axle-2 roll centre height
    B1      m         2.06   0.5  4   -    axle-1 track
    B2      m         2.06   0.5  4   -    axle-2 track
    l1      m         0.07   -0.5 0.5 -    axle-1 kingpin offset at ground
    l2      m         0.07   -0.5 0.5 -    axle-2 kingpin offset at ground
    r1      m         0.34   0.01 2   -    first rocker effective length
    r2      m         0.42   0.01 2   -    intermediate rocker effective length
    r3      m         0.47   0.01 2   -    second rocker effective length
    g1      m         0.17   0.01 2   -    first rocker pivot-to-rod distance
    g2      m         0.27   0.01 2   -    intermediate rocker pivot-to-rod distance
    g3      m         0.22   0.01 2   -    second rocker pivot-to-rod distance
    a1      m         0.22   0.01 2   -    axle-1 knuckle arm length
    a2      m         0.22   0.01 2   -    axle-2 knuckle arm length
    [tyre]
    sigma   m         1.216  0.05 5   σ    tyre relaxation length
    e_c     m         0.02   0    0.5 -    half contact length
    Fz      N         4214   100  1e5 F_z  vertical load per tyre
    mf_a1   -         -22.1  -1e3 1e3 -    magic formula a1 (Fz in kN, α in deg)
    mf_a2   -         1011   1    1e4 -    magic formula a2
    mf_a3   -         1078   1    1e4 -    magic formula a3
    """
    )
    + MAGIC_FORMULA_SHAPE
    + param_table(
        """
    [adhesion]
    mu1     -         0.8    0.1  1.2 μ₁   road adhesion, wheel 1 (axle-1 right)
    mu2     -         0.8    0.1  1.2 μ₂   road adhesion, wheel 2 (axle-1 left)
    mu3     -         0.8    0.1  1.2 μ₃   road adhesion, wheel 3 (axle-2 right)
    mu4     -         0.8    0.1  1.2 μ₄   road adhesion, wheel 4 (axle-2 left)
    [friction]
    M       N·m       52.5   0    1e4 -    kingpin friction torque amplitude (calibrated)
    mu_k    -         0.3    0.01 2   μ_k  kinetic friction coefficient
    mu_s    -         0.5    0.01 2   μ_s  static friction coefficient
    kappa   s/rad     4.6    0    1e3 κ    Stribeck decay rate
    sigma_r s/rad     50     0.1  1e4 σ_r  tanh smoothing slope
    """
    )
)

STATES: tuple[str, ...] = tuple(
    """theta1 theta2 phi1 theta3 theta4 phi2 delta1 delta2 delta3
    theta1_dot theta2_dot phi1_dot theta3_dot theta4_dot phi2_dot delta1_dot delta2_dot delta3_dot
    alpha1 alpha2 alpha3 alpha4""".split()
)


def equations(x, p, v):
    """Right-hand side, spec equations of motion; returns 22 rates (SI)."""
    th1, th2, ph1, th3, th4, ph2, d1, d2, d3 = (x[i] for i in range(9))
    w1, w2, pd1, w3, w4, pd2, dd1, dd2, dd3 = (x[9 + i] for i in range(9))
    al = [x[18 + i] for i in range(4)]
    th = [th1, th2, th3, th4]
    thd = [w1, w2, w3, w4]

    gam = p["caster"]
    a_f = p["R"] * gam + p["e"]
    coeffs = [p[f"mf_a{i}"] for i in range(1, 9)]
    fy = [magic_formula(al[i], p["Fz"], coeffs, p["mf_C"], p[f"mu{i + 1}"]) for i in range(4)]
    mf = [
        p["M"] * stribeck_smoothed(thd[i], p["mu_k"], p["mu_s"], p["kappa"], p["sigma_r"])
        for i in range(4)
    ]

    def axle(j, ta, tb, wa, wb, ph, pd, fya, fyb, mfa, mfb, rod_pos, rod_vel):
        """Kingpin and roll accelerations of axle j; rod_* = longitudinal rod stretch."""
        I, J = p[f"I{j}"], p[f"J{j}"]
        G = p[f"i_k{j}"] * v / p["R"]
        h, B, lj = p[f"h{j}"], p[f"B{j}"], p[f"l{j}"]
        S = p["rho"] * p["R"] * h * gam + 0.5 * p["k_c"] * lj * B * (gam - p["f"])
        Kphi = 0.5 * p["k_c"] * B**2 + p["k_n"] + 2.0 * p["rho"] * h**2
        kh, ch, cl = p[f"k_h{j}"], p[f"c_h{j}"], p[f"c_l{j}"]
        kz, cz, arm = p[f"k_z{j}"], p[f"c_z{j}"], p[f"a{j}"]
        rod = kz * rod_pos + cz * rod_vel
        dda = (a_f * fya - mfa - (cl * wa + kh * (ta - tb) + ch * (wa - wb) + G * pd + S * ph)) / I
        ddb = (
            a_f * fyb
            - mfb
            - (cl * wb + kh * (tb - ta) + ch * (wb - wa) + arm * rod + G * pd + S * ph)
        ) / I
        ddp = (-(fya + fyb) * h - (p["c_n"] * pd + Kphi * ph - G * (wa + wb))) / J
        return dda, ddb, ddp, rod

    z1_pos, z1_vel = p["r1"] * d1 + p["a1"] * th2, p["r1"] * dd1 + p["a1"] * w2
    z2_pos, z2_vel = p["r3"] * d3 + p["a2"] * th4, p["r3"] * dd3 + p["a2"] * w4
    a1dd, a2dd, p1dd, rod1 = axle(
        1, th1, th2, w1, w2, ph1, pd1, fy[0], fy[1], mf[0], mf[1], z1_pos, z1_vel
    )
    a3dd, a4dd, p2dd, rod2 = axle(
        2, th3, th4, w3, w4, ph2, pd2, fy[2], fy[3], mf[2], mf[3], z2_pos, z2_vel
    )

    g1, g2, g3, r1, r2, r3 = (p[k] for k in ("g1", "g2", "g3", "r1", "r2", "r3"))
    t1 = p["k_t1"] * (g1 * d1 - r2 * d2) + p["c_t1"] * (g1 * dd1 - r2 * dd2)  # rod 1 force
    t2 = p["k_t2"] * (g2 * d2 - g3 * d3) + p["c_t2"] * (g2 * dd2 - g3 * dd3)  # rod 2 force
    d1dd = -(p["c_t"] * dd1 + p["k_t"] * d1 + g1 * t1 + r1 * rod1) / p["Ic1"]
    d2dd = -(-r2 * t1 + g2 * t2) / p["Ic2"]
    d3dd = -(-g3 * t2 + r3 * rod2) / p["Ic3"]

    sig = p["sigma"]
    ald = [-(v / sig) * (al[i] + th[i]) + (p["e_c"] / sig) * thd[i] for i in range(4)]
    q_rates = [w1, w2, pd1, w3, w4, pd2, dd1, dd2, dd3]
    return [*q_rates, a1dd, a2dd, p1dd, a3dd, a4dd, p2dd, d1dd, d2dd, d3dd, *ald]


def outputs(x, p, v, xdot):
    """Recorded signals: the four kingpin angles (rad)."""
    return [x[0], x[1], x[3], x[4]]


#: State bound (rad) of the kingpin and slip angles.
_ANGLE = math.pi / 2


def excitation(amplitude: float, ps: ParamSet) -> np.ndarray:
    """Spec decision 9: θ1 = θ2 = θ3 = θ4 = A (rad), every other state zero."""
    x0 = np.zeros(len(STATES))
    x0[[0, 1, 3, 4]] = amplitude
    return x0


MODEL = Model(
    name="dual_axle_9dof",
    title="9-DOF dual-axle steering mechanism",
    description=(
        "Dual-axle (two steered axles) steering mechanism of a heavy truck with rockers, "
        "transition and longitudinal rods, axle roll, tyre relaxation, adhesion-modified "
        "magic formula and smoothed Stribeck kingpin friction."
    ),
    params=PARAMS,
    state_names=STATES,
    equations=equations,
    output_names=("theta1", "theta2", "theta3", "theta4"),
    outputs=outputs,
    wheels=("theta1", "theta2", "theta3", "theta4"),
    axles={"axle1": ("theta1", "theta2"), "axle2": ("theta3", "theta4")},
    adhesion_params=("mu1", "mu2", "mu3", "mu4"),
    excitation=excitation,
    friction_params=("M",),
    design_variables=("caster", "k_t1", "k_t2"),
    design_bounds={"caster_deg": (0.5, 4.0), "k_t1": (1.0e5, 1.5e6), "k_t2": (1.0e5, 1.5e6)},
    caster_param="caster",
    # paper_fit: the kingpin friction amplitude fitted to the dual-axle paper's tables
    # (bench/paper_fit.py: two-stage fit, full chi2 minimised along M; README "The paper's
    # tables"). The defaults stay the spec's hand calibration.
    presets={"sample_truck": {}, "paper_fit": {"M": 49.73}},
    # kingpin angles, axle roll (rad), rockers (rad), rates (rad/s), slip angles (rad)
    state_bounds=(_ANGLE, _ANGLE, 1.0, _ANGLE, _ANGLE, 1.0, 10.0, 10.0, 10.0)
    + (1e3,) * 9
    + (_ANGLE,) * 4,
    output_units={k: "rad" for k in ("theta1", "theta2", "theta3", "theta4")},
)
