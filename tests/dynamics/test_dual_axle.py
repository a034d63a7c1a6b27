"""Physics checks of the 9-DOF dual-axle model and of the compiled simulator.

Independent references written here from dual_axle_9dof.md: the energy and dissipation
functions, and the right-hand side itself (``_spec_rhs``), whose finite-difference Jacobian
checks the exact one and gives the spec's Hopf speeds without the model's derivatives.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid, solve_ivp
from scipy.optimize import brentq

from dynamics import KMH
from dynamics.linear import find_hopf_points
from dynamics.simulate import simulate, steady_state, trajectory
from tests.support.finite_differences import fd_jacobian

RNG = np.random.default_rng(12345)


def test_straight_running_is_equilibrium_at_every_speed(dual):
    for mu in (0.4, 0.8, 1.0):
        ps = dual.with_adhesion(dual.param_set(), mu)
        for v_kmh in (0.0, 5.0, 37.0, 65.0, 120.0, 250.0):
            f = dual.rhs(np.zeros(dual.nx), dual.pvec(ps, v_kmh * KMH))
            assert np.max(np.abs(f)) == 0.0


def test_mirror_symmetry_rhs_is_odd(dual):
    """Tyre and friction laws are odd, the rest linear: f(-x) = -f(x) for any state."""
    p = dual.pvec(dual.param_set(), 60 * KMH)
    for _ in range(5):
        x = RNG.normal(scale=0.05, size=dual.nx)
        np.testing.assert_allclose(dual.rhs(-x, p), -dual.rhs(x, p), rtol=1e-12, atol=1e-9)


def _swap_wheels(x: np.ndarray) -> np.ndarray:
    """Exchange right and left wheel of each axle (θ1↔θ2, θ3↔θ4, rates and slips)."""
    perm = list(range(22))
    for a, b in ((0, 1), (3, 4), (9, 10), (12, 13), (18, 19), (20, 21)):
        perm[a], perm[b] = b, a
    return x[perm]


def test_left_right_symmetry_without_linkage(dual):
    """With the longitudinal rods removed, the two wheels of an axle are interchangeable."""
    ps = dual.param_set({"k_z1": 1e3, "k_z2": 1e3, "c_z1": 0.0, "c_z2": 0.0})
    ps.values["k_z1"] = ps.values["k_z2"] = 0.0  # below the valid range on purpose
    p = dual.pvec(ps, 50 * KMH)
    for _ in range(5):
        x = RNG.normal(scale=0.05, size=dual.nx)
        np.testing.assert_allclose(
            dual.rhs(_swap_wheels(x), p), _swap_wheels(dual.rhs(x, p)), rtol=1e-12, atol=1e-9
        )
    # and with the rods present the symmetry is broken (the test can tell)
    p0 = dual.pvec(dual.param_set(), 50 * KMH)
    x = RNG.normal(scale=0.05, size=dual.nx)
    assert not np.allclose(dual.rhs(_swap_wheels(x), p0), _swap_wheels(dual.rhs(x, p0)))


def _energy_and_dissipation(ps, X):
    """Mechanical energy (J) and dissipated power (W) from the spec's M, C, K (independent)."""
    v = ps.values
    th1, th2, ph1, th3, th4, ph2, d1, d2, d3 = X[:, :9].T
    w1, w2, pd1, w3, w4, pd2, dd1, dd2, dd3 = X[:, 9:18].T
    kphi = [
        0.5 * v["k_c"] * v[f"B{j}"] ** 2 + v["k_n"] + 2 * v["rho"] * v[f"h{j}"] ** 2 for j in (1, 2)
    ]
    T = 0.5 * (
        v["I1"] * (w1**2 + w2**2)
        + v["I2"] * (w3**2 + w4**2)
        + v["J1"] * pd1**2
        + v["J2"] * pd2**2
        + v["Ic1"] * dd1**2
        + v["Ic2"] * dd2**2
        + v["Ic3"] * dd3**2
    )
    z1, z2 = v["r1"] * d1 + v["a1"] * th2, v["r3"] * d3 + v["a2"] * th4
    r1, r2 = v["g1"] * d1 - v["r2"] * d2, v["g2"] * d2 - v["g3"] * d3
    U = 0.5 * (
        v["k_h1"] * (th1 - th2) ** 2
        + v["k_h2"] * (th3 - th4) ** 2
        + kphi[0] * ph1**2
        + kphi[1] * ph2**2
        + v["k_z1"] * z1**2
        + v["k_z2"] * z2**2
        + v["k_t"] * d1**2
        + v["k_t1"] * r1**2
        + v["k_t2"] * r2**2
    )
    z1d, z2d = v["r1"] * dd1 + v["a1"] * w2, v["r3"] * dd3 + v["a2"] * w4
    r1d, r2d = v["g1"] * dd1 - v["r2"] * dd2, v["g2"] * dd2 - v["g3"] * dd3
    P = (
        v["c_l1"] * (w1**2 + w2**2)
        + v["c_l2"] * (w3**2 + w4**2)
        + v["c_h1"] * (w1 - w2) ** 2
        + v["c_h2"] * (w3 - w4) ** 2
        + v["c_n"] * (pd1**2 + pd2**2)
        + v["c_z1"] * z1d**2
        + v["c_z2"] * z2d**2
        + v["c_t"] * dd1**2
        + v["c_t1"] * r1d**2
        + v["c_t2"] * r2d**2
    )
    mk, ms, ka, sr = v["mu_k"], v["mu_s"], v["kappa"], v["sigma_r"]
    for w in (w1, w2, w3, w4):
        mu_f = mk * (1 + (ms / mk - 1) * np.exp(-ka * np.abs(w))) * np.tanh(sr * w)
        P = P + v["M"] * mu_f * w
    return T + U, P


@pytest.mark.parametrize("friction", [0.0, 52.5])
def test_free_mechanism_energy_decays(dual, friction):
    """v = 0, tyres removed (no slip memory, no lateral/rolling terms): E never grows and
    dE/dt = -(dissipated power)."""
    ps = dual.param_set({"e_c": 0.0, "rho": 0.0, "f": 0.0, "caster": 0.0, "M": friction})
    x0 = np.zeros(dual.nx)
    x0[:9] = np.radians([3.0, -2.0, 0.5, 4.0, 1.0, -0.3, 2.0, -1.0, 1.5])
    x0[9:18] = RNG.normal(scale=0.5, size=9)
    t, X, msg = trajectory(dual, x0, dual.pvec(ps, 0.0), 2.0, dt=2.5e-4, record_every=1)
    assert msg == "ok"
    assert np.allclose(X[:, 18:], 0.0)  # slip states stay at zero: the tyre is removed
    E, P = _energy_and_dissipation(ps, X)
    assert E[-1] < 0.05 * E[0]
    assert np.max(np.diff(E)) <= 1e-9 * E[0]
    # energy balance E(t) - E(0) = -∫ P dt (within 0.1 % of the initial energy)
    balance = E - E[0] + cumulative_trapezoid(P, t, initial=0.0)
    assert np.max(np.abs(balance)) < 1e-3 * E[0]


def _lsoda_amplitude(model, x0, p, t_end, window):
    f, jac = model.f, model.jac_x
    t_eval = np.arange(round((t_end - window) / 1e-3), round(t_end / 1e-3) + 1) * 1e-3
    sol = solve_ivp(
        lambda t, x: np.asarray(f(x, p)).ravel(),
        (0, t_end),
        x0,
        method="LSODA",
        rtol=1e-10,
        atol=1e-12,
        jac=lambda t, x: np.asarray(jac(x, p)),
        t_eval=t_eval,
    )
    assert sol.status == 0
    return np.degrees(np.max(np.abs(sol.y[[0, 1, 3, 4]]), axis=1))


@pytest.mark.parametrize("v_kmh,exc_deg", [(65.0, 10.0), (40.0, 2.0), (90.0, 10.0)])
def test_simulator_matches_tight_solve_ivp(dual, v_kmh, exc_deg):
    ps = dual.param_set()
    x0 = dual.excite(math.radians(exc_deg), ps)
    p = dual.pvec(ps, v_kmh * KMH)
    res = simulate(dual, x0[None], p[None], t_end=8.0, window=2.0)
    ours = np.degrees(np.maximum(res.window_max[0, -1], -res.window_min[0, -1]))
    ref = _lsoda_amplitude(dual, x0, p, 8.0, 2.0)
    np.testing.assert_allclose(ours, ref, atol=1e-3)


def test_rk4_divergence_is_reported_not_nan(dual):
    ps = dual.param_set()
    x0 = dual.excite(math.radians(10), ps)
    st = steady_state(dual, x0[None], dual.pvec(ps, 65 * KMH)[None], dt=5e-3)
    assert st.failed[0] and not st.converged[0]
    assert st.message[0].startswith("diverged")
    assert np.all(np.isfinite(st.amplitude))


def test_unconverged_case_is_flagged_and_extended(dual):
    """Near the fold transients are slow: a short cap leaves the case 'not converged'."""
    ps = dual.param_set()
    x0 = dual.excite(math.radians(10), ps)[None]
    p = dual.pvec(ps, 71.5 * KMH)[None]
    short = steady_state(dual, x0, p, t_min=6.0, t_max=6.0, window=3.0, rtol=1e-6, atol=1e-9)
    assert not short.converged[0] and short.message[0].startswith("not converged")
    longer = steady_state(dual, x0, p, t_min=6.0, t_extend=6.0, t_max=60.0, window=3.0)
    assert longer.t_end[0] > 6.0


# ----------------------------------------------------------------------------- spec equations
def _spec_rhs(p: dict, x: np.ndarray, v: float) -> np.ndarray:
    """The 22 rates transcribed from dual_axle_9dof.md alone (equations of motion, relaxation,
    magic formula with adhesion, smoothed Stribeck friction), in numpy."""
    th = x[[0, 1, 3, 4]]
    thd = x[[9, 10, 12, 13]]
    ph, phd = x[[2, 5]], x[[11, 14]]
    d, dd = x[6:9], x[15:18]
    al = x[18:22]
    gam = p["caster"]
    aF = p["R"] * gam + p["e"]
    fz = p["Fz"] / 1000.0  # kN
    a1, a2, a3, a4, a5, a6, a7, a8 = (p[f"mf_a{i}"] for i in range(1, 9))
    D = a1 * fz**2 + a2 * fz
    B = a3 * math.sin(a4 * math.atan(a5 * fz)) / (p["mf_C"] * D)
    E = a6 * fz**2 + a7 * fz + a8
    fy = np.zeros(4)
    mf = np.zeros(4)
    xi = p["mu_k"] / p["mu_s"]
    for i in range(4):
        mu = p[f"mu{i + 1}"]
        Bs, Cs, Ds = (2 - mu) * B, (5 - mu) / 4 * p["mf_C"], mu * D
        a_deg = math.degrees(al[i])
        fy[i] = Ds * math.sin(Cs * math.atan(Bs * (1 - E) * a_deg + E * math.atan(Bs * a_deg)))
        w = thd[i]
        mu_f = p["mu_k"] * (1 + (1 / xi - 1) * math.exp(-p["kappa"] * abs(w)))
        mf[i] = p["M"] * mu_f * math.tanh(p["sigma_r"] * w)
    # longitudinal rods: axle 1 pulls on wheel 2 and rocker 1, axle 2 on wheel 4 and rocker 3
    rod = [
        p["k_z1"] * (p["r1"] * d[0] + p["a1"] * th[1])
        + p["c_z1"] * (p["r1"] * dd[0] + p["a1"] * thd[1]),
        p["k_z2"] * (p["r3"] * d[2] + p["a2"] * th[3])
        + p["c_z2"] * (p["r3"] * dd[2] + p["a2"] * thd[3]),
    ]
    thdd = np.zeros(4)
    phdd = np.zeros(2)
    for j in (0, 1):
        n = j + 1
        a, b = 2 * j, 2 * j + 1  # right and left wheel of the axle
        G = p[f"i_k{n}"] * v / p["R"]
        h, Bt, lj = p[f"h{n}"], p[f"B{n}"], p[f"l{n}"]
        S = p["rho"] * p["R"] * h * gam + 0.5 * p["k_c"] * lj * Bt * (gam - p["f"])
        Kphi = 0.5 * p["k_c"] * Bt**2 + p["k_n"] + 2 * p["rho"] * h**2
        I, J = p[f"I{n}"], p[f"J{n}"]
        kh, ch, cl = p[f"k_h{n}"], p[f"c_h{n}"], p[f"c_l{n}"]
        common = G * phd[j] + S * ph[j]
        thdd[a] = (
            aF * fy[a]
            - mf[a]
            - cl * thd[a]
            - kh * (th[a] - th[b])
            - ch * (thd[a] - thd[b])
            - common
        ) / I
        thdd[b] = (
            aF * fy[b]
            - mf[b]
            - cl * thd[b]
            - kh * (th[b] - th[a])
            - ch * (thd[b] - thd[a])
            - p[f"a{n}"] * rod[j]
            - common
        ) / I
        phdd[j] = (
            -(fy[a] + fy[b]) * h - p["c_n"] * phd[j] - Kphi * ph[j] + G * (thd[a] + thd[b])
        ) / J
    g1, g2, g3, r1, r2, r3 = (p[k] for k in ("g1", "g2", "g3", "r1", "r2", "r3"))
    t1 = p["k_t1"] * (g1 * d[0] - r2 * d[1]) + p["c_t1"] * (g1 * dd[0] - r2 * dd[1])
    t2 = p["k_t2"] * (g2 * d[1] - g3 * d[2]) + p["c_t2"] * (g2 * dd[1] - g3 * dd[2])
    ddd = np.array(
        [
            -(p["c_t"] * dd[0] + p["k_t"] * d[0] + g1 * t1 + r1 * rod[0]) / p["Ic1"],
            -(-r2 * t1 + g2 * t2) / p["Ic2"],
            -(-g3 * t2 + r3 * rod[1]) / p["Ic3"],
        ]
    )
    ald = -(v / p["sigma"]) * (al + th) + (p["e_c"] / p["sigma"]) * thd
    acc = [thdd[0], thdd[1], phdd[0], thdd[2], thdd[3], phdd[1], *ddd]
    return np.concatenate([x[9:18], acc, ald])


def _random_states(k: int) -> np.ndarray:
    x = np.zeros((k, 22))
    x[:, :9] = RNG.uniform(-0.1, 0.1, (k, 9))
    x[:, 9:18] = RNG.uniform(-2.0, 2.0, (k, 9))
    x[:, 18:] = RNG.uniform(-0.1, 0.1, (k, 4))
    return x


def test_equations_are_the_spec_equations(dual):
    """The model's right-hand side against the spec's equations transcribed here, for random
    states, split adhesion, friction on and off, several speeds (round-off agreement)."""
    for k, x in enumerate(_random_states(12)):
        ps = dual.param_set({"caster_deg": 1.0 + 0.5 * k, "M": 52.5 * (k % 2)})
        ps = dual.with_adhesion(ps, [0.8, 0.7, 0.5, 1.0][k % 4 :] + [0.8, 0.7, 0.5, 1.0][: k % 4])
        v = (5.0 + 10 * k) * KMH
        want = _spec_rhs(ps.values, x, v)
        got = dual.rhs(x, dual.pvec(ps, v))
        np.testing.assert_allclose(got, want, rtol=1e-11, atol=1e-9 * np.max(np.abs(want)))


def test_jacobian_of_the_spec_equations_by_finite_differences(dual):
    """The exact CasADi Jacobian (behind every Hopf point, margin and Floquet multiplier) against
    central differences of the spec transcription, at x = 0 and at a shimmy-sized state; then
    the spec's friction-excluded Hopf speeds (7.47 and 118.55 km/h, quoted to ±0.005) from the
    independent Jacobian alone, by Brent on its spectral abscissa.

    Bound: central differences with h = 1e-7 (rad, rad/s) err by h²|f'''|/6 + ε|f|/h. Row-relative
    errors measured: 6.4e-9 at most, at x = 0 with friction (the tanh of the friction law,
    σ_r = 50 s/rad, is the stiffest nonlinearity; the error falls by 1e-4 from h = 1e-5 to 1e-7,
    the h² law); 9e-14 without. Bound 1e-7."""
    ps = dual.param_set()
    p = ps.values
    for x, M in ((np.zeros(22), 0.0), (np.zeros(22), 52.5), (_random_states(1)[0] * 0.1, 52.5)):
        pm = dict(p, M=M)
        for v in (10 * KMH, 65 * KMH):
            J = np.asarray(dual.jac_x(x, dual.pvec(ps.copy(M=M), v)))
            Jfd = fd_jacobian(lambda y, pm=pm, v=v: _spec_rhs(pm, y, v), x, 1e-7)
            row = np.max(np.abs(J), axis=1, keepdims=True)
            assert np.max(np.abs(J - Jfd) / row) < 1e-7, (M, v)

    p0 = dict(p, M=0.0)

    def abscissa(v_kmh):
        Jfd = fd_jacobian(lambda y: _spec_rhs(p0, y, v_kmh * KMH), np.zeros(22), 1e-7)
        return np.linalg.eigvals(Jfd).real.max()

    lo = brentq(abscissa, 5.0, 10.0, xtol=1e-7)
    hi = brentq(abscissa, 100.0, 130.0, xtol=1e-7)
    assert lo == pytest.approx(7.47, abs=0.005) and hi == pytest.approx(118.55, abs=0.005)
    primary = [
        h
        for h in find_hopf_points(dual, ps, 1.0 * KMH, 150.0 * KMH, n_grid=150)
        if h.other_unstable == 0
    ]
    assert [h.speed_kmh for h in primary] == pytest.approx([lo, hi], abs=1e-4)
