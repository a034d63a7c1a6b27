"""Calibration: synthetic recovery, identifiability, exact derivatives, bad input.

Synthetic data come from the model itself at known parameters (periodic orbits found by
simulation + shooting, folds by the stability report) with seeded noise, or from a closed form
(the Hopf normal form, whose cycle radius is sqrt(λ / (M g))). Settings are coarse (few starts,
few speeds); the benchmark ``bench/calibrate.py`` runs the full-size figures.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from dynamics import KMH, ParamSpec, get_model
from dynamics.continuation import stability_report
from dynamics.continuation.track import fold_speed_sensitivity, track_fold
from dynamics.orbits import find_orbit, shoot
from dynamics.orbits.sensitivity import orbit_sensitivity
from optimizer.calibration import (
    CalibrationSettings,
    DataError,
    FitSetupError,
    calibrate,
    parse_csv,
    parse_rows,
    uncertainty_box,
)
from optimizer.calibration import residuals as residuals_mod
from tests.support.toy_models import planar_model

ROOT = Path(__file__).resolve().parents[2]
FAST = CalibrationSettings(n_starts=2, settle_min_s=20.0)


@pytest.fixture(scope="module")
def dual():
    return get_model("dual_axle_9dof")


def _amplitude_rows(model, truth: dict, speeds, wheels, seed: int, rel: float = 0.01):
    ps = model.param_set(truth)
    rng = np.random.default_rng(seed)
    rows = []
    for v in speeds:
        orb = find_orbit(model, ps, v * KMH, excitation_rad=math.radians(10.0), t_settle=60.0)
        assert orb.converged and orb.stable, orb.message
        for w in wheels:
            a = math.degrees(orb.amplitude_of(w))
            s = rel * a
            rows.append(
                dict(
                    quantity="amplitude_deg",
                    speed_kmh=v,
                    excitation_deg=10.0,
                    wheel=w,
                    value=a + s * rng.standard_normal(),
                    sigma=s,
                )
            )
    return rows


def _inside(ci, x) -> bool:
    return ci is not None and ci[0] is not None and ci[1] is not None and ci[0] <= x <= ci[1]


# ----------------------------------------------------------------------------- recovery
def test_recovers_M_from_the_shipped_example(dual):
    """examples/calibration/synthetic_M.csv: M = 60 N·m, six speeds × two wheels, 1 % noise."""
    data = parse_csv((ROOT / "examples/calibration/synthetic_M.csv").read_text(), dual)
    res = calibrate(dual, dual.param_set(), data, ["M"], settings=FAST).to_dict()
    m = res["parameters"]["M"]
    assert res["status"] == "ok"
    assert abs(m["value"] - 60.0) / 60.0 < 0.02
    assert _inside(m["ci95"], 60.0) and _inside(m["ci95_profile"], 60.0)
    assert m["identifiable"] and not m["at_bound"]
    assert res["dof"] == 11 and 0.0 < res["p_value"] <= 1.0
    assert res["multistart"]["starts"] == 2 and res["multistart"]["best_share"] == 1.0
    # the residuals are those of the fitted model, row by row
    for r in res["residuals"]:
        assert r["residual"] == pytest.approx((r["model"] - r["value"]) / r["sigma"], rel=1e-9)
    assert uncertainty_box(res)["M"] == tuple(m["ci95_profile"])


def test_recovers_M_and_a_damping(dual):
    """Two parameters: M and the axle-2 kingpin damping c_l2 (four speeds × two wheels)."""
    truth = {"M": 60.0, "c_l2": 120.0}
    rows = _amplitude_rows(dual, truth, (22, 32, 42, 52), ("theta1", "theta3"), seed=4)
    res = calibrate(dual, dual.param_set(), parse_rows(rows, dual), ["M", "c_l2"], settings=FAST)
    d = res.to_dict()
    for name, x in truth.items():
        p = d["parameters"][name]
        assert _inside(p["ci95_profile"], x), (name, p)
        assert p["identifiable"]
    assert abs(d["parameters"]["c_l2"]["value"] - 120.0) / 120.0 < 0.02
    c = d["correlation"]["matrix"]
    assert c[0][0] == pytest.approx(1.0) and -1.0 < c[0][1] < 1.0


def test_recovers_M_from_two_fold_speeds(dual):
    """Fold-speed data only: the two folds of the μ = 0.8 isola at M = 60, σ = 0.3 km/h."""
    rep = stability_report(dual, dual.param_set({"M": 60.0}), 5 * KMH, 100 * KMH)
    assert len(rep.folds_kmh) == 2
    rng = np.random.default_rng(5)
    rows = [
        dict(quantity="fold_kmh", value=v + 0.3 * rng.standard_normal(), sigma=0.3)
        for v in rep.folds_kmh
    ]
    res = calibrate(dual, dual.param_set(), parse_rows(rows, dual), ["M"], settings=FAST)
    m = res.to_dict()["parameters"]["M"]
    assert abs(m["value"] - 60.0) / 60.0 < 0.02
    assert _inside(m["ci95_profile"], 60.0)


# ----------------------------------------------------------------------------- identifiability
def _hopf_model():
    """Hopf normal form with the friction-like cubic term M·g: cycle radius sqrt(λ/(M g)),
    λ = 0.05·v, period 1 s. Only the product M·g is seen by any amplitude."""

    def eq(x, p, v):
        lam = 0.05 * v
        r2 = x[0] ** 2 + x[1] ** 2
        k = p["M"] * p["g"]
        om = 2 * math.pi
        return [lam * x[0] - om * x[1] - k * r2 * x[0], om * x[0] + lam * x[1] - k * r2 * x[1]]

    params = (
        ParamSpec("M", "N·m", 1.0, 0.0, 100.0, "cubic amplitude"),
        ParamSpec("g", "-", 1.0, 0.0, 100.0, "scale that only multiplies M"),
    )
    return planar_model("test_calib_scaling", "scaled cubic", params, eq, state_bounds=(50, 50))


def _radius_rows(M: float, speeds, seed: int):
    rng = np.random.default_rng(seed)
    rows = []
    for v in speeds:
        a = math.degrees(math.sqrt(0.05 * v * KMH / M))
        rows.append(
            dict(
                quantity="amplitude_deg",
                speed_kmh=v,
                excitation_deg=30.0,
                wheel="x",
                value=a * (1 + 0.01 * rng.standard_normal()),
                sigma=0.01 * a,
            )
        )
    return rows


TOY = CalibrationSettings(n_starts=2, settle_min_s=15.0, settle_max_s=60.0, profile_first_step=0.2)


def test_closed_form_recovery_and_scaling_partner_not_identifiable():
    model = _hopf_model()
    data = parse_rows(_radius_rows(1.3, (20, 40, 60), seed=6), model)
    one = calibrate(model, model.param_set(), data, ["M"], settings=TOY).to_dict()
    assert abs(one["parameters"]["M"]["value"] - 1.3) / 1.3 < 0.02
    assert _inside(one["parameters"]["M"]["ci95_profile"], 1.3)
    # M·g = 1 and boxes [1/2, 2] for both: g = 1/M can follow M across the whole box
    data = parse_rows(_radius_rows(1.0, (20, 40, 60), seed=6), model)
    two = calibrate(model, model.param_set(), data, ["M", "g"], settings=TOY).to_dict()
    for name in ("M", "g"):
        p = two["parameters"][name]
        assert not p["identifiable"] and p["flat_side"] == "both", p
        assert p["ci95_profile"] is None and p["ci95"] is None  # no interval made up
        assert "not identifiable" in p["message"]
    prof = two["profiles"]["M"]["delta_chi2"]
    assert max(prof) < 0.1  # flat: g = 1/M follows
    box = uncertainty_box(two)
    assert box["M"] == tuple(two["parameters"]["M"]["bounds"])


def test_tyre_curvature_pair_not_identifiable_at_one_load(dual):
    """mf_a6 from amplitudes at one speed, with mf_a8: at the one tyre load only
    E = a6·Fz² + a7·Fz + a8 enters, so a6 is not identifiable (both sides flat). (mf_a6 alone
    *is* identifiable from one speed here: E shapes the force at the big cycle's slip.)"""
    rows = _amplitude_rows(dual, {}, (40,), ("theta1", "theta3"), seed=7)
    res = calibrate(
        dual,
        dual.param_set(),
        parse_rows(rows, dual),
        ["mf_a6", "mf_a8"],
        bounds={"mf_a6": (-0.01, 0.01)},
        settings=FAST.with_(n_starts=1),
    ).to_dict()
    p = res["parameters"]["mf_a6"]
    assert not p["identifiable"] and p["flat_side"] == "both"
    assert p["ci95_profile"] is None and p["ci95"] is None


# ----------------------------------------------------------------------------- exact derivatives
def test_orbit_derivatives_match_finite_differences(dual):
    ps = dual.param_set()
    v = 40 * KMH
    orb = find_orbit(dual, ps, v, excitation_rad=math.radians(10.0))
    names = ["M", "c_l1", "mf_a6"]
    D = np.zeros((dual.np_full, 3))
    for i, n in enumerate(names):
        D[dual.index(n), i] = 1.0
    se = orbit_sensitivity(dual, orb, dual.pvec(ps, v), D)
    for i, n in enumerate(names):
        e = 1e-3 * max(1.0, abs(ps.values[n]))
        o = [
            shoot(dual, ps.copy(**{n: ps.values[n] + s * e}), v, orb.x0, orb.period_s, tol=1e-11)
            for s in (1, -1)
        ]
        fd_T = (o[0].period_s - o[1].period_s) / (2 * e)
        fd_A = (o[0].amplitude - o[1].amplitude) / (2 * e)
        assert se.period[i] == pytest.approx(fd_T, rel=1e-3)
        assert np.allclose(se.amplitude[:, i], fd_A, rtol=1e-3, atol=1e-9)


def test_fold_speed_derivative_matches_finite_differences(dual):
    ps = dual.param_set()
    rep = stability_report(dual, ps, 50 * KMH, 90 * KMH, n_probe=4)
    br = next(b for b in rep.branches if b.folds)
    f = br.folds[-1]
    tf = track_fold(dual, ps, f.x0, f.period_s, f.speed, br.scale)
    assert tf.ok
    D = np.zeros((dual.np_full, 2))
    D[dual.index("M"), 0] = D[dual.index("c_l1"), 1] = 1.0
    dv = fold_speed_sensitivity(dual, ps, tf, D)
    for i, n in enumerate(("M", "c_l1")):
        e = 1e-3 * ps.values[n]
        v = [
            track_fold(
                dual, ps.copy(**{n: ps.values[n] + s * e}), tf.x0, tf.period_s, tf.speed, tf.scale
            ).speed
            for s in (1, -1)
        ]
        assert dv[i] == pytest.approx((v[0] - v[1]) / (2 * e), rel=1e-4)
    assert dv[0] < 0  # more friction: the upper fold moves down


# ----------------------------------------------------------------------------- bad input
HEADER = "quantity,speed_kmh,mu,excitation_deg,wheel,value,sigma\n"


@pytest.mark.parametrize(
    ("line", "column", "words"),
    [
        ("amplitude_deg,40,,10,theta1,3.0,-0.1", "sigma", "> 0"),
        ("speed_deg,40,,10,theta1,3.0,0.1", "quantity", "unknown quantity"),
        ("amplitude_deg,40,,10,theta9,3.0,0.1", "wheel", "unknown wheel"),
        ("amplitude_deg,900,,10,theta1,3.0,0.1", "speed_kmh", "speed range"),
        ("amplitude_deg,40,,10,theta1,,0.1", "value", "missing value"),
        ("amplitude_deg,40,2.5,10,theta1,3.0,0.1", "mu", "outside"),
        ("fold_kmh,40,,,,60,0.3", "speed_kmh", "does not apply"),
    ],
)
def test_bad_rows_name_row_and_column(dual, line, column, words):
    text = HEADER + "amplitude_deg,40,,10,theta1,3.0,0.1\n" + line + "\n"
    with pytest.raises(DataError) as ei:
        parse_csv(text, dual)
    e = ei.value
    assert (e.row, e.column) == (2, column)
    assert "row 2 (line 3)" in str(e) and f"column {column}" in str(e) and words in str(e)
    with pytest.raises(DataError) as ej:  # the same row as JSON: rows.<index>.<column>
        parse_rows([dict(zip(HEADER.strip().split(","), line.split(",")))], dual)
    assert ej.value.field == f"rows.0.{column}"


def test_a_fit_that_cannot_start_is_rejected_before_any_work(dual, monkeypatch):
    data = parse_csv((ROOT / "examples/calibration/synthetic_M.csv").read_text(), dual)

    def no_work(*a, **k):
        raise AssertionError("evaluated")

    monkeypatch.setattr(residuals_mod.Problem, "evaluate", no_work)
    for fit, bounds, field in (
        (["M"], {"M": (60.0, 90.0)}, "bounds.M"),  # excludes the default 52.5
        (["M"], {"M": (90.0, 60.0)}, "bounds.M"),
        (["nonsense"], None, "fit.nonsense"),
        (["mu1"], None, "fit.mu1"),
        (["M"], {"c_l1": (1.0, 2.0)}, "bounds.c_l1"),
    ):
        with pytest.raises(FitSetupError) as ei:
            calibrate(dual, dual.param_set(), data, fit, bounds)
        assert ei.value.field == field
