"""Fast tests of the optimizer's pieces: input validation, the linearisation, the IPOPT margin
problems against brute force, sensitivities against finite differences, the batched evaluator
against run_sweep, the convex surrogate, the Pareto filter, JSON cleanliness and the CLI wiring.
"""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest

from dynamics import KMH, ParameterError
from dynamics.sweep import run_sweep
from optimizer import (
    BoundsError,
    OptionError,
    RecommendOptions,
    build_space,
    margin_nlp,
    mu_case,
    recommend,
)
from optimizer.evaluate import VERIFY, Evaluator, speed_grid
from optimizer.linear_design import LinearDesign
from optimizer.margin_nlp import margin_required_speeds, solve_margin
from optimizer.result import clean
from optimizer.space import parse_bounds_text
from optimizer.surrogate import closest_in_sublevel, fit_convex_surrogate, pareto_front


# ------------------------------------------------------------------ validation
@pytest.mark.parametrize(
    "bounds, field",
    [
        ({"caster_deg": (0.5, 20.0)}, "caster_deg"),  # outside the valid range [0, 10] deg
        ({"k_t1": (-1.0, 1e6)}, "k_t1"),  # below the valid range
        ({"caster_deg": (3.0, 2.0)}, "caster_deg"),  # empty
        ({"k_t2": (5e5, 5e5)}, "k_t2"),  # empty (degenerate)
        ({"no_such_param": (1.0, 2.0)}, "no_such_param"),
        ({"mu3": (0.2, 0.9)}, "mu3"),  # adhesion is the case, not a design variable
    ],
)
def test_bad_bounds_raise_naming_the_parameter(dual, bounds, field):
    ps = dual.param_set()
    with pytest.raises(BoundsError) as exc:
        build_space(dual, ps, bounds)
    assert exc.value.field == field
    assert field in str(exc.value)
    with pytest.raises(ParameterError):  # and recommend() raises before doing any work
        recommend(dual, ps, [0.8], bounds=bounds)


def test_min_caster_above_box_and_bad_options(dual):
    ps = dual.param_set()
    with pytest.raises(BoundsError, match="caster_deg"):
        build_space(dual, ps, {"caster_deg": (0.5, 1.0)}, min_caster_deg=2.0)
    with pytest.raises(OptionError, match="priorities"):
        recommend(dual, ps, [0.8], options={"priorities": ("shimmy", "margin")})
    with pytest.raises(OptionError, match="no_such_option"):
        recommend(dual, ps, [0.8], options={"no_such_option": 1})
    with pytest.raises(OptionError, match="weights"):
        recommend(dual, ps, [0.8], options={"weights": {"k_z1": 1.0}})
    with pytest.raises(ParameterError, match="speeds_kmh"):
        recommend(dual, ps, [0.8], speeds_kmh=(100.0, 5.0))


def test_extra_design_variable_and_edge_units(dual):
    ps = dual.param_set()
    sp = build_space(dual, ps, {"caster_deg": (1.0, 3.0), "k_z2": (5e5, 1e6)})
    assert sp.names == ("caster", "k_t1", "k_t2", "k_z2")
    assert sp.lo[0] == pytest.approx(math.radians(1.0))
    assert sp.edge(sp.nominal)["caster_deg"] == pytest.approx(2.5)
    assert parse_bounds_text(["caster_deg=0.5:4,k_t1=1e5:1.5e6"]) == {
        "caster_deg": (0.5, 4.0),
        "k_t1": (1e5, 1.5e6),
    }


def test_mu_cases(dual):
    assert mu_case(dual, 0.6) == [0.6] * 4
    assert mu_case(dual, [0.8, 0.5]) == [0.8, 0.8, 0.5, 0.5]  # per axle
    assert mu_case(dual, [0.8, 0.7, 0.6, 0.5]) == [0.8, 0.7, 0.6, 0.5]
    with pytest.raises(ParameterError, match="mu"):
        mu_case(dual, [0.8, 0.7, 0.6])
    with pytest.raises(ParameterError):
        mu_case(dual, 5.0)


# ------------------------------------------------------------------ linear part
def _brute_abscissa(model, ps, speeds_kmh):
    """Independent: numpy eigvals of the model's own CasADi Jacobian at x = 0 with M = 0."""
    p0 = ps.copy(M=0.0)
    out = []
    for v in speeds_kmh:
        lam = np.linalg.eigvals(
            np.asarray(model.jac_x(np.zeros(model.nx), model.pvec(p0, v * KMH)))
        )
        out.append(lam[np.abs(lam.imag) > 0.5].real.max())
    return np.array(out)


def test_linear_margin_matches_independent_eigenvalues(dual):
    ps = dual.with_adhesion(dual.param_set(), 0.8)
    sp = build_space(dual, ps)
    lin = LinearDesign(dual, ps, sp)
    d = sp.from_scaled(np.array([0.3, 0.7, 0.2]))
    speeds = np.array([5.0, 40.0, 100.0])
    me = lin.margins(d, speeds * KMH)
    ref = _brute_abscissa(dual, sp.apply(ps, d), speeds)
    assert np.allclose(me.abscissa[0], ref, atol=1e-9)
    # spec cross-check: friction-excluded Hopf speeds of the default truck 7.47 and 118.55 km/h
    from optimizer.verify import hopf_points

    hp = hopf_points(dual, ps, lin, sp, sp.nominal, 200.0)
    speeds_h = [h.speed_kmh for h in hp]
    assert speeds_h[0] == pytest.approx(7.47, abs=0.01)  # straight running loses stability
    assert speeds_h[-1] == pytest.approx(118.55, abs=0.01)  # and regains it
    assert hp[0].direction == "stability_lost" and hp[-1].direction == "stability_regained"


def test_sensitivities_match_finite_differences(dual):
    ps = dual.with_adhesion(dual.param_set(), 0.8)
    sp = build_space(dual, ps)
    lin = LinearDesign(dual, ps, sp)
    d0 = sp.nominal.copy()
    pair = lin.shimmy_modes(d0, 60 * KMH, band=0.0, limit=1)[0]
    g, gv = lin.eigen_sensitivity(d0, pair)
    for i in range(sp.dim):
        h = 1e-6 * sp.width[i]
        dp, dm = d0.copy(), d0.copy()
        dp[i] += h
        dm[i] -= h
        sp_ = lin.shimmy_modes(dp, 60 * KMH, band=0.0, limit=1)[0].sigma
        sm_ = lin.shimmy_modes(dm, 60 * KMH, band=0.0, limit=1)[0].sigma
        assert g[i] == pytest.approx((sp_ - sm_) / (2 * h), rel=1e-5)
    sv = lin.shimmy_modes(d0, 60 * KMH + 1e-4, band=0.0, limit=1)[0].sigma
    assert gv == pytest.approx((sv - pair.sigma) / 1e-4, rel=1e-3)
    # Hopf-speed sensitivity: shift caster, re-find the Hopf point, compare
    from optimizer.verify import hopf_points

    h0 = hopf_points(dual, ps, lin, sp, d0, 200.0)[0]
    dc = math.radians(0.01)
    d1 = d0.copy()
    d1[0] += dc
    h1 = hopf_points(dual, sp.apply(ps, d1), lin, sp, d1, 200.0)[0]
    fd = (h1.speed_kmh - h0.speed_kmh) / 0.01
    assert h0.dspeed_kmh["caster_deg"] == pytest.approx(fd, rel=2e-3)


def test_ipopt_margin_problems_against_brute_force(dual):
    """μ = 0.4: IPOPT's largest margin is no worse than a grid search over the box, and the
    closest design meeting ε is no farther than any grid design that meets it."""
    ps = dual.with_adhesion(dual.param_set(), 0.4)
    sp = build_space(dual, ps, min_caster_deg=0.75)
    lin = LinearDesign(dual, ps, sp)
    nlp_v = margin_required_speeds(5, 100, 5, 5)
    chk = margin_required_speeds(5, 100, 5, 1)
    mm = solve_margin(lin, sp, "maximise", nlp_v, chk, sp.clip(sp.nominal))
    grid = np.array(list(itertools.product(*[np.linspace(0, 1, 5)] * 3)))
    grid[:, 0] = sp.scaled_floor[0] + grid[:, 0] * (1 - sp.scaled_floor[0])
    gm = lin.margins(sp.from_scaled(grid), chk).margin
    assert mm.margin >= gm.max() - 1e-6
    eps = 0.05
    assert mm.margin > eps  # reachable at low adhesion (spec: small caster, stiff rods)
    mc = solve_margin(lin, sp, "closest", nlp_v, chk, mm.design, eps=eps)
    indep = _brute_abscissa(dual, sp.apply(ps, mc.design), chk / KMH)
    assert -indep.max() >= eps - 1e-6  # satisfied ...
    assert -indep.max() <= eps + 1e-4  # ... and active
    ok = gm >= eps
    assert ok.any()
    assert sp.distance(mc.design)[0] <= sp.distance(sp.from_scaled(grid[ok])).min() + 1e-9


def test_padded_margin_solver_gives_the_unpadded_solution(dual, monkeypatch):
    """The solver built for a multiple of PAIR_BLOCK pairs (padding slots repeat the last pair
    with their margin row unbounded) returns the design and margin of the exact-size solver."""
    ps = dual.with_adhesion(dual.param_set(), 0.8)
    sp = build_space(dual, ps)
    nlp_v = margin_required_speeds(5, 100, 5, 5)
    chk = margin_required_speeds(5, 100, 5, 1)
    start = sp.clip(sp.nominal)
    monkeypatch.setattr(margin_nlp, "_SOLVERS", type(margin_nlp._SOLVERS)())
    padded = solve_margin(LinearDesign(dual, ps, sp), sp, "maximise", nlp_v, chk, start)
    sizes = {key[3] for key in margin_nlp._SOLVERS}
    assert all(n % margin_nlp.PAIR_BLOCK == 0 for n in sizes)
    monkeypatch.setattr(margin_nlp, "PAIR_BLOCK", 1)
    exact = solve_margin(LinearDesign(dual, ps, sp), sp, "maximise", nlp_v, chk, start)
    assert padded.tracked_modes == exact.tracked_modes
    assert {key[3] for key in margin_nlp._SOLVERS} - sizes  # it did pad
    assert padded.success and exact.success
    assert padded.margin == pytest.approx(exact.margin, abs=1e-8)
    np.testing.assert_allclose(sp.to_scaled(padded.design), sp.to_scaled(exact.design), atol=1e-7)


def test_one_margin_solver_serves_every_adhesion(dual, monkeypatch):
    """The linearisation's base parameters are NLP parameters: after μ = 0.8, the μ = 0.6
    problem reuses the cached solver and gets the answer of a freshly built one (a base baked
    into the solver would return μ = 0.8's design)."""
    nlp_v = margin_required_speeds(5, 100, 5, 5)
    chk = margin_required_speeds(5, 100, 5, 1)
    monkeypatch.setattr(margin_nlp, "_SOLVERS", type(margin_nlp._SOLVERS)())

    def solve(mu):
        ps = dual.with_adhesion(dual.param_set(), mu)
        sp = build_space(dual, ps)
        return sp, solve_margin(LinearDesign(dual, ps, sp), sp, "maximise", nlp_v, chk, sp.nominal)

    _, m08 = solve(0.8)
    built = set(margin_nlp._SOLVERS)
    sp, m06 = solve(0.6)
    reused = set(margin_nlp._SOLVERS) == built
    margin_nlp._SOLVERS.clear()
    _, fresh = solve(0.6)
    assert m06.success and fresh.success
    assert m06.margin == pytest.approx(fresh.margin, abs=1e-8)
    np.testing.assert_allclose(sp.to_scaled(m06.design), sp.to_scaled(fresh.design), atol=1e-7)
    assert abs(m06.margin - m08.margin) > 1e-3  # the two adhesions really differ
    assert reused, "the μ = 0.6 problem built a new solver"


# ------------------------------------------------------------------ evaluator and surrogate
def test_batched_evaluator_equals_run_sweep(dual):
    ps = dual.with_adhesion(dual.param_set(), 0.8)
    sp = build_space(dual, ps)
    speeds = speed_grid(62.0, 66.0, 1.0)
    ev = Evaluator(dual, ps, sp, amplitude_limit_deg=1.0)
    d2 = sp.nominal * np.array([0.4, 1.0, 1.0])
    mets = ev.evaluate(np.vstack([sp.nominal, d2]), speeds, VERIFY)
    for d, met in zip([sp.nominal, d2], mets):
        rep = run_sweep(dual, sp.apply(ps, d), list(speeds), VERIFY.excitations_deg)
        assert met.coexistence_kmh == rep.protocol_coexistence_kmh
        for axle, v in rep.max_swing_deg.items():
            assert met.max_swing_deg[axle] == pytest.approx(v, abs=1e-12)
    assert ev.cases == 2 * speeds.size * 2
    assert not mets[0].shimmy_ok  # nominal truck at 62-66 km/h: coexistence (spec)


def test_convex_surrogate_finds_closest_point():
    """Feasible iff u0 + u1 >= 1 (violation 1 − u0 − u1); nominal (0, 0), cost (1, 3):
    the closest feasible point is (1, 0)."""
    rng = np.random.default_rng(0)
    u = rng.random((60, 2))
    s = u.sum(axis=1)
    y = np.maximum(0.0, 1.0 - s)
    q = fit_convex_surrogate(u, y, s >= 1.0, np.zeros(2), tau=0.0)
    assert q is not None
    us, status, _ = closest_in_sublevel(
        q, np.zeros(2), np.array([1.0, 3.0]), np.zeros(2), np.ones(2), tau=0.0
    )
    assert status.startswith("optimal")
    assert us == pytest.approx([1.0, 0.0], abs=0.08)


def test_pareto_front():
    obj = np.array([[0, 5, 1], [1, 1, 0], [2, 1, 0], [0.5, 6, 2], [0, 5, 1]])
    assert list(pareto_front(obj)) == [0, 1]


def test_clean_removes_nan():
    out = clean({"a": float("nan"), "b": [np.float64(np.inf), np.int64(2)], "c": np.array([1.0])})
    assert out == {"a": None, "b": [None, 2], "c": [1.0]}
    json.dumps(out, allow_nan=False)


# ------------------------------------------------------------------ CLI
def test_cli_parses_and_prints_json(monkeypatch, capsys):
    from app import cli
    from app.commands import recommend as cmd

    seen = {}

    class Fake:
        def __init__(self, mu):
            self.mu = mu

        def to_dict(self):
            return {"mu": self.mu}

    def fake(model, ps, cases, bounds, speeds, options, progress, seed):
        seen.update(cases=cases, bounds=bounds, speeds=speeds, options=options, seed=seed)
        progress(1.0)
        return [Fake(c) for c in cases]

    monkeypatch.setattr(cmd, "recommend", fake)
    argv = [
        "recommend",
        "--mu",
        "0.4,0.6,0.8/0.5",
        "--bounds",
        "caster_deg=0.5:4",
        "--speeds",
        "10:90",
        "--seed",
        "3",
        "--min-caster",
        "1.0",
        "--weights",
        "k_t1=2",
        "--priorities",
        "margin,shimmy,closeness",
        "--json",
        "--no-progress",
    ]
    assert cli.main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    # the API's result body: {"recommendations": [...]}, one object per adhesion case
    assert out == {"recommendations": [{"mu": [0.4]}, {"mu": [0.6]}, {"mu": [0.8, 0.5]}]}
    assert seen["cases"] == [[0.4], [0.6], [0.8, 0.5]]
    assert seen["bounds"] == {"caster_deg": (0.5, 4.0)}
    assert seen["speeds"] == (10.0, 90.0)
    assert seen["seed"] == 3
    assert seen["options"]["min_caster_deg"] == 1.0
    assert seen["options"]["weights"] == {"k_t1": 2.0}
    assert seen["options"]["priorities"] == ("margin", "shimmy", "closeness")


def test_options_defaults_are_valid():
    o = RecommendOptions().validate()
    assert o.priorities[-1] == "closeness"
    assert 0 < o.local_step < 1
