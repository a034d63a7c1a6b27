"""The CLI's stability-report plot draws what its JSON says: every Hopf point (both friction
treatments, both directions) is in the plot's data, no drawn amplitude is below zero, straight
running has its own colour, and the title carries the variant."""

from __future__ import annotations

import json

import matplotlib
import pytest

from app.cli import main
from dynamics import plots

matplotlib.use("Agg")


@pytest.fixture(scope="module")
def cli_plot(tmp_path_factory):
    """``shimmy analyze --mu 0.6 --set caster_deg=2.6 --json --plot``: its JSON and the figure
    it drew (captured from dynamics.plots)."""
    out = tmp_path_factory.mktemp("plot")
    figs = []
    orig = plots.analysis_figure

    def keep(*a, **kw):
        fig = orig(*a, **kw)
        figs.append(fig)
        return fig

    mp = pytest.MonkeyPatch()
    mp.setattr(plots, "analysis_figure", keep)
    import contextlib
    import io

    buf = io.StringIO()
    argv = ["analyze", "--mu", "0.6", "--set", "caster_deg=2.6", "--speeds", "1:120:1"]
    with contextlib.redirect_stdout(buf):
        rc = main([*argv, "--json", "--no-progress", "--plot", str(out / "a.png")])
    mp.undo()
    assert rc == 0 and (out / "a.png").stat().st_size > 0
    return json.loads(buf.getvalue()), figs[0]


def _lines(fig, gid=None):
    return [ln for ax in fig.axes for ln in ax.get_lines() if gid is None or ln.get_gid() == gid]


def test_every_hopf_point_of_the_json_is_drawn(cli_plot):
    rep, fig = cli_plot
    hopf = rep["hopf_points"]
    assert len(hopf) >= 3  # μ = 0.6 has Hopf points with other unstable modes too
    drawn = [float(x) for ln in _lines(fig, "hopf") for x in ln.get_xdata()]
    for h in hopf:
        assert any(abs(x - h["speed_kmh"]) < 1e-9 for x in drawn), h
    # ▲ where stability is lost, ▼ where it is regained
    for ln in _lines(fig, "hopf"):
        x = float(ln.get_xdata()[0])
        h = min(hopf, key=lambda h: abs(h["speed_kmh"] - x))
        assert ln.get_marker() == ("^" if h["direction"] == "stability_lost" else "v")


def test_no_drawn_amplitude_is_below_zero(cli_plot):
    _, fig = cli_plot
    for ln in _lines(fig):
        ys = [float(y) for y in ln.get_ydata()]
        assert all(y >= 0 for y in ys), (ln.get_gid(), min(ys, default=0))
    for ax in fig.axes:
        assert ax.get_ylim()[0] >= 0


def test_straight_running_has_its_own_colour_and_the_title_the_variant(cli_plot):
    _, fig = cli_plot
    straight = {ln.get_color() for ln in _lines(fig, "straight")}
    cycles = {ln.get_color() for ln in _lines(fig, "cycle")}
    assert straight and not straight & cycles
    title = fig._suptitle.get_text()
    assert "μ = 0.6" in title and "caster_deg = 2.6 deg" in title


def test_unstable_speeds_do_not_depend_on_the_equilibrium_grid(cli_plot):
    """The friction-excluded unstable band from the report on its 1 km/h grid equals the band
    from the same report with its equilibrium curves sampled at the range's ends only (as the
    optimizer's stability reports are): both follow the Hopf points' directions."""
    import copy

    from dynamics.analysis import AnalysisReport
    from dynamics.dataload import from_dict
    from dynamics.explain import unstable_kmh

    rep, _ = cli_plot
    fine = unstable_kmh(from_dict(AnalysisReport, rep), "excluded")
    coarse_d = copy.deepcopy(rep)
    for e in coarse_d["equilibrium"]:
        e["speeds_kmh"] = [e["speeds_kmh"][0], e["speeds_kmh"][-1]]
        e["max_real_per_s"] = [e["max_real_per_s"][0], e["max_real_per_s"][-1]]
        e["stable_kmh"] = [[e["speeds_kmh"][0], e["speeds_kmh"][-1]]]  # what 2 samples say
    coarse = unstable_kmh(from_dict(AnalysisReport, coarse_d), "excluded")
    assert fine and coarse == fine
    # each band starts where stability is lost and ends where it is regained (or at the range)
    lost = {h["speed_kmh"] for h in rep["hopf_points"] if h["friction"] == "excluded"}
    lo, hi = rep["speed_range_kmh"]
    for a, b in fine:
        assert a in lost | {lo} and b in lost | {hi}, (a, b)
    # the grid curve agrees where it resolves the band: unstable at 1 km/h samples inside
    eq = next(e for e in rep["equilibrium"] if e["friction"] == "excluded")
    for v, s in zip(eq["speeds_kmh"], eq["max_real_per_s"]):
        inside = any(a + 1 < v < b - 1 for a, b in fine)
        outside = all(v < a - 1 or v > b + 1 for a, b in fine)
        assert (s > 0) if inside else (s < 0) if outside else True, (v, s)
