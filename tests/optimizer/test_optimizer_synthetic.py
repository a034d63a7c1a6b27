"""The optimizer on a synthetic one-wheel shimmy model whose optimum is known analytically.

Model: θ'' + (c + M − a γ v − b θ² + e θ⁴) θ' + k θ = 0 (γ = caster in rad, v in m/s, M the
"friction" parameter that the margin's linearisation excludes).

* Friction-excluded linearisation: Re λ = −(c − a γ v)/2, so the margin over speeds up to v_max
  is (c − a γ v_max)/2 and margin >= ε  ⇔  γ <= (c − 2ε)/(a v_max)  (exact).
* Averaging θ = A cos ωt: the effective damping is D − bA²/4 + eA⁴/8 with D = c + M − a γ v; a
  large stable cycle (shimmy, born at a fold) exists iff min_A (...) < 0 ⇔ a γ v > c + M − b²/(8e),
  first at v_max. So the shimmy goals hold on the operating range iff
  γ <= (c + M − b²/(8e))/(a v_max) (first order in the small damping/frequency ratio ≈ 0.02).
* k only sets the frequency: the closest design changes γ alone.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dynamics import KMH
from dynamics.model import Model
from dynamics.params import ParamSpec
from optimizer import recommend

DEG = math.pi / 180
C, M, A, B, E, K = 0.3, 0.3, 0.4538, 110.0, 1e4, 158.0
V_MAX = 100.0 * KMH
GAMMA_SHIMMY = (C + M - B**2 / (8 * E)) / (A * V_MAX)  # rad, averaging
EPS = 0.05
GAMMA_MARGIN = (C - 2 * EPS) / (A * V_MAX)  # rad, exact


def toy_model() -> Model:
    specs = (
        ParamSpec("caster", "rad", 2.5 * DEG, 0.0, 10 * DEG, "caster", "geometry", "γ", "deg"),
        ParamSpec("k_s", "N/m", K, 1.0, 1e4, "stiffness", "stiffness"),
        ParamSpec("c", "-", C, 0.0, 10.0, "damping", "damping"),
        ParamSpec("M", "-", M, 0.0, 10.0, "friction-like damping", "friction"),
        ParamSpec("a", "-", A, 0.0, 10.0, "speed-caster coupling", "other"),
        ParamSpec("b", "-", B, 0.0, 1e4, "negative cubic damping", "other"),
        ParamSpec("e", "-", E, 0.0, 1e6, "quintic damping", "other"),
        ParamSpec("mu", "-", 0.8, 0.1, 1.2, "adhesion (unused)", "adhesion"),
    )

    def eq(x, p, v):
        damp = p["c"] + p["M"] - p["a"] * p["caster"] * v - p["b"] * x[0] ** 2 + p["e"] * x[0] ** 4
        return [x[1], -p["k_s"] * x[0] - damp * x[1]]

    return Model(
        name="toy_shimmy",
        title="toy",
        description="one-wheel shimmy with a fold of cycles",
        params=specs,
        state_names=("theta", "theta_dot"),
        equations=eq,
        output_names=("theta",),
        outputs=lambda x, p, v, xd: [x[0]],
        wheels=("theta",),
        axles={"axle": ("theta",)},
        adhesion_params=("mu",),
        excitation=lambda amp, ps: np.array([amp, 0.0]),
        friction_params=("M",),
        design_variables=("caster", "k_s"),
        state_bounds=(1.5, 100.0),
        output_units={"theta": "rad"},
    )


TOY = toy_model()
BOUNDS = {"caster_deg": (0.5, 4.0)}  # k_s: the generic nominal ±50 %
BASE = {"stability_report": False, "n_samples": 8, "margin_extend_kmh": 0.0, "min_caster_deg": 0.5}


def _independent_margin(ps, design_edge):
    """numpy eigvals of the toy's CasADi Jacobian at x = 0 with M = 0, 5..100 km/h."""
    p0 = ps.copy(M=0.0, **design_edge)
    re = []
    for v in np.linspace(5.0, 100.0, 191):
        lam = np.linalg.eigvals(np.asarray(TOY.jac_x(np.zeros(2), TOY.pvec(p0, v * KMH))))
        re.append(lam[np.abs(lam.imag) > 0.5].real.max())
    return -max(re)


def test_known_shimmy_optimum():
    """Margin ranked after closeness: the recommendation is the shimmy boundary in γ alone."""
    ps = TOY.param_set()
    opts = dict(BASE, priorities=("shimmy", "closeness", "margin"))
    (r,) = recommend(TOY, ps, [0.8], bounds=BOUNDS, options=opts)
    g = r.recommended["caster_deg"]
    assert r.status == "ok", r.message
    assert g == pytest.approx(math.degrees(GAMMA_SHIMMY), abs=0.1)
    assert r.recommended["k_s"] == pytest.approx(K, rel=1e-9)  # k is irrelevant: unchanged
    assert r.after.coexistence_length_kmh == 0 and r.after.max_amplitude_deg < 1.0
    assert r.before.max_amplitude_deg > 1.0  # the nominal design shimmies near 100 km/h
    assert [c.broken for c in r.local_check] and all(c.broken for c in r.local_check)


def test_known_margin_optimum_and_independent_eigenvalues():
    ps = TOY.param_set()
    (r,) = recommend(TOY, ps, [0.8], bounds=BOUNDS, options=dict(BASE, margin_required=EPS))
    assert r.status == "ok", r.message
    assert r.recommended["caster_deg"] == pytest.approx(math.degrees(GAMMA_MARGIN), rel=1e-6)
    assert r.recommended["k_s"] == pytest.approx(K, rel=1e-9)
    assert r.hopf_margin.met and r.hopf_margin.hard
    m = _independent_margin(ps, {"caster_deg": r.recommended["caster_deg"]})
    assert EPS - 1e-6 <= m <= EPS + 1e-4  # satisfied and active
    assert m == pytest.approx(r.hopf_margin.achieved, abs=1e-6)


def test_infeasible_margin_is_reported_not_raised():
    ps = TOY.param_set()
    opts = dict(BASE, margin_required=EPS, min_caster_deg=1.5)
    (r,) = recommend(TOY, ps, [0.8], bounds={"caster_deg": (1.5, 4.0)}, options=opts)
    assert r.status == "margin_unreachable"
    assert not r.hopf_margin.met and not r.hopf_margin.reachable
    assert "not reachable" in r.message
    mf = r.margin_first
    assert mf is not None
    assert mf.design["caster_deg"] == pytest.approx(1.5, abs=1e-6)  # closest to the margin
    best = (C - A * 1.5 * DEG * V_MAX) / 2  # analytic margin at γ = 1.5°
    assert mf.achieved == pytest.approx(best, abs=1e-6)
    assert r.hopf_margin.best_achievable == pytest.approx(best, abs=1e-6)
    assert _independent_margin(ps, {"caster_deg": mf.design["caster_deg"]}) == pytest.approx(
        best, abs=1e-6
    )
    # the recommendation still meets the shimmy goals (priority 1)
    assert r.after.coexistence_length_kmh == 0 and r.goals["amplitude_under_limit"]


def test_fixed_seed_gives_the_same_recommendation():
    ps = TOY.param_set()
    opts = dict(BASE, margin_required=EPS)
    a = recommend(TOY, ps, [0.8], bounds=BOUNDS, options=opts, seed=7)[0].to_dict()
    b = recommend(TOY, ps, [0.8], bounds=BOUNDS, options=opts, seed=7)[0].to_dict()
    for d in (a, b):
        d.pop("wall_seconds")
        d["evaluation_counts"].pop("stage_seconds")
        for s in d["solvers"]:
            s.pop("wall_seconds")
    assert a == b


def test_unreachable_shimmy_goal_is_reported():
    """Box above the shimmy boundary: no design removes the coexistence; the least bad one
    (smallest violation, here the smallest caster) is recommended and the result says why."""
    ps = TOY.param_set()
    opts = dict(BASE, min_caster_deg=2.3, priorities=("shimmy", "closeness", "margin"))
    (r,) = recommend(TOY, ps, [0.8], bounds={"caster_deg": (2.3, 4.0)}, options=opts)
    assert r.status == "shimmy_goal_unreachable"
    assert "No design in the box" in r.message
    assert r.recommended["caster_deg"] == pytest.approx(2.3, abs=1e-9)
    assert r.after.coexistence_length_kmh > 0
    assert r.after.coexistence_length_kmh < r.before.coexistence_length_kmh
    assert r.local_check == []  # a compromise makes no closeness claim
