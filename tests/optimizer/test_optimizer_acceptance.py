"""Acceptance on the default truck, μ = 0.4 … 0.8 (slow: one full recommendation per μ).

Every check recomputes its evidence independently of the optimizer: run_sweep for the nonlinear
goals and numpy eigenvalues of the model's own CasADi Jacobian (x = 0, M = 0) for the margin.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from app.ranges import parse_range
from dynamics import KMH
from dynamics.continuation import stability_report
from dynamics.sweep import run_sweep
from optimizer import RecommendOptions, recommend

pytestmark = pytest.mark.slow

MUS = (0.4, 0.5, 0.6, 0.7, 0.8)
OPTS = RecommendOptions()
LIMIT = OPTS.amplitude_limit_deg
#: The default design box of the dual-axle truck (edge units).
BOX = {"caster_deg": (0.5, 4.0), "k_t1": (1.0e5, 1.5e6), "k_t2": (1.0e5, 1.5e6)}


@pytest.fixture(scope="module")
def results(dual):
    recs = recommend(dual, dual.param_set(), list(MUS), seed=0)
    return dict(zip(MUS, recs))


def _ps(dual, mu, design_edge):
    return dual.with_adhesion(dual.param_set(design_edge), mu)


def _margin(dual, ps, lo_kmh, hi_kmh):
    """−max Re λ of the oscillatory eigenvalues, friction excluded, on a 0.5 km/h grid."""
    p0 = ps.copy(M=0.0)
    worst = -np.inf
    for v in np.arange(lo_kmh, hi_kmh + 1e-9, 0.5):
        J = np.asarray(dual.jac_x(np.zeros(dual.nx), dual.pvec(p0, v * KMH)))
        lam = np.linalg.eigvals(J)
        worst = max(worst, lam[np.abs(lam.imag) > 0.5].real.max())
    return -worst


def _shimmy_broken(rep) -> bool:
    coex = any(rep.protocol_coexistence_kmh.values())
    return coex or max(rep.max_swing_deg.values()) > LIMIT or bool(rep.failures)


def test_default_truck_facts(dual, results):
    """The "before" report of the nominal truck at μ = 0.8 against evidence the optimizer did not
    produce: a fresh run of the sweep protocol, the spec and the continuation. (Its numbers as
    such are pinned, as regression pins, in tests/dynamics/test_regression_pins.py.)"""
    assert dual.design_bounds == BOX
    for name, (lo, hi) in BOX.items():  # the recommendation searched that box
        assert results[0.8].bounds[name] == pytest.approx([lo, hi], rel=1e-12)
    b = results[0.8].before
    # the verification is exactly `shimmy sweep`'s protocol: a fresh run_sweep agrees exactly
    ps = _ps(dual, 0.8, {})
    ref = run_sweep(dual, ps, parse_range("5:100:0.5"), (2.0, 10.0))
    assert b.max_swing_deg == ref.max_swing_deg
    assert b.protocol_coexistence_kmh == ref.protocol_coexistence_kmh
    # spec ("Behaviour"): at 65 km/h 10° settles on max|θ3| ≈ 5.68°, 2° decays: the largest axle-2
    # swing is at least that, and 65 km/h lies in a protocol coexistence interval
    assert b.max_swing_deg["axle2"] >= 5.68 - 0.005  # the spec quotes two decimals
    assert any(lo <= 65.0 <= hi for lo, hi in b.protocol_coexistence_kmh["axle2"])
    # second method: every protocol interval lies inside the attractor coexistence that the
    # continuation finds from the branches (no excitation protocol involved)
    co = stability_report(dual, ps, 1 * KMH, 120 * KMH).coexistence_kmh
    for axle, ivs in b.protocol_coexistence_kmh.items():
        for lo, hi in ivs:
            assert any(a <= lo and hi <= c for a, c in co), (axle, lo, hi, co)


@pytest.mark.parametrize("mu", MUS)
def test_swing_reduced_and_coexistence_removed(dual, results, mu):
    r = results[mu]
    assert r.status != "verification_failed", r.message
    b, a = r.before, r.after
    shimmy_before = b.max_amplitude_deg > LIMIT or b.coexistence_length_kmh > 0
    if shimmy_before:
        assert a.max_amplitude_deg < b.max_amplitude_deg
        for axle in a.max_swing_deg:
            assert a.max_swing_deg[axle] < b.max_swing_deg[axle]
    else:  # nothing to reduce: the result says so, and it stays shimmy-free
        assert "no shimmy" in r.message
        assert a.max_amplitude_deg <= LIMIT
    if r.status == "shimmy_goal_unreachable":
        assert "No design in the box" in r.message
    else:
        assert not any(a.protocol_coexistence_kmh.values())
        assert a.max_amplitude_deg <= LIMIT
        assert r.goals["no_coexistence"] and r.goals["amplitude_under_limit"]
    # independent fresh sweep (run_sweep, 1 km/h) at the recommended design
    rep = run_sweep(dual, _ps(dual, mu, r.recommended), parse_range("5:100:1"), (2.0, 10.0))
    assert not _shimmy_broken(rep)
    assert max(rep.max_swing_deg.values()) < max(b.max_swing_deg.values()) + 1e-9


@pytest.mark.parametrize("mu", MUS)
def test_not_a_corner_and_locally_closest(dual, results, mu):
    r = results[mu]
    lo_hi = {k: BOX[k] for k in r.recommended}
    at_bound = [
        math.isclose(v, lo_hi[k][0], rel_tol=1e-6) or math.isclose(v, lo_hi[k][1], rel_tol=1e-6)
        for k, v in r.recommended.items()
    ]
    assert not all(at_bound), f"recommendation {r.recommended} is a corner of the box"
    changed = [k for k, v in r.recommended.items() if abs(v - r.nominal[k]) > 1e-9 * abs(v)]
    if r.status == "nominal_ok":
        assert not changed
        return
    assert changed
    lo, hi = r.hopf_margin.speeds_kmh
    for k in changed:  # move 20 % of the change back toward nominal: some goal must break
        moved = dict(r.recommended)
        moved[k] = r.recommended[k] + 0.2 * (r.nominal[k] - r.recommended[k])
        ps = _ps(dual, mu, moved)
        if r.hopf_margin.hard and _margin(dual, ps, lo, hi) < r.hopf_margin.required:
            continue  # the margin breaks
        rep = run_sweep(dual, ps, parse_range("5:100:1"), (2.0, 10.0))
        assert _shimmy_broken(rep), f"moving {k} to {moved[k]:.6g} breaks no goal"


def test_margin_active_or_satisfied(dual, results):
    for mu, r in results.items():
        hm = r.hopf_margin
        lo, hi = hm.speeds_kmh
        m_rec = _margin(dual, _ps(dual, mu, r.recommended), lo, hi)
        assert m_rec == pytest.approx(hm.achieved, abs=2e-3)
        if hm.met:
            assert m_rec >= hm.required - 1e-6
            if hm.hard and r.before.margin.achieved < hm.required:
                assert m_rec <= hm.required + 2e-3  # active: no farther from nominal than needed
        else:
            assert m_rec < hm.required
            assert not hm.reachable and r.margin_first is not None
            mf = r.margin_first
            m_mf = _margin(dual, _ps(dual, mu, mf.design), lo, hi)
            assert m_mf == pytest.approx(mf.achieved, abs=2e-3)
            assert m_mf >= m_rec
            # no admissible grid design beats the margin-first design
            box = [
                np.linspace(max(OPTS.min_caster_deg, BOX["caster_deg"][0]), 4.0, 3),
                np.linspace(*BOX["k_t1"], 3),
                np.linspace(*BOX["k_t2"], 3),
            ]
            for g, k1, k2 in itertools.product(*box):
                ps = _ps(dual, mu, {"caster_deg": g, "k_t1": k1, "k_t2": k2})
                assert _margin(dual, ps, lo, hi) <= m_mf + 1e-6
    # the brief: reachable at low adhesion, not at μ = 0.8 within the default box
    assert results[0.4].hopf_margin.reachable and results[0.4].hopf_margin.met
    assert not results[0.8].hopf_margin.reachable and results[0.8].margin_first is not None
