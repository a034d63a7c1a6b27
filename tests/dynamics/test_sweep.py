"""Sweep protocol, metrics and the `shimmy sweep` CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.cli import main
from app.ranges import parse_range
from dynamics import KMH, ParameterError
from dynamics.continuation import stability_report
from dynamics.metrics import intervals_from_mask, protocol_coexistence
from dynamics.sweep import run_sweep


def _cli_json(capsys, *args: str) -> dict:
    assert main(["sweep", "--no-progress", "--json", *args]) == 0
    return json.loads(capsys.readouterr().out)


def test_acceptance_65kmh_two_attractors(capsys):
    d = _cli_json(capsys, "--mu", "0.8", "--speeds", "65:65:1", "--excitations", "2,10")
    amp = d["amplitude_deg"]
    assert d["speeds_kmh"] == [65.0] and d["excitations_deg"] == [2.0, 10.0]
    assert amp["theta1"][0][0] < 0.05  # 2 deg decays to straight running
    # spec, "Behaviour": 1.74° and 5.68°, two decimals (±0.005°); RK4 at 1 ms is good to 1e-5° and
    # the convergence rule to 1e-3° + 5e-4 × amplitude (≤ 0.004°), so the quoted digits must hold
    assert amp["theta1"][0][1] == pytest.approx(1.74, abs=0.005)
    assert amp["theta3"][0][1] == pytest.approx(5.68, abs=0.005)
    assert amp["theta3"][0][1] > amp["theta1"][0][1]  # axle 2 swings more (paper)
    assert d["converged"] == [[True, True]]
    assert d["protocol_coexistence_kmh"] == {"axle1": [[65.0, 65.0]], "axle2": [[65.0, 65.0]]}
    assert d["max_swing_deg"]["axle2"] == pytest.approx(amp["theta3"][0][1])


@pytest.fixture(scope="module")
def mu_sweeps(dual):
    ps = dual.param_set()
    speeds = np.arange(5.0, 100.0 + 1e-9, 2.5)
    return {mu: run_sweep(dual, ps, speeds, (2.0, 10.0), mu=mu) for mu in (0.8, 0.6, 0.5, 0.4)}


def test_lower_adhesion_never_increases_max_swing(mu_sweeps):
    mus = sorted(mu_sweeps, reverse=True)
    for axle in ("axle1", "axle2"):
        swings = [mu_sweeps[mu].max_swing_deg[axle] for mu in mus]
        assert all(b <= a + 1e-9 for a, b in zip(swings, swings[1:])), (axle, swings)
    assert mu_sweeps[0.8].max_swing_deg["axle2"] > 1.0  # there is shimmy to shrink


def test_no_shimmy_at_mu_04(mu_sweeps):
    rep = mu_sweeps[0.4]
    for wheel, rows in rep.amplitude_deg.items():
        assert max(max(r) for r in rows) < 0.05, wheel
    assert rep.protocol_coexistence_kmh == {"axle1": [], "axle2": []}


def _protocol_length(rep) -> float:
    return sum(hi - lo for lo, hi in rep.protocol_coexistence_kmh["axle2"])


def test_protocol_coexistence_does_not_shrink_from_mu_08_to_06(mu_sweeps):
    """The protocol measure (speeds where 2° and 10° end on different attractors) is no
    monotone trend: from μ 0.8 to 0.6 it grows (the paper's own tables show the same,
    17–27.5 + 62–90.5 vs 21.5–75.5 km/h), below 0.6 it shrinks and it vanishes at 0.4. The
    measure that shrinks with adhesion is the attractor coexistence (next test)."""
    lengths = {mu: _protocol_length(rep) for mu, rep in mu_sweeps.items()}
    assert mu_sweeps[0.8].protocol_coexistence_kmh["axle2"]  # spec: coexistence at μ = 0.8
    assert lengths[0.6] > lengths[0.8] > 0, lengths  # grows between 0.8 and 0.6 ...
    assert lengths[0.4] == 0 and lengths[0.4] < lengths[0.5] < lengths[0.6], (
        lengths
    )  # ... then shrinks


def test_attractor_coexistence_shrinks_with_adhesion(dual):
    """Spec trend "lower adhesion shrinks ... the speed range of multiple attractors, which
    vanish at μ = 0.4", read on the attractor coexistence of the stability report (stable
    straight running and a stable cycle at once, from the branches: independent of any
    excitation protocol). Each lower μ's interval lies inside the one above."""
    ps = dual.param_set()
    co = {
        mu: stability_report(dual, dual.with_adhesion(ps, mu), 1 * KMH, 120 * KMH).coexistence_kmh
        for mu in (0.8, 0.6, 0.5, 0.4)
    }
    assert co[0.4] == [], co
    for hi_mu, lo_mu in ((0.8, 0.6), (0.6, 0.5)):
        assert len(co[hi_mu]) == len(co[lo_mu]) == 1, co
        (a, b), (c, d) = co[hi_mu][0], co[lo_mu][0]
        assert a < c < d < b, (hi_mu, co[hi_mu], lo_mu, co[lo_mu])  # strictly nested
    assert co[0.8][0][0] < 65.0 < co[0.8][0][1]  # spec: excitation-dependent at 60–70 km/h


def test_second_axle_adhesion_matters_more(dual):
    """Spec trend: lowering μ on axle 2 changes the shimmy more than lowering it on axle 1."""
    ps = dual.param_set()
    speeds = [40.0, 55.0]
    base = run_sweep(dual, ps, speeds, (10.0,), mu=0.8).max_swing_deg["axle2"]
    low1 = run_sweep(dual, ps, speeds, (10.0,), mu=[0.5, 0.5, 0.8, 0.8]).max_swing_deg["axle2"]
    low2 = run_sweep(dual, ps, speeds, (10.0,), mu=[0.8, 0.8, 0.5, 0.5]).max_swing_deg["axle2"]
    assert abs(base - low2) > abs(base - low1)


def test_smaller_caster_suppresses_shimmy(dual):
    speeds = [40.0, 65.0]
    big = run_sweep(dual, dual.param_set(), speeds, (10.0,), mu=0.8).max_swing_deg["axle2"]
    small = run_sweep(dual, dual.param_set({"caster_deg": 1.0}), speeds, (10.0,), mu=0.8)
    assert small.max_swing_deg["axle2"] < big


def test_protocol_coexistence_threshold_rule():
    # speeds × excitations × wheels, amplitudes in degrees
    amp = np.array(
        [
            [[0.0, 0.0], [0.04, 0.0]],  # differ by 0.04 deg < 0.05: same attractor
            [[0.0, 0.0], [0.06, 0.0]],  # 0.06 > max(0.05, 5 %): different
            [[2.0, 2.0], [2.09, 2.0]],  # 0.09 < 5 % of 2.09 (0.1045): same
            [[2.0, 2.0], [2.0, 2.2]],  # 0.2 > 5 % of 2.2 in the second wheel: different
        ]
    )
    valid = np.ones((4, 2), dtype=bool)
    assert protocol_coexistence(amp, valid).tolist() == [False, True, False, True]
    valid[3, 1] = False  # a failed case never makes a coexistence claim
    assert protocol_coexistence(amp, valid).tolist() == [False, True, False, False]


def test_intervals_and_ranges():
    assert intervals_from_mask([1, 2, 3, 4, 5], [0, 1, 1, 0, 1]) == [[2.0, 3.0], [5.0, 5.0]]
    assert intervals_from_mask([1, 2], [0, 0]) == []
    assert parse_range("5:6:0.5") == [5.0, 5.5, 6.0]
    assert parse_range("2,10") == [2.0, 10.0]
    with pytest.raises(ParameterError):
        parse_range("5:1:1")


@pytest.mark.parametrize(
    "args,field",
    [
        (["--set", "nonsense=1"], "nonsense"),
        (["--set", "caster_deg=abc"], "caster_deg"),
        (["--set", "caster_deg=45"], "caster_deg"),
        (["--set", "I1=-3"], "I1"),
        (["--set", "k_t1=nan"], "k_t1"),
        (["--mu", "1.7"], "mu1"),
        (["--mu", "0.8,0.8"], "mu"),
        (["--speeds", "a:b"], "speeds"),
    ],
)
def test_bad_input_names_the_parameter(capsys, args, field):
    assert main(["sweep", "--no-progress", "--speeds", "65", *args][:]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"shimmy: error: {field}:"), err


def test_sweep_plot_written(tmp_path, capsys):
    out = tmp_path / "sweep.png"
    assert main(["sweep", "--no-progress", "--speeds", "60,65", "--plot", str(out)]) == 0
    assert out.stat().st_size > 10_000
    assert "protocol coexistence" in capsys.readouterr().out
