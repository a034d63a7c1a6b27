"""Physics checks of the 7-DOF whole-vehicle model against its spec (whole_vehicle_7dof.md).

Reference numbers are the spec's (sections 9 and 10); the independent checks (energy, Lagrange
derivation with sympy, tyre/friction laws) are re-derived here from the spec's formulas.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy.optimize import brentq

from dynamics import KMH, get_model
from dynamics.continuation import continue_cycles
from dynamics.laws import hysteretic, magic_formula
from dynamics.linear import (
    eigenvalues,
    find_hopf_points,
    small_cycle_amplitude,
    spectral_abscissa,
)
from dynamics.orbits import find_orbit
from dynamics.simulate import simulate, steady_state, trajectory
from dynamics.sweep import run_sweep
from dynamics.vehicle_path import plot_serpentine, serpentine_path
from tests.support.finite_differences import fd_jacobian

RNG = np.random.default_rng(20240607)
DEG = math.pi / 180.0
FRONT_MF = (-22.1, 1011.0, 1078.0, 1.82, 0.208, 0.0, -0.354, 0.707)


@pytest.fixture(scope="module")
def wv():
    return get_model("whole_vehicle_7dof")


# ------------------------------------------------------------------ independent spec formulas
def _spec_derived(p: dict) -> dict:
    """Section 5/7/9 derived quantities (independent transcription)."""
    t_m = p["R"] * math.sin(p["caster"])
    return {
        "t_m": t_m,
        "t_a": t_m + p["t_p"],
        "l_k": p["a_c"] - t_m,
        "F_z0": p["m"] * p["g"] * p["b"] / (2 * (p["a"] + p["b"])),
        "F_zr": p["m"] * p["g"] * p["a"] / (2 * (p["a"] + p["b"])),
        "c_1": p["caster"] * p["l_s"] + p["beta"] * t_m,
        "c_2": p["beta"] * p["l_s"] - p["caster"] * t_m,
    }


def _mf_np(alpha, fz_n, coeffs, c=1.3, mu=1.0):
    """Reduced magic formula of 7.4 with the adhesion modification (numpy, F in N)."""
    a1, a2, a3, a4, a5, a6, a7, a8 = coeffs
    fz = np.asarray(fz_n) / 1000.0
    d = a1 * fz**2 + a2 * fz
    bcd = a3 * np.sin(a4 * np.arctan(a5 * fz))
    b = bcd / (c * d)
    e = a6 * fz**2 + a7 * fz + a8
    b, c, d = (2 - mu) * b, (5 - mu) / 4 * c, mu * d
    x = np.degrees(alpha)
    return d * np.sin(c * np.arctan(b * (1 - e) * x + e * np.arctan(b * x)))


def _mu_friction(w, af, p):
    """Section 7.5 friction coefficient (numpy): Stribeck or hysteretic."""
    if p["friction_law"] < 0.5:
        return (
            p["mu_k"]
            * (1 + (p["mu_s"] / p["mu_k"] - 1) * np.exp(-p["kappa"] * abs(w)))
            * np.tanh(p["sigma_r"] * w)
        )
    mu_a = p["mu_k"] + (p["mu_sa"] - p["mu_k"]) * np.exp(-abs(w) / p["v_a"])
    mu_d = p["mu_k"] + (p["mu_sd"] - p["mu_k"]) * np.exp(-abs(w) / p["v_d"])
    W = 0.5 * (1 + np.tanh(w * af / p["eps_h"]))
    return np.tanh(p["sigma_r"] * w) * (W * mu_a + (1 - W) * mu_d)


def _forces(x, p, v):
    """Section 7 forces: F_yL, F_yR, F_yr (N), ΔF_z (N), M_fL, M_fR (N·m)."""
    d = _spec_derived(p)
    thL, thR, phi, wL, wR, wphi, vy, r, alL, alR, afL, afR = x[
        [0, 1, 4, 5, 6, 9, 10, 11, 12, 13, 14, 15]
    ]
    zL = d["c_1"] * math.sin(thL) + d["c_2"] * (1 - math.cos(thL))
    zR = -d["c_1"] * math.sin(thR) + d["c_2"] * (1 - math.cos(thR))
    rear = list(FRONT_MF)
    rear[2] = p["mf_a3_rear"]
    on = 1.0 if v > 0.5 else 0.0

    def fy(alpha, fz, coeffs, mu):
        return 0.0 if fz < 10 else on * float(_mf_np(alpha, fz, coeffs, p["mf_C"], mu))

    d_el = (p["K_phif"] * phi + p["C_phif"] * wphi) / p["B_f"]
    f1L = fy(alL, d["F_z0"] - d_el + p["k_t"] * zL, FRONT_MF, p["mu_fl"])
    f1R = fy(alR, d["F_z0"] + d_el + p["k_t"] * zR, FRONT_MF, p["mu_fr"])
    dfz = d_el + p["h_rf"] * (f1L + f1R) / p["B_f"]
    fyL = fy(alL, d["F_z0"] - dfz + p["k_t"] * zL, FRONT_MF, p["mu_fl"])
    fyR = fy(alR, d["F_z0"] + dfz + p["k_t"] * zR, FRONT_MF, p["mu_fr"])
    alpha_r = (p["b"] * r - vy) / v + p["eps_r"] * phi
    fyr = 2 * fy(alpha_r, d["F_zr"], rear, p["mu_r"])
    mfL = p["M"] * _mu_friction(wL, afL, p)
    mfR = p["M"] * _mu_friction(wR, afR, p)
    return fyL, fyR, fyr, dfz, mfL, mfR


# ------------------------------------------------------------------ metadata and parameters
SPEC_TABLE = {  # section 9, SI (angles in rad)
    "m": 1900,
    "m_s": 1650,
    "a": 1.25,
    "b": 1.75,
    "I_z": 3500,
    "I_x": 960,
    "h_s": 0.50,
    "B_f": 1.55,
    "h_rf": 0.08,
    "K_phi": 1.1e5,
    "K_phif": 6.6e4,
    "C_phif": 3000,
    "C_phi": 5000,
    "g": 9.81,
    "I_k": 1.5,
    "i_k": 1.2,
    "R": 0.34,
    "caster": 5 * DEG,
    "beta": 12 * DEG,
    "l_s": 0.02,
    "t_p": 0.03,
    "c_k": 27,
    "eta": 0.7,
    "eps_f": -0.05,
    "eps_r": 0.05,
    "a_k": 0.15,
    "r_s": 0.18,
    "r_r": 0.18,
    "I_s": 0.40,
    "I_r": 0.08,
    "k_tr": 1.0e6,
    "c_tr": 100,
    "k_m": 2.0e6,
    "c_m": 100,
    "k_s": 13000,
    "c_s": 15,
    "k_r": 500,
    "c_r": 2,
    "k_t": 2.5e5,
    "sigma": 0.6,
    "a_c": 0.09,
    "M": 1.5,
    "mu_k": 0.3,
    "mu_s": 0.5,
    "kappa": 4.6,
    "sigma_r": 50,
    "mu_sa": 0.5,
    "mu_sd": 0.38,
    "v_a": 0.217,
    "v_d": 0.08,
    "eps_h": 0.05,
    "tau_f": 2e-3,
    "mf_a1": -22.1,
    "mf_a2": 1011,
    "mf_a3": 1078,
    "mf_a4": 1.82,
    "mf_a5": 0.208,
    "mf_a6": 0.0,
    "mf_a7": -0.354,
    "mf_a8": 0.707,
    "mf_C": 1.3,
    "mf_a3_rear": 1186,
    "mu_fl": 1.0,
    "mu_fr": 1.0,
    "mu_r": 1.0,
    "friction_law": 0.0,
}


def test_metadata_and_parameter_table(wv):
    assert wv.nx == 16 and wv.state_names[:2] == ("theta_L", "theta_R")
    assert wv.output_names == ("theta_L", "theta_R", "r", "v_y", "phi", "a_y")
    assert wv.output_units["a_y"] == "m/s²" and wv.output_units["r"] == "rad/s"
    assert wv.axles == {"front": ("theta_L", "theta_R")}
    assert wv.amplitude_measure == "half_p2p"
    assert wv.design_variables == ("caster", "k_s", "c_k")
    assert "reference_light_truck" in wv.presets
    ps = wv.param_set(preset="reference_light_truck")
    assert {s.name for s in wv.params} == set(SPEC_TABLE)
    for name, value in SPEC_TABLE.items():
        assert ps.values[name] == pytest.approx(value, rel=1e-12, abs=1e-15), name
    assert ps["caster_deg"] == pytest.approx(5.0) and ps["beta_deg"] == pytest.approx(12.0)
    assert {s.group for s in wv.params} <= {
        "inertia",
        "stiffness",
        "damping",
        "tyre",
        "friction",
        "geometry",
        "adhesion",
    }
    # derived quantities quoted in section 9
    d = _spec_derived(ps.values)
    assert d["t_a"] == pytest.approx(0.0596, abs=1e-4)
    assert d["l_k"] == pytest.approx(0.060, abs=1e-3)
    assert d["F_z0"] == pytest.approx(5436, abs=1) and d["F_zr"] == pytest.approx(3883, abs=1)
    # one μ for all wheels
    p2 = wv.with_adhesion(ps, 0.6)
    assert [p2.values[k] for k in ("mu_fl", "mu_fr", "mu_r")] == [0.6] * 3


def test_excitation_is_kinematically_consistent(wv):
    ps = wv.param_set({"r_r": 0.2})
    th0 = 10 * DEG
    x0 = wv.excite(th0, ps)
    p = ps.values
    assert x0[0] == x0[1] == th0
    assert p["a_k"] * x0[0] - p["r_s"] * x0[2] == pytest.approx(0, abs=1e-15)  # left tie rod
    assert p["a_k"] * x0[1] - p["r_r"] * x0[3] == pytest.approx(0, abs=1e-15)  # right tie rod
    assert p["r_s"] * x0[2] - p["r_r"] * x0[3] == pytest.approx(0, abs=1e-15)  # relay rod
    assert np.all(x0[4:] == 0)


@pytest.mark.parametrize("law", [0.0, 1.0])
def test_straight_running_is_equilibrium(wv, law):
    for mu in (0.5, 1.0):
        ps = wv.with_adhesion(wv.param_set({"friction_law": law}), mu)
        for v_kmh in (0.0, 1.0, 2.0, 30.0, 100.0, 250.0):
            f = wv.rhs(np.zeros(wv.nx), wv.pvec(ps, v_kmh * KMH))
            assert np.max(np.abs(f)) == 0.0


def test_memory_states_inert_unless_hysteretic(wv):
    x = RNG.normal(scale=0.1, size=wv.nx)
    x2 = x.copy()
    x2[14:] += [50.0, -80.0]
    for law, inert in ((0.0, True), (1.0, False)):
        p = wv.pvec(wv.param_set({"friction_law": law, "M": 20.0}), 20.0)
        f1, f2 = wv.rhs(x, p), wv.rhs(x2, p)
        assert np.array_equal(f1[:14], f2[:14]) == inert


# ------------------------------------------------------------------ energy (section 10.1)
def _spec_mass_matrix(p: dict) -> np.ndarray:
    """The constant 7x7 mass matrix of section 6, rows/columns [θL, θR, δs, δr, Y, ψ, φ]."""
    Ik, mh = p["I_k"], p["m_s"] * p["h_s"]
    M = np.diag([Ik, Ik, p["I_s"], p["I_r"], p["m"], p["I_z"] + 2 * Ik, p["I_x"]])
    M[0, 5] = M[5, 0] = M[1, 5] = M[5, 1] = Ik
    M[4, 6] = M[6, 4] = -mh
    return M


def _spec_energy(xs: np.ndarray, p: dict) -> np.ndarray:
    """T + U (J) at v = 0 from the spec alone: T = ½ q̇ᵀ M q̇ with section 6's mass matrix (the
    gyroscopic term of section 5 vanishes with H = 0; Y' = v_y at v = 0), U as in section 5."""
    d = _spec_derived(p)
    thL, thR, ds, dr, phi = xs[:, 0], xs[:, 1], xs[:, 2], xs[:, 3], xs[:, 4]
    qd = xs[:, [5, 6, 7, 8, 10, 11, 9]]  # θL', θR', δs', δr', Y' = v_y, ψ' = r, φ'
    T = 0.5 * np.einsum("ki,ij,kj->k", qd, _spec_mass_matrix(p), qd)
    zL = d["c_1"] * np.sin(thL) + d["c_2"] * (1 - np.cos(thL))
    zR = -d["c_1"] * np.sin(thR) + d["c_2"] * (1 - np.cos(thR))
    U = (
        0.5
        * p["k_tr"]
        * ((p["a_k"] * thL - p["r_s"] * ds) ** 2 + (p["a_k"] * thR - p["r_r"] * dr) ** 2)
        + 0.5 * p["k_m"] * (p["r_s"] * ds - p["r_r"] * dr) ** 2
        + 0.5 * p["k_s"] * ds**2
        + 0.5 * p["k_r"] * dr**2
        + 0.5 * p["K_phi"] * phi**2
        - p["m_s"] * p["g"] * p["h_s"] * (1 - np.cos(phi))
        + sum(0.5 * p["k_t"] * z**2 + d["F_z0"] * z for z in (zL, zR))
        - d["F_z0"] * d["c_1"] * (thL - thR)
    )
    return T + U


def _spec_power(xs: np.ndarray, p: dict) -> tuple[np.ndarray, np.ndarray]:
    """(2D, friction power) in W: D the Rayleigh function of section 5, friction M μ(θ')·θ'."""
    wL, wR, wds, wdr, wphi = (xs[:, i] for i in range(5, 10))
    D = (
        0.5 * p["c_k"] * (wL**2 + wR**2)
        + 0.5
        * p["c_tr"]
        * ((p["a_k"] * wL - p["r_s"] * wds) ** 2 + (p["a_k"] * wR - p["r_r"] * wdr) ** 2)
        + 0.5 * p["c_m"] * (p["r_s"] * wds - p["r_r"] * wdr) ** 2
        + 0.5 * p["c_s"] * wds**2
        + 0.5 * p["c_r"] * wdr**2
        + 0.5 * p["C_phi"] * wphi**2
    )
    pf = p["M"] * sum(_mu_friction(xs[:, i], xs[:, 9 + i], p) * xs[:, i] for i in (5, 6))
    return 2 * D, pf


@pytest.mark.parametrize(
    "overrides", [{}, {"friction_law": 1.0, "M": 20.0}], ids=["stribeck", "hysteretic_M20"]
)
@pytest.mark.parametrize("momenta", [False, True], ids=["at_rest", "vy_r"])
def test_energy_balance_at_standstill(wv, overrides, momenta):
    """v = 0 (tyre forces off), load transfer off: T+U falls, dE/dt = -(2D + P_f).

    E, D and the friction power are written here from the spec (sections 5, 6, 7.5), not taken
    from the model module. Bound on the balance: the spec's 0.1 % (10.1), "limited by the
    finite-difference derivative of E"; np.gradient at dt = 1e-4 s is second order."""
    ps = wv.param_set({"K_phif": 0.0, "C_phif": 0.0, "h_rf": 0.0, **overrides})
    x0 = wv.excite(10 * DEG, ps)
    x0[wv.state_index("phi_dot")] = 0.05
    if momenta:
        x0[wv.state_index("v_y")], x0[wv.state_index("r")] = 0.1, 0.05
    dt = 1e-4
    t, xs, msg = trajectory(wv, x0, wv.pvec(ps, 0.0), 2.0, dt=dt, record_every=1)
    assert msg == "ok"
    E = _spec_energy(xs, ps.values)
    two_d, pf = _spec_power(xs, ps.values)
    assert pf.min() >= 0.0  # friction never feeds energy in
    assert np.diff(E).max() <= 1e-10 * E[0]  # never increases (round-off level)
    dEdt = np.gradient(E, t)
    P = two_d + pf
    rel = np.max(np.abs(dEdt + P)[1:-1]) / np.max(P)
    assert rel < 1e-3, rel
    assert E[-1] < 0.1 * E[0]  # most energy gone within 2 s ...
    # ... down to the floor of the conserved lateral and yaw momenta (T at rest)
    p = ps.values
    mh = p["m_s"] * p["h_s"]
    py = p["m"] * x0[10] - mh * x0[9]  # lateral momentum
    ppsi = (p["I_z"] + 2 * p["I_k"]) * x0[11] + p["I_k"] * (x0[5] + x0[6])  # yaw momentum
    floor = py**2 / (2 * p["m"]) + ppsi**2 / (2 * (p["I_z"] + 2 * p["I_k"]))
    assert E[-1] == pytest.approx(floor, rel=0.02)


# ------------------------------------------------------------------ Lagrange with sympy
_Q = ["thL", "thR", "ds", "dr", "Y", "psi", "phi"]
_PAR = [
    "I_k",
    "I_s",
    "I_r",
    "m",
    "m_s",
    "h_s",
    "I_x",
    "I_z",
    "k_tr",
    "k_m",
    "k_s",
    "k_r",
    "K_phi",
    "g",
    "k_t",
    "a_k",
    "r_s",
    "r_r",
    "c_k",
    "c_tr",
    "c_m",
    "c_s",
    "c_r",
    "C_phi",
    "eta",
    "a",
    "b",
]
_EXTRA = ["H", "t_a", "c_1", "c_2", "F_z0", "FyL", "FyR", "Fyr", "dFz", "MfL", "MfR"]


def _lagrange(simplified: bool):
    """Mass matrix and right-hand side from Lagrange's equations of section 5 (sympy)."""
    t = sp.Symbol("t")
    q = [sp.Function(n)(t) for n in _Q]
    qd = [sp.diff(qi, t) for qi in q]
    S = {n: sp.Symbol(n) for n in _PAR + _EXTRA}
    thL, thR, ds, dr, Y, psi, phi = q
    dthL, dthR, dds, ddr, dY, dpsi, dphi = qd
    s_gyro = S["eta"] * phi if simplified else sp.sin(S["eta"] * phi)
    grav = phi**2 / 2 if simplified else 1 - sp.cos(phi)
    T = (
        S["I_k"] / 2 * ((dthL + dpsi) ** 2 + (dthR + dpsi) ** 2)
        + S["H"] * s_gyro * (dthL + dthR)
        + S["I_s"] / 2 * dds**2
        + S["I_r"] / 2 * ddr**2
        + S["m"] / 2 * dY**2
        - S["m_s"] * S["h_s"] * dY * dphi
        + S["I_x"] / 2 * dphi**2
        + S["I_z"] / 2 * dpsi**2
    )
    zL = S["c_1"] * sp.sin(thL) + S["c_2"] * (1 - sp.cos(thL))
    zR = -S["c_1"] * sp.sin(thR) + S["c_2"] * (1 - sp.cos(thR))
    U = (
        S["k_tr"] / 2 * (S["a_k"] * thL - S["r_s"] * ds) ** 2
        + S["k_tr"] / 2 * (S["a_k"] * thR - S["r_r"] * dr) ** 2
        + S["k_m"] / 2 * (S["r_s"] * ds - S["r_r"] * dr) ** 2
        + S["k_s"] / 2 * ds**2
        + S["k_r"] / 2 * dr**2
        + S["K_phi"] / 2 * phi**2
        - S["m_s"] * S["g"] * S["h_s"] * grav
        + sum(S["k_t"] / 2 * z**2 + S["F_z0"] * z for z in (zL, zR))
        - S["F_z0"] * S["c_1"] * (thL - thR)
    )
    D = (
        S["c_k"] / 2 * (dthL**2 + dthR**2)
        + S["c_tr"]
        / 2
        * ((S["a_k"] * dthL - S["r_s"] * dds) ** 2 + (S["a_k"] * dthR - S["r_r"] * ddr) ** 2)
        + S["c_m"] / 2 * (S["r_s"] * dds - S["r_r"] * ddr) ** 2
        + S["c_s"] / 2 * dds**2
        + S["c_r"] / 2 * ddr**2
        + S["C_phi"] / 2 * dphi**2
    )
    FyL, FyR, Fyr, dFz = S["FyL"], S["FyR"], S["Fyr"], S["dFz"]
    Q = [
        -S["t_a"] * FyL - S["MfL"] + dFz * sp.diff(zL, thL),
        -S["t_a"] * FyR - S["MfR"] - dFz * sp.diff(zR, thR),
        0,
        0,
        FyL + FyR + Fyr,
        S["a"] * (FyL + FyR) - S["b"] * Fyr,
        0,
    ]
    eqs = [
        sp.diff(sp.diff(T, qd[i]), t)
        - sp.diff(T, q[i])
        + sp.diff(U, q[i])
        + sp.diff(D, qd[i])
        - Q[i]
        for i in range(7)
    ]
    qs = sp.symbols(" ".join(_Q))
    qds = sp.symbols(" ".join(f"{n}_d" for n in _Q))
    qdds = sp.symbols(" ".join(f"{n}_dd" for n in _Q))
    rep = {}
    for i in range(7):
        rep[sp.diff(q[i], t, 2)] = qdds[i]
    eqs = [e.subs(rep) for e in eqs]
    eqs = [e.subs({qd[i]: qds[i] for i in range(7)}) for e in eqs]
    eqs = [e.subs({q[i]: qs[i] for i in range(7)}) for e in eqs]
    E = sp.Matrix(eqs)
    Mm = E.jacobian(qdds)
    rhs = -E.subs({a: 0 for a in qdds})
    assert not (Mm.free_symbols & set(qs) | Mm.free_symbols & set(qds))  # constant M
    args = [*qs, *qds, *(S[n] for n in _PAR + _EXTRA)]
    return sp.lambdify(args, Mm, "numpy"), sp.lambdify(args, rhs, "numpy")


@pytest.fixture(scope="module")
def lagrange():
    return {s: _lagrange(s) for s in (True, False)}


def _random_state(phi_max: float) -> np.ndarray:
    x = np.zeros(16)
    x[0:2] = RNG.uniform(-0.2, 0.2, 2)
    x[2:4] = RNG.uniform(-0.2, 0.2, 2)
    x[4] = RNG.uniform(-phi_max, phi_max)
    x[5:9] = RNG.uniform(-5, 5, 4)
    x[9] = RNG.uniform(-1, 1)
    x[10] = RNG.uniform(-0.5, 0.5)
    x[11] = RNG.uniform(-0.3, 0.3)
    x[12:14] = RNG.uniform(-0.15, 0.15, 2)
    x[14:16] = RNG.uniform(-300, 300, 2)
    return x


def _sym_accel(lagrange_fns, x, p, v):
    """(mass matrix, accelerations [θL'', θR'', δs'', δr'', Y'', ψ'', φ'']) from sympy."""
    m_fn, r_fn = lagrange_fns
    d = _spec_derived(p)
    fyL, fyR, fyr, dfz, mfL, mfR = _forces(x, p, v)
    q = [x[0], x[1], x[2], x[3], 0.0, 0.0, x[4]]
    qd = [x[5], x[6], x[7], x[8], x[10], x[11], x[9]]  # Y' value does not enter
    extra = [
        p["i_k"] * v / p["R"],
        d["t_a"],
        d["c_1"],
        d["c_2"],
        d["F_z0"],
        fyL,
        fyR,
        fyr,
        dfz,
        mfL,
        mfR,
    ]
    args = [*q, *qd, *(p[n] for n in _PAR), *extra]
    Mm = np.array(m_fn(*args), dtype=float)
    rhs = np.array(r_fn(*args), dtype=float).ravel()
    return Mm, np.linalg.solve(Mm, rhs)


@pytest.mark.parametrize("simplified", [True, False], ids=["same_simplifications", "exact"])
def test_equations_match_lagrange_derivation(wv, lagrange, simplified):
    """Implemented accelerations vs Lagrange's equations of T, U, D, Q (section 5)."""
    worst = 0.0
    for k in range(24):
        ov = {"friction_law": float(k % 2), "M": 20.0 if k % 3 == 0 else 1.5}
        ps = wv.with_adhesion(wv.param_set(ov), [1.0, 0.8, 0.9][k % 3])
        p = ps.values
        v = RNG.uniform(1.0, 60.0)
        # exact: small roll, where cos(ηφ) ≈ 1 and sin φ ≈ φ are negligible
        x = _random_state(0.3 if simplified else 0.01)
        f = wv.rhs(x, wv.pvec(ps, v))
        acc_model = np.array([f[5], f[6], f[7], f[8], f[10] + v * x[11], f[11], f[9]])
        Mm, acc = _sym_accel(lagrange[simplified], x, p, v)
        resid = Mm @ (acc_model - acc)  # generalised-force residual, N·m and N
        worst = max(worst, np.max(np.abs(resid)))
        # first-order parts: relaxation (7.1) and hysteresis memory (7.5)
        d = _spec_derived(p)
        for i, (th, w, al) in enumerate(((x[0], x[5], x[12]), (x[1], x[6], x[13]))):
            ald = (
                v * (th + p["eps_f"] * x[4]) - d["l_k"] * w - (x[10] + p["a"] * x[11]) - v * al
            ) / p["sigma"]
            assert f[12 + i] == pytest.approx(ald, rel=1e-10, abs=1e-10)
            assert f[14 + i] == pytest.approx((f[5 + i] - x[14 + i]) / p["tau_f"], rel=1e-12)
        scale = np.max(np.abs(Mm @ acc)) + 1.0
        if simplified:
            assert np.max(np.abs(resid)) <= 1e-9 * scale, resid
        else:  # the residual is exactly what cos(ηφ) = 1 and sin φ = φ leave out
            eta_h, phi = p["eta"] * p["i_k"] * v / p["R"], x[4]
            one_m_cos = 1.0 - math.cos(p["eta"] * phi)
            expect = np.zeros(7)
            expect[0] = expect[1] = -eta_h * one_m_cos * x[9]
            expect[6] = p["m_s"] * p["g"] * p["h_s"] * (phi - math.sin(phi)) + eta_h * one_m_cos * (
                x[5] + x[6]
            )
            np.testing.assert_allclose(resid, expect, rtol=0, atol=1e-9 * scale)
    if not simplified:
        assert 0 < worst < 0.05, worst  # N·m at |φ| <= 0.01 rad, |θ'| <= 5 rad/s


# ------------------------------------------------------------------ linearisation (10.2)
def test_hopf_points_friction_excluded(wv):
    ps = wv.param_set()
    hs = find_hopf_points(wv, ps, 10 * KMH, 250 * KMH, friction="excluded")
    assert [h.direction for h in hs] == ["stability_lost", "stability_regained"]
    lo, hi = hs
    # the spec quotes one decimal (10.2): ±0.05 km/h; Newton on the exact Jacobian is far finer
    assert lo.speed_kmh == pytest.approx(45.3, abs=0.05)
    assert hi.speed_kmh == pytest.approx(197.5, abs=0.05)
    assert lo.frequency_hz == pytest.approx(8.02, abs=0.01)
    assert hi.frequency_hz == pytest.approx(9.92, abs=0.01)
    for h in hs:
        assert h.converged and h.other_unstable == 0
        assert h.kind == "supercritical" and h.first_lyapunov < 0

    # independent cross-check: numpy eigenvalues of the 14x14 block + Brent
    def abscissa(v_kmh):
        J = np.asarray(wv.jac_x(np.zeros(wv.nx), wv.pvec(ps.copy(M=0.0), v_kmh * KMH)))
        return np.linalg.eigvals(J[:14, :14]).real.max()

    assert brentq(abscissa, 30, 100, xtol=1e-6) == pytest.approx(lo.speed_kmh, abs=1e-3)
    assert brentq(abscissa, 100, 250, xtol=1e-6) == pytest.approx(hi.speed_kmh, abs=1e-3)


def _spec_rhs(lagrange_fns, x, p, v):
    """The 16 rates from the spec alone: accelerations of the sympy Lagrange derivation with the
    section 7 forces of this file, relaxation (7.1) and the memory states (7.5)."""
    _, acc = _sym_accel(lagrange_fns, x, p, v)
    d = _spec_derived(p)
    front = x[10] + p["a"] * x[11]
    al = [
        (v * (x[i] + p["eps_f"] * x[4]) - d["l_k"] * x[5 + i] - front - v * x[12 + i]) / p["sigma"]
        for i in (0, 1)
    ]
    af = [(acc[i] - x[14 + i]) / p["tau_f"] for i in (0, 1)]
    vy_dot = acc[4] - v * x[11]
    return np.array(
        [*x[5:10], acc[0], acc[1], acc[2], acc[3], acc[6], vy_dot, acc[5], *al, *af], dtype=float
    )


def test_jacobian_of_the_spec_equations_by_finite_differences(wv, lagrange):
    """The exact CasADi Jacobian every Hopf and margin computation uses, against central
    differences of the right-hand side derived independently from the spec (sympy Lagrange
    equations of T, U, D, Q with the section 7 laws of this file), at straight running and at a
    shimmy-sized state; then the Hopf speeds of 10.2 from that independent Jacobian alone.

    Bound: central differences with h = 1e-6 err by h² |f'''| / 6 + ε |f| / h. Relative to the
    largest entry of its row that is 2.6e-9 at most here (it falls by 1e-4 from h = 1e-4 to
    1e-6: the h² law), so the bound is 1e-8."""
    fns = lagrange[True]
    ps0 = wv.param_set()
    for ov, x in (
        ({"M": 0.0}, np.zeros(16)),
        ({}, np.zeros(16)),
        ({"friction_law": 1.0, "M": 20.0}, _random_state(0.05) * 0.1),
    ):
        ps = ps0.copy(**ov)
        for v in (20.0, 55.0):
            J = np.asarray(wv.jac_x(x, wv.pvec(ps, v)))
            Jfd = fd_jacobian(lambda y, ps=ps, v=v: _spec_rhs(fns, y, ps.values, v), x, 1e-6)
            row = np.max(np.abs(J), axis=1, keepdims=True) + 1e-12
            assert np.max(np.abs(J - Jfd) / row) < 1e-8, (ov, v)
    # Hopf speeds, friction excluded, from the independent Jacobian: sign changes of max Re λ
    p0 = ps0.copy(M=0.0).values

    def abscissa(v_kmh):
        Jfd = fd_jacobian(lambda y: _spec_rhs(fns, y, p0, v_kmh * KMH), np.zeros(16), 1e-6)
        return np.linalg.eigvals(Jfd[:14, :14]).real.max()

    lo = brentq(abscissa, 30, 100, xtol=1e-6)
    hi = brentq(abscissa, 100, 250, xtol=1e-6)
    assert lo == pytest.approx(45.3, abs=0.05) and hi == pytest.approx(197.5, abs=0.05)  # spec
    hs = find_hopf_points(wv, ps0, 10 * KMH, 250 * KMH, friction="excluded")
    # the Jacobians agree to 1e-8 relative, so the roots do far below 1e-3 km/h
    assert [h.speed_kmh for h in hs] == pytest.approx([lo, hi], abs=1e-3)


@pytest.mark.parametrize("which", ["lower", "upper"])
def test_first_lyapunov_coefficient_against_shot_small_cycles(wv, which):
    """l1 checked by a method that does not use it: the normal-form amplitude
    |z|² = −μ'Δv / (ω l1) against the small cycle found by shooting the full nonlinear model
    (friction excluded) just inside each Hopf point; and those cycles against the spec (10.2).

    The prediction is first order in sqrt(Δv), so its relative error is O(Δv): measured
    0.4 % / 1.6 % (lower) and 0.07 % / 0.26 % (upper) at Δv = 0.05 / 0.2 km/h; bounds 1 % / 3 %
    and a shrinking error (first order predicts a factor 4)."""
    ps = wv.param_set({"M": 0.0})
    hs = find_hopf_points(wv, ps, 10 * KMH, 250 * KMH)
    h = hs[0] if which == "lower" else hs[1]
    assert h.kind == "supercritical" and h.first_lyapunov < 0
    inside = 1.0 if h.direction == "stability_lost" else -1.0
    errs = []
    for dk in (0.05, 0.2):
        v = h.speed + inside * dk * KMH
        pred = small_cycle_amplitude(h, v)[:2]  # θ_L, θ_R (rad)
        orb = find_orbit(wv, ps, v, excitation_rad=2 * DEG)
        assert orb.converged and orb.stable, orb.message
        errs.append(np.max(np.abs(pred / orb.amplitude[:2] - 1.0)))
    assert errs[0] < 0.01 and errs[1] < 0.03, errs
    assert errs[0] < 0.5 * errs[1], errs
    # spec 10.2: θ_L half peak-to-peak of the small cycle, quoted to two decimals (±0.005°)
    spec = {"lower": ((45.5, 1.27), (46.0, 2.41)), "upper": ((197.0, 0.57), (196.0, 0.95))}
    for v_kmh, amp in spec[which]:
        orb = find_orbit(wv, ps, v_kmh * KMH, excitation_rad=2 * DEG)
        assert orb.converged, orb.message
        assert math.degrees(orb.half_p2p[0]) == pytest.approx(amp, abs=0.005), v_kmh


def _close(lam, target, re_tol, im_tol):
    return np.any(
        (np.abs(lam.real - target.real) <= re_tol) & (np.abs(lam.imag - target.imag) <= im_tol)
    )


def test_modes_at_100kmh_friction_excluded(wv):
    lam = eigenvalues(wv, wv.param_set(), [100 * KMH], "excluded")[0]
    assert lam[0].real == pytest.approx(1.25, abs=0.01)
    assert abs(lam[0].imag) == pytest.approx(56.8, abs=0.1)
    assert abs(lam[0].imag) / (2 * math.pi) == pytest.approx(9.0, abs=0.05)
    for target, re_tol, im_tol in [
        (-5.08 + 110.2j, 0.01, 0.1),  # anti-phase (toe)
        (-24.1 + 404j, 0.1, 1.0),  # steering assembly
        (-56 + 1160j, 1.0, 2.0),  # rocker
        (-4.6 + 7.1j, 0.051, 0.051),  # body (half a unit of the last quoted digit)
        (-5.5 + 10.4j, 0.051, 0.051),  # body
    ]:
        assert _close(lam, target, re_tol, im_tol), target
    for v_kmh, target in [
        (30, -1.54 + 47.8j),
        (50, 0.29 + 51.1j),
        (150, 0.75 + 60.2j),
        (200, -0.04 + 62.4j),
    ]:
        lead = eigenvalues(wv, wv.param_set(), [v_kmh * KMH], "excluded")[0][0]
        assert lead.real == pytest.approx(target.real, abs=0.01), v_kmh
        assert abs(lead.imag) == pytest.approx(target.imag, abs=0.1), v_kmh


@pytest.mark.parametrize("law", [0.0, 1.0])
def test_friction_included_no_hopf(wv, law):
    """Linearised friction over-damps straight running: no Hopf point, max Re λ = -1.14 1/s.

    The maximum over 2-250 km/h sits at the slowest speed (a slow real body mode); -1.14 is
    the spec's value read as max over a scan starting at 2 km/h.
    """
    ps = wv.param_set({"friction_law": law})
    assert find_hopf_points(wv, ps, 2 * KMH, 250 * KMH, friction="included") == []
    sa = spectral_abscissa(wv, ps, np.arange(2.0, 250.0 + 1e-9, 0.5) * KMH, "included")
    assert sa.max() == pytest.approx(-1.14, abs=0.01)
    assert np.all(sa < 0)


# ------------------------------------------------------------------ limit cycle (10.3)
def test_limit_cycle_amplitude_100kmh(wv):
    ps = wv.param_set()
    x0 = wv.excite(10 * DEG, ps)[None, :]
    ss = steady_state(wv, x0, wv.pvec(ps, 100 * KMH)[None, :], t_min=60.0, t_max=60.0)
    assert not ss.failed[0] and ss.t_end[0] == pytest.approx(60.0)
    hp = np.degrees(ss.half_p2p[0])
    mx = np.degrees(ss.amplitude[0])
    # spec 10.3 quotes two decimals (±0.005°) from the same 60-s protocol; the method itself is
    # step-size independent to 1e-4° (spec) and equals the shot cycle to 1e-5° (next test)
    assert hp[0] == pytest.approx(6.86, abs=0.005)
    assert hp[1] == pytest.approx(7.53, abs=0.005)
    assert hp[1] > hp[0]
    for j in (0, 1):  # max|θ| slightly larger (the cycle is not centred on 0)
        assert 1.0 < mx[j] / hp[j] < 1.03
    # body response (section 11.4): forced at the shimmy frequency
    y = ss.half_p2p[0]
    assert math.degrees(y[2]) == pytest.approx(3.6, rel=0.1)  # yaw rate, deg/s
    assert y[3] == pytest.approx(0.13, rel=0.1)  # v_y, m/s
    assert math.degrees(y[4]) == pytest.approx(0.1, rel=0.15)  # roll, deg
    assert y[5] == pytest.approx(6.0, rel=0.1)  # a_y, m/s²


def test_cycle_branch_is_an_isola_with_saddle_cycle(wv):
    """Section 11.1: stable equilibrium, unstable cycle and large stable cycle, no small stable
    cycle. The large cycle's branch folds at the edges of the shimmy band of 10.3."""
    ps = wv.param_set()
    orb = find_orbit(wv, ps, 100 * KMH)
    assert orb.converged and orb.stable
    assert math.degrees(orb.half_p2p[0]) == pytest.approx(6.86, abs=0.005)  # spec's 2 decimals
    assert math.degrees(orb.half_p2p[1]) == pytest.approx(7.53, abs=0.005)
    assert 1 / orb.period_s == pytest.approx(9.0, abs=0.5)  # near the in-phase mode
    br = continue_cycles(wv, ps, orb, 30 * KMH, 200 * KMH)
    assert br.closed, br.message
    folds = sorted(f.speed_kmh for f in br.folds)
    assert len(folds) == 2
    assert 45.0 < folds[0] < 47.5 and 187.5 < folds[1] < 190.0  # band edges of 10.3
    amp = np.degrees(br.amplitude[:, 0])
    v = br.speed_kmh
    # cycles at a speed: crossings of the branch (linear interpolation between its points)
    for vk in (60.0, 120.0, 160.0):  # (the loop starts and closes at 100 km/h)
        found = []
        for k, (lo, hi, st) in enumerate(br.segments()):
            if lo / KMH <= vk < hi / KMH:
                s_ = (vk - v[k]) / (v[k + 1] - v[k])
                found.append((st, amp[k] + s_ * (amp[k + 1] - amp[k])))
        assert sorted(st for st, _ in found) == [False, True], (vk, found)
        a_unstable = next(a for st, a in found if not st)
        a_stable = next(a for st, a in found if st)
        assert a_unstable < 0.5 < 2.0 < a_stable  # saddle cycle well below the large cycle


def _bands(speeds, amp02, amp10, thr=0.1):
    """Consecutive runs of labels: none / coexisting / single."""
    s02, s10 = amp02 > thr, amp10 > thr
    same = np.abs(amp02 - amp10) <= np.maximum(0.05, 0.05 * np.maximum(amp02, amp10))
    lab = np.where(~s02 & ~s10, "none", np.where(s02 & s10 & same, "single", "coexisting"))
    out = []
    for v, lb in zip(speeds, lab):
        if out and out[-1][0] == lb:
            out[-1][2] = v
        else:
            out.append([lb, v, v])
    return out


SWEEP_CASES = {  # section 10.3: (overrides, band edges in km/h)
    "reference": ({}, [(30, 45), (47.5, 72.5), (75, 127.5), (130, 187.5), (190, 200)]),
    "hysteretic": (
        {"friction_law": 1.0},
        [(30, 45), (47.5, 65), (67.5, 137.5), (140, 187.5), (190, 200)],
    ),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(SWEEP_CASES))
def test_speed_sweep_band_structure(wv, case):
    overrides, edges = SWEEP_CASES[case]
    speeds = np.arange(30.0, 200.0 + 1e-9, 2.5)
    assert speeds.size == 69
    rep = run_sweep(wv, wv.param_set(overrides), speeds, (0.2, 10.0), t_min=60.0, t_max=60.0)
    assert rep.cases == 138 and not rep.failures and rep.amplitude_measure == "half_p2p"
    assert all(all(row) for row in rep.converged)  # last two 3-s windows agree
    a = np.array(rep.amplitude_deg["theta_L"], dtype=float)
    bands = _bands(speeds, a[:, 0], a[:, 1])
    labels = ("none", "coexisting", "single", "coexisting", "none")
    ref = [(lb, lo, hi) for lb, (lo, hi) in zip(labels, edges)]
    assert [b[0] for b in bands] == [r[0] for r in ref], bands
    for (_, lo, hi), (_, rlo, rhi) in zip(bands, ref):
        assert abs(lo - rlo) <= 2.5 + 1e-9 and abs(hi - rhi) <= 2.5 + 1e-9, bands
    # in the coexisting bands, 0.2 deg returns to straight running, 10 deg ends on the cycle
    coex = [(lo, hi) for lb, lo, hi in bands if lb == "coexisting"]
    for lo, hi in coex:
        sel = (speeds >= lo) & (speeds <= hi)
        assert np.all(a[sel, 0] < 0.01) and np.all(a[sel, 1] > 1.0)
    # the sweep's own protocol metric agrees
    got = rep.protocol_coexistence_kmh["front"]
    assert len(got) == 2
    for (lo, hi), (rlo, rhi) in zip(got, [edges[1], edges[3]]):
        assert abs(lo - rlo) <= 2.5 and abs(hi - rhi) <= 2.5


# ------------------------------------------------------------------ tyre and friction laws
def test_magic_formula_adhesion(wv):
    alphas = np.radians(np.linspace(-25, 25, 2001))
    fz0 = _spec_derived(wv.param_set().values)["F_z0"]
    for fz in (2000.0, fz0, 8000.0):
        f1 = np.array([magic_formula(a, fz, FRONT_MF, 1.3, 1.0) for a in alphas])
        np.testing.assert_allclose(f1, _mf_np(alphas, fz, FRONT_MF), rtol=1e-12, atol=1e-9)
        peak1 = np.abs(f1).max()
        for mu in (0.8, 0.5, 0.3):
            fm = np.array([magic_formula(a, fz, FRONT_MF, 1.3, mu) for a in alphas])
            np.testing.assert_allclose(
                fm, _mf_np(alphas, fz, FRONT_MF, mu=mu), rtol=1e-12, atol=1e-9
            )
            assert np.abs(fm).max() < peak1
            assert np.abs(fm).max() / peak1 == pytest.approx(mu, rel=2e-3)  # D* = μ D
    # section 9: front at 5.44 kN C_α = 61.7 kN/rad, peak 4.84 kN at 10.3 deg; rear 64.2
    f = _mf_np(alphas, fz0, FRONT_MF)
    c_alpha = float(magic_formula(1e-7, fz0, FRONT_MF)) / 1e-7
    assert c_alpha == pytest.approx(61.7e3, rel=2e-3)
    assert f.max() == pytest.approx(4840, rel=2e-3)
    assert math.degrees(alphas[np.argmax(f)]) == pytest.approx(10.3, abs=0.1)
    rear = list(FRONT_MF)
    rear[2] = 1186.0
    fzr = _spec_derived(wv.param_set().values)["F_zr"]
    assert magic_formula(1e-7, fzr, rear) / 1e-7 == pytest.approx(64.2e3, rel=2e-3)
    assert _mf_np(alphas, fzr, rear).max() / fzr == pytest.approx(0.93, abs=0.005)


def test_model_uses_adhesion_per_wheel(wv):
    """The model's cornering stiffness follows B*C*D* = (2-μ)(5-μ)/4 μ · BCD."""
    ps = wv.param_set()
    p = ps.values
    mh = p["m_s"] * p["h_s"]
    gain = p["I_x"] / (p["m"] * p["I_x"] - mh**2)  # ∂v_y'/∂F_y
    c1 = float(magic_formula(1e-7, _spec_derived(p)["F_z0"], FRONT_MF)) / 1e-7
    for mu in (1.0, 0.7):
        J = np.asarray(wv.jac_x(np.zeros(16), wv.pvec(wv.with_adhesion(ps, mu), 25.0)))
        expect = (2 - mu) * (5 - mu) / 4 * mu * c1 * gain
        assert J[10, 12] == pytest.approx(expect, rel=1e-4)
        assert J[10, 13] == pytest.approx(expect, rel=1e-4)
    J = np.asarray(wv.jac_x(np.zeros(16), wv.pvec(ps.copy(mu_fl=0.5), 25.0)))
    assert J[10, 12] < J[10, 13]  # only the left wheel lost grip


def test_hysteretic_law_matches_spec():
    p = {
        "mu_k": 0.3,
        "mu_sa": 0.5,
        "mu_sd": 0.38,
        "v_a": 0.217,
        "v_d": 0.08,
        "sigma_r": 50.0,
        "eps_h": 0.05,
        "friction_law": 1.0,
    }
    for _ in range(200):
        w, af = RNG.normal(scale=0.5), RNG.normal(scale=50.0)
        got = hysteretic(
            w, af, p["mu_k"], p["mu_sa"], p["mu_sd"], p["v_a"], p["v_d"], p["sigma_r"], p["eps_h"]
        )
        assert float(got) == pytest.approx(_mu_friction(w, af, p), rel=1e-12, abs=1e-15)
        assert float(got) * w >= 0.0  # dissipative
    # a loop under sinusoidal sliding: accelerating branch above the decelerating one
    args = (p["mu_k"], p["mu_sa"], p["mu_sd"], p["v_a"], p["v_d"], p["sigma_r"], p["eps_h"])
    up, down = hysteretic(0.1, 10.0, *args), hysteretic(0.1, -10.0, *args)
    assert up > down > 0


def test_lift_off_guard(wv):
    """With a very soft static load the guard zeroes the front force instead of a NaN."""
    x = np.zeros(16)
    x[12:14] = 0.05
    x[4] = 0.2  # large roll: left wheel unloaded by the roll-stiffness transfer
    ps = wv.param_set()
    p = ps.values
    d_el = p["K_phif"] * x[4] / p["B_f"]
    assert _spec_derived(p)["F_z0"] - d_el < 10  # left wheel lifts off
    f = wv.rhs(x, wv.pvec(ps, 20.0))
    assert np.all(np.isfinite(f))
    fyL, fyR, *_ = _forces(x, p, 20.0)
    assert fyL == 0.0 and fyR > 0.0
    mh = p["m_s"] * p["h_s"]
    det = p["m"] * p["I_x"] - mh**2
    q7 = -(p["K_phi"] - mh * p["g"]) * x[4]
    rear = _forces(x, p, 20.0)[2]
    ydd = (p["I_x"] * (fyL + fyR + rear) + mh * q7) / det
    assert f[10] == pytest.approx(ydd, rel=1e-9)


# ------------------------------------------------------------------ path and plot
def test_serpentine_path(wv, tmp_path):
    ps = wv.param_set()
    v = 100 * KMH
    res = serpentine_path(wv, ps, v, 10 * DEG, 4.0)
    assert res.message == "ok"
    assert res.t[0] == 0.0 and res.t[-1] == pytest.approx(4.0)
    np.testing.assert_allclose(res.X, v * res.t)
    r, vy = res.states[:, 11], res.states[:, 10]
    # ψ' = r and Y' = v_y + v ψ (interior central differences of the integrals)
    dpsi = np.gradient(res.psi, res.t)[1:-1]
    assert np.max(np.abs(dpsi - r[1:-1])) < 0.05 * np.max(np.abs(r))
    dY = np.gradient(res.Y, res.t)[1:-1]
    ref = (vy + v * res.psi)[1:-1]
    assert np.max(np.abs(dY - ref)) < 0.05 * np.max(np.abs(ref))
    # no low-frequency serpentine motion: yaw stays well below one degree
    assert np.max(np.abs(np.degrees(res.psi))) < 1.0
    out = plot_serpentine(res, tmp_path / "path.png")
    assert out.exists() and out.stat().st_size > 10_000


def test_ensemble_matches_single_runs(wv):
    """All cases in one compiled call give the same result as separate runs."""
    ps = wv.param_set()
    x0 = np.array([wv.excite(a * DEG, ps) for a in (0.2, 10.0)])
    p = np.array([wv.pvec(ps, 60 * KMH)] * 2)
    both = simulate(wv, x0, p, 6.0)
    for k in range(2):
        one = simulate(wv, x0[k : k + 1], p[k : k + 1], 6.0)
        np.testing.assert_array_equal(both.xf[k], one.xf[0])
