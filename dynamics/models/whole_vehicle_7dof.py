"""7-DOF whole-vehicle shimmy model (spec: whole_vehicle_7dof.md).

Front-wheel shimmy of a light truck with a split steering linkage (pitman arm, idler arm, relay
rod, two tie rods, recirculating-ball gear), coupled to the lateral, yaw and roll motion of the
vehicle. State (16, SI units)::

    x = [theta_L, theta_R, delta_s, delta_r, phi,
         theta_L', theta_R', delta_s', delta_r', phi',
         v_y, r, alpha_L, alpha_R, a_fL, a_fR]

The first 14 are the spec's state vector; ``a_fL, a_fR`` are the filtered kingpin accelerations
(rad/s^2) of the hysteretic friction option, always carried and fed back only when
``friction_law`` selects that law.

Interpretation decisions (where the spec leaves room):

1. Tyre-force switch: for v <= 0.5 m/s *all* lateral tyre forces (front and rear) are zero, not
   only the rear ones (spec 7.2 "at v = 0 the tyre forces are switched off"); the front slip
   states still follow their relaxation equation but feed nothing back. The rear slip uses
   ``max(v, 0.5)`` in the denominator so no division by zero appears in either branch.
2. Load transfer is switched off by its physical parameters ``K_phif = C_phif = h_rf = 0``
   (then DeltaF_z = 0); no separate switch parameter exists.
3. Lift-off guard: F_y = 0 when F_z < 10 N; the magic formula is evaluated at max(F_z, 10 N) so
   no inf/NaN is formed even in the discarded branch or its derivatives. The
   kingpin moment of the vertical load M_z uses F_z unclipped, as written in section 6.
4. ``friction_law``: values < 0.5 select the smoothed Stribeck law (default 0), values >= 0.5
   the hysteretic law of 7.5 (use 1); one compiled function serves both via ``if_else``.
5. Rear magic-formula set: identical to the front set except ``a3`` (parameter ``mf_a3_rear``,
   default 1186 = +10 %), as section 9 states; shape factor C is shared.
6. Adhesion: three parameters ``mu_fl``, ``mu_fr`` (front left/right wheels) and ``mu_r`` (rear
   axle, both rear tyres); ``adhesion_params`` lists all three so one CLI value sets all.
   Default mu = 1, which leaves the magic formula unchanged.
7. c_1 and c_2 use the caster and kingpin inclination in rad (small angles) as written in
   section 5; t_m = R sin(gamma) keeps the sine. The gravitational acceleration ``g`` is a
   parameter (group "inertia", narrow range) because section 9 lists it.
8. The equations use the prototype's simplifications cos(eta phi) = 1 and sin(phi) = phi
   (section 6).
9. :func:`energy` returns T2 + U: the spec's T without the gyroscopic term, which is linear in
   the rates, does no work and drops out of the energy (Jacobi) integral; at v = 0 it is zero,
   so there E = T + U exactly. The lateral velocity is Y' = v_y + v psi.
10. Linearisation uses the exact CasADi Jacobian instead of central differences. At x = 0 the
    16x16 Jacobian is block-triangular in the memory states (eigenvalue -1/tau_f, double), so
    its other eigenvalues are those of the spec's 14x14 block.
11. "max Re(lambda) = -1.14 1/s" with friction included (10.2) is read as the maximum over a
    scan from 2 km/h: it is attained at the lowest speed by a slow real body mode whose decay
    rate grows with v; at 30-200 km/h the margin is about -2.4 to -4.7 1/s.
12. State bounds (divergence detection of the simulator) are this module's choice: kingpin and
    slip angles pi/2, linkage angles 3 rad, roll 1 rad, rates 1e3 rad/s, v_y 50 m/s,
    r 20 rad/s, memory states 1e7 rad/s^2.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ..laws import MAGIC_FORMULA_SHAPE, hysteretic, magic_formula, stribeck_smoothed
from ..model import Model, VehiclePathStates
from ..params import ParamSet, ParamSpec, param_table

__all__ = [
    "MODEL",
    "PARAMS",
    "STATES",
    "derived",
    "dissipation_power",
    "energy",
    "equations",
]


#: Lift-off guard (N): no lateral force below this vertical load.
FZ_MIN = 10.0
#: Speed (m/s) below which the lateral tyre forces are switched off.
V_TYRE = 0.5


PARAMS: tuple[ParamSpec, ...] = (
    param_table(
        """
    # name unit default lo hi symbol description (deg: values in degrees, SI rad)
    [inertia]
    m            kg        1900   100   1e5  -    total vehicle mass
    m_s          kg        1650   10    1e5  -    sprung mass (keep m·I_x > (m_s·h_s)²)
    I_z          kg·m²     3500   10    1e6  -    vehicle yaw inertia
    I_x          kg·m²     960    1     1e6  -    sprung roll inertia about the roll axis
    I_k          kg·m²     1.5    0.01  100  -    wheel/knuckle inertia about the kingpin
    i_k          kg·m²     1.2    0     100  -    front wheel spin inertia
    I_s          kg·m²     0.4    1e-3  100  -    steering assembly inertia (sector shaft)
    I_r          kg·m²     0.08   1e-3  100  -    rocker (idler arm) inertia
    g            m/s²      9.81   9.7   9.9  -    gravitational acceleration
    [stiffness]
    K_phi        N·m/rad   1.1e5  1e3   1e7  K_φ  total roll stiffness
    K_phif       N·m/rad   66000  0     1e7  K_φf front share of roll stiffness
    k_tr         N/m       1e6    1e3   1e9  -    tie rod stiffness (each)
    k_m          N/m       2e6    1e3   1e9  -    relay rod stiffness
    k_s          N·m/rad   13000  500   5e5  -    gear/torsion bar/column stiffness at the
        sector shaft (design variable)
    k_r          N·m/rad   500    0     1e6  -    idler-arm bush torsional stiffness
    [damping]
    C_phi        N·m·s/rad 5e3    0     1e6  C_φ  total roll damping
    C_phif       N·m·s/rad 3e3    0     1e6  C_φf front share of roll damping
    c_k          N·m·s/rad 27     0     1e4  -    equivalent viscous kingpin damping
        (design variable)
    c_tr         N·s/m     100    0     1e6  -    tie rod damping (each)
    c_m          N·s/m     100    0     1e6  -    relay rod damping
    c_s          N·m·s/rad 15     0     1e5  -    steering assembly damping
    c_r          N·m·s/rad 2      0     1e5  -    idler-arm bush damping
    [geometry]
    a            m         1.25   0.2   10   -    CG to front axle
    b            m         1.75   0.2   10   -    CG to rear axle
    h_s          m         0.5    0     3    -    sprung CG height above the roll axis
    B_f          m         1.55   0.5   4    -    front track
    h_rf         m         0.08   -0.3  1    -    front roll centre height
    R            m         0.34   0.1   2    -    loaded tyre radius
    caster       deg       5      0     15   γ    kingpin caster angle γ (design variable)
    beta         deg       12     0     25   β    kingpin inclination angle β
    l_s          m         0.02   -0.15 0.15 -    scrub radius at the ground
    a_k          m         0.15   0.02  1    -    steering (knuckle) arm length
    r_s          m         0.18   0.02  1    -    pitman arm length
    r_r          m         0.18   0.02  1    -    idler arm length
    eta          -         0.7    0     2    η    wheel camber per unit body roll
    eps_f        rad/rad   -0.05  -0.5  0.5  ε_f  front roll steer
    eps_r        rad/rad   0.05   -0.5  0.5  ε_r  rear roll steer
    [tyre]
    k_t          N/m       2.5e5  1e4   1e7  -    tyre radial stiffness
    sigma        m         0.6    0.05  5    σ    lateral relaxation length
    a_c          m         0.09   0     0.5  -    half contact length
    t_p          m         0.03   0     0.3  -    pneumatic trail (constant)
    mf_a1        -         -22.1  -1e3  1e3  -    magic formula a1 (Fz in kN, α in deg)
    mf_a2        -         1011   1     1e4  -    magic formula a2
    mf_a3        -         1078   1     1e4  -    magic formula a3, front tyres
    mf_a3_rear   -         1186   1     1e4  -    magic formula a3, rear tyres
    """
    )
    + MAGIC_FORMULA_SHAPE
    + param_table(
        """
    [adhesion]
    mu_fl        -         1      0.1   1.2  μ_fl road adhesion, front left wheel
    mu_fr        -         1      0.1   1.2  μ_fr road adhesion, front right wheel
    mu_r         -         1      0.1   1.2  μ_r  road adhesion, rear axle
    [friction]
    M            N·m       1.5    0     1e4  -    kingpin friction torque amplitude (tuned)
    friction_law -         0      0     1    -    kingpin friction law:
        0 smoothed Stribeck, 1 hysteretic
    mu_k         -         0.3    0.01  2    μ_k  kinetic friction coefficient
    mu_s         -         0.5    0.01  2    μ_s  static friction coefficient (Stribeck)
    kappa        s/rad     4.6    0     1e3  κ    Stribeck decay rate
    sigma_r      s/rad     50     0.1   1e4  σ_r  tanh smoothing slope
    mu_sa        -         0.5    0.01  2    μ_sa hysteretic: accelerating-branch peak
    mu_sd        -         0.38   0.01  2    μ_sd hysteretic: decelerating-branch peak
    v_a          rad/s     0.217  1e-3  100  -    hysteretic: accelerating decay rate
    v_d          rad/s     0.08   1e-3  100  -    hysteretic: decelerating decay rate
    eps_h        rad²/s³   0.05   1e-6  1e3  ε_h  hysteretic: branch-switch smoothing
    tau_f        s         2e-3   5e-4  1    τ_f  hysteretic: acceleration filter time constant
    """
    )
)

STATES: tuple[str, ...] = tuple(
    """theta_L theta_R delta_s delta_r phi theta_L_dot theta_R_dot delta_s_dot delta_r_dot phi_dot
    v_y r alpha_L alpha_R a_fL a_fR""".split()
)

OUTPUTS: tuple[str, ...] = ("theta_L", "theta_R", "r", "v_y", "phi", "a_y")
OUTPUT_UNITS: dict[str, str] = {
    "theta_L": "rad",
    "theta_R": "rad",
    "r": "rad/s",
    "v_y": "m/s",
    "phi": "rad",
    "a_y": "m/s²",
}

_FRONT = ("mf_a1", "mf_a2", "mf_a3", "mf_a4", "mf_a5", "mf_a6", "mf_a7", "mf_a8")
_REAR = ("mf_a1", "mf_a2", "mf_a3_rear", "mf_a4", "mf_a5", "mf_a6", "mf_a7", "mf_a8")


def derived(p, sin=ca.sin) -> dict:
    """Derived quantities of sections 5, 7 and 9 from parameters ``p`` (SX or float).

    t_m = R sin(γ) caster trail (m); t_a = t_m + t_p force lever (m); l_k = a_c − t_m (m);
    F_z0, F_zr static front/rear wheel loads (N); c_1, c_2 jacking levers (m).
    """
    t_m = p["R"] * sin(p["caster"])
    wb = p["a"] + p["b"]
    return {
        "t_m": t_m,
        "t_a": t_m + p["t_p"],
        "l_k": p["a_c"] - t_m,
        "F_z0": p["m"] * p["g"] * p["b"] / (2.0 * wb),
        "F_zr": p["m"] * p["g"] * p["a"] / (2.0 * wb),
        "c_1": p["caster"] * p["l_s"] + p["beta"] * t_m,
        "c_2": p["beta"] * p["l_s"] - p["caster"] * t_m,
    }


def _lateral_force(alpha, fz, p, names, mu, on):
    """Magic-formula force (N) with lift-off guard and the speed switch ``on`` (0/1)."""
    coeffs = [p[k] for k in names]
    f = magic_formula(alpha, ca.fmax(fz, FZ_MIN), coeffs, p["mf_C"], mu)
    return on * ca.if_else(fz < FZ_MIN, 0.0, f)


def equations(x, p, v):
    """Right-hand side (16 rates, SI) of sections 6-7, accelerations by block elimination."""
    thL, thR, ds, dr, phi = (x[i] for i in range(5))
    wL, wR, wds, wdr, wphi = (x[5 + i] for i in range(5))
    vy, r, alL, alR, afL, afR = (x[10 + i] for i in range(6))
    d = derived(p)
    t_a, l_k, fz0, fzr, c1, c2 = (d[k] for k in ("t_a", "l_k", "F_z0", "F_zr", "c_1", "c_2"))
    a, b, a_k, r_s, r_r = p["a"], p["b"], p["a_k"], p["r_s"], p["r_r"]
    H = p["i_k"] * v / p["R"]

    # link forces (N)
    f_L = p["k_tr"] * (a_k * thL - r_s * ds) + p["c_tr"] * (a_k * wL - r_s * wds)
    f_R = p["k_tr"] * (a_k * thR - r_r * dr) + p["c_tr"] * (a_k * wR - r_r * wdr)
    f_m = p["k_m"] * (r_s * ds - r_r * dr) + p["c_m"] * (r_s * wds - r_r * wdr)

    # vertical loads with one explicit fixed-point step for the geometric transfer (7.3)
    on = ca.if_else(v > V_TYRE, 1.0, 0.0)
    zeta_L = c1 * ca.sin(thL) + c2 * (1.0 - ca.cos(thL))
    zeta_R = -c1 * ca.sin(thR) + c2 * (1.0 - ca.cos(thR))
    dfz_el = (p["K_phif"] * phi + p["C_phif"] * wphi) / p["B_f"]
    fyL1 = _lateral_force(alL, fz0 - dfz_el + p["k_t"] * zeta_L, p, _FRONT, p["mu_fl"], on)
    fyR1 = _lateral_force(alR, fz0 + dfz_el + p["k_t"] * zeta_R, p, _FRONT, p["mu_fr"], on)
    dfz = dfz_el + p["h_rf"] * (fyL1 + fyR1) / p["B_f"]
    fzL = fz0 - dfz + p["k_t"] * zeta_L
    fzR = fz0 + dfz + p["k_t"] * zeta_R
    fyL = _lateral_force(alL, fzL, p, _FRONT, p["mu_fl"], on)
    fyR = _lateral_force(alR, fzR, p, _FRONT, p["mu_fr"], on)
    alpha_r = (b * r - vy) / ca.fmax(v, V_TYRE) + p["eps_r"] * phi
    fyr = 2.0 * _lateral_force(alpha_r, fzr, p, _REAR, p["mu_r"], on)

    # kingpin moments of the vertical load (N·m)
    mzL = -c1 * (fzL * ca.cos(thL) - fz0) - c2 * fzL * ca.sin(thL)
    mzR = c1 * (fzR * ca.cos(thR) - fz0) - c2 * fzR * ca.sin(thR)

    # kingpin dry friction (N·m), law selected by friction_law
    hyst = p["friction_law"] > 0.5

    def mu_f(w, af):
        mu_str = stribeck_smoothed(w, p["mu_k"], p["mu_s"], p["kappa"], p["sigma_r"])
        mu_hys = hysteretic(
            w, af, p["mu_k"], p["mu_sa"], p["mu_sd"], p["v_a"], p["v_d"], p["sigma_r"], p["eps_h"]
        )
        return ca.if_else(hyst, mu_hys, mu_str)

    mfL = p["M"] * mu_f(wL, afL)
    mfR = p["M"] * mu_f(wR, afR)

    # generalised right-hand sides (all but the mass-matrix terms); cos(eta phi) = 1
    gyro = p["eta"] * H
    q1 = -t_a * fyL + mzL - mfL - p["c_k"] * wL - a_k * f_L - gyro * wphi
    q2 = -t_a * fyR + mzR - mfR - p["c_k"] * wR - a_k * f_R - gyro * wphi
    q3 = -(p["c_s"] * wds + p["k_s"] * ds - r_s * f_L + r_s * f_m)
    q4 = -(p["c_r"] * wdr + p["k_r"] * dr - r_r * f_R - r_r * f_m)
    q5 = fyL + fyR + fyr
    q6 = a * (fyL + fyR) - b * fyr
    mh = p["m_s"] * p["h_s"]
    q7 = -(p["C_phi"] * wphi + p["K_phi"] * phi - mh * p["g"] * phi - gyro * (wL + wR))

    # constant mass matrix, closed-form block solution
    # kingpins + yaw: I_k(θ'' + r') = q1,2; I_k(θL'' + θR'') + (I_z + 2 I_k) r' = q6
    rdot = (q6 - q1 - q2) / p["I_z"]
    thLdd = q1 / p["I_k"] - rdot
    thRdd = q2 / p["I_k"] - rdot
    dsdd = q3 / p["I_s"]
    drdd = q4 / p["I_r"]
    # lateral + roll: [[m, -mh], [-mh, I_x]] [Y'', φ''] = [q5, q7]
    det = p["m"] * p["I_x"] - mh**2
    ydd = (p["I_x"] * q5 + mh * q7) / det
    phidd = (mh * q5 + p["m"] * q7) / det
    vydot = ydd - v * r

    # front slip relaxation (7.1) and hysteresis memory states (7.5)
    sig = p["sigma"]
    front_vel = vy + a * r
    alLd = (v * (thL + p["eps_f"] * phi) - l_k * wL - front_vel - v * alL) / sig
    alRd = (v * (thR + p["eps_f"] * phi) - l_k * wR - front_vel - v * alR) / sig
    afLd = (thLdd - afL) / p["tau_f"]
    afRd = (thRdd - afR) / p["tau_f"]
    rates = [thLdd, thRdd, dsdd, drdd, phidd, vydot, rdot]
    return [wL, wR, wds, wdr, wphi, *rates, alLd, alRd, afLd, afRd]


def outputs(x, p, v, xdot):
    """Recorded signals: θ_L, θ_R (rad), r (rad/s), v_y (m/s), φ (rad), a_y = v_y' + v r."""
    return [x[0], x[1], x[11], x[10], x[4], xdot[10] + v * x[11]]


def excitation(amplitude: float, ps: ParamSet) -> np.ndarray:
    """Section 8: θ_L = θ_R = θ0 (rad), linkage consistent, all other states zero."""
    x0 = np.zeros(len(STATES))
    x0[0] = x0[1] = amplitude
    x0[2] = ps.values["a_k"] * amplitude / ps.values["r_s"]
    x0[3] = ps.values["a_k"] * amplitude / ps.values["r_r"]
    return x0


MODEL = Model(
    name="whole_vehicle_7dof",
    title="7-DOF whole-vehicle shimmy model",
    description=(
        "Front-wheel shimmy of a light truck (McPherson front, split linkage with idler arm "
        "and recirculating-ball gear) coupled to vehicle lateral, yaw and roll motion; "
        "relaxed front slip, algebraic rear slip, shimmy-dependent front loads with roll "
        "load transfer, reduced magic formula and kingpin dry friction (smoothed Stribeck "
        "or hysteretic)."
    ),
    params=PARAMS,
    state_names=STATES,
    equations=equations,
    output_names=OUTPUTS,
    outputs=outputs,
    wheels=("theta_L", "theta_R"),
    axles={"front": ("theta_L", "theta_R")},
    adhesion_params=("mu_fl", "mu_fr", "mu_r"),
    excitation=excitation,
    friction_params=("M",),
    design_variables=("caster", "k_s", "c_k"),
    # the reference vehicle's nominal ±50 % (the optimizer's generic box before it was declared)
    design_bounds={"caster_deg": (2.5, 7.5), "k_s": (6500.0, 19500.0), "c_k": (13.5, 40.5)},
    caster_param="caster",
    presets={"reference_light_truck": {}},
    # decision 12: kingpin, linkage (rad), roll (rad), rates (rad/s), v_y (m/s), r (rad/s),
    # slip angles (rad), memory states (rad/s²)
    state_bounds=(math.pi / 2, math.pi / 2, 3.0, 3.0, 1.0, *(1e3,) * 5, 50.0, 20.0)
    + (math.pi / 2, math.pi / 2, 1e7, 1e7),
    output_units=OUTPUT_UNITS,
    amplitude_measure="half_p2p",
    vehicle_path=VehiclePathStates(lateral_velocity="v_y", yaw_rate="r"),
)


# ------------------------------------------------------------------ energy (section 5, numeric)
def _np_params(ps: ParamSet) -> dict[str, float]:
    return dict(ps.values)


def _cols(x: np.ndarray) -> list[np.ndarray]:
    x = np.atleast_2d(np.asarray(x, dtype=float))
    return [x[:, i] for i in range(x.shape[1])]


def energy(x: np.ndarray, ps: ParamSet, v: float = 0.0, psi: np.ndarray | float = 0.0):
    """Energy T2 + U (J) of states ``x`` (k, 16), from the formulas of section 5.

    T2 is the spec's kinetic energy without the gyroscopic term (linear in the rates, does no
    work; zero at v = 0). Y' = v_y + v psi, psi (rad) being the yaw angle. Returns (k,).
    """
    p = _np_params(ps)
    thL, thR, ds, dr, phi, wL, wR, wds, wdr, wphi, vy, r = _cols(x)[:12]
    yd = vy + v * np.asarray(psi)
    T = (
        0.5 * p["I_k"] * ((wL + r) ** 2 + (wR + r) ** 2)
        + 0.5 * p["I_s"] * wds**2
        + 0.5 * p["I_r"] * wdr**2
        + 0.5 * p["m"] * yd**2
        - p["m_s"] * p["h_s"] * yd * wphi
        + 0.5 * p["I_x"] * wphi**2
        + 0.5 * p["I_z"] * r**2
    )
    # section 5 levers and static load, written out here (not shared with the equations)
    t_m = p["R"] * math.sin(p["caster"])
    c1 = p["caster"] * p["l_s"] + p["beta"] * t_m
    c2 = p["beta"] * p["l_s"] - p["caster"] * t_m
    fz0 = p["m"] * p["g"] * p["b"] / (2.0 * (p["a"] + p["b"]))
    zL = c1 * np.sin(thL) + c2 * (1.0 - np.cos(thL))
    zR = -c1 * np.sin(thR) + c2 * (1.0 - np.cos(thR))
    U = (
        0.5 * p["k_tr"] * (p["a_k"] * thL - p["r_s"] * ds) ** 2
        + 0.5 * p["k_tr"] * (p["a_k"] * thR - p["r_r"] * dr) ** 2
        + 0.5 * p["k_m"] * (p["r_s"] * ds - p["r_r"] * dr) ** 2
        + 0.5 * p["k_s"] * ds**2
        + 0.5 * p["k_r"] * dr**2
        + 0.5 * p["K_phi"] * phi**2
        - p["m_s"] * p["g"] * p["h_s"] * (1.0 - np.cos(phi))
        + 0.5 * p["k_t"] * (zL**2 + zR**2)
        + fz0 * (zL + zR)
        - fz0 * c1 * (thL - thR)
    )
    return T + U


def _friction_coefficient(w: np.ndarray, af: np.ndarray, p: dict[str, float]) -> np.ndarray:
    """Kingpin friction coefficient of section 7.5 (numpy), law chosen by ``friction_law``."""
    if p["friction_law"] < 0.5:
        return (
            p["mu_k"]
            * (1.0 + (p["mu_s"] / p["mu_k"] - 1.0) * np.exp(-p["kappa"] * np.abs(w)))
            * np.tanh(p["sigma_r"] * w)
        )
    mu_a = p["mu_k"] + (p["mu_sa"] - p["mu_k"]) * np.exp(-np.abs(w) / p["v_a"])
    mu_d = p["mu_k"] + (p["mu_sd"] - p["mu_k"]) * np.exp(-np.abs(w) / p["v_d"])
    W = 0.5 * (1.0 + np.tanh(w * af / p["eps_h"]))
    return np.tanh(p["sigma_r"] * w) * (W * mu_a + (1.0 - W) * mu_d)


def dissipation_power(x: np.ndarray, ps: ParamSet) -> tuple[np.ndarray, np.ndarray]:
    """(2D, friction power) in W for states ``x`` (k, 16); D is the spec's Rayleigh function.

    Friction power = Σ M_fi θ_i' >= 0 with M_fi = M μ(θ_i'[, a_fi]).
    """
    p = _np_params(ps)
    c = _cols(x)
    wL, wR, wds, wdr, wphi = c[5:10]
    afL, afR = c[14], c[15]
    two_d = (
        p["c_k"] * (wL**2 + wR**2)
        + p["c_tr"]
        * ((p["a_k"] * wL - p["r_s"] * wds) ** 2 + (p["a_k"] * wR - p["r_r"] * wdr) ** 2)
        + p["c_m"] * (p["r_s"] * wds - p["r_r"] * wdr) ** 2
        + p["c_s"] * wds**2
        + p["c_r"] * wdr**2
        + p["C_phi"] * wphi**2
    )
    pf = p["M"] * (_friction_coefficient(wL, afL, p) * wL + _friction_coefficient(wR, afR, p) * wR)
    return two_d, pf
