"""The paper_fit preset: only the kingpin friction amplitude M differs from the spec
default, and a sweep with it reproduces the README's numbers for it (bench/paper_fit.py, the
paper's 0.5 km/h grid): at μ = 0.8 the 2° and 10° excitations settle apart on 11–20.5 and
65–73 km/h (the default: 11–22 and 61.5–71.5). Coarse setting: two short speed windows
around those intervals."""

from __future__ import annotations

from dynamics import get_model
from dynamics.sweep import run_sweep

MU = [0.8, 0.8, 0.8, 0.8]


def _grid(lo: float, hi: float, step: float = 0.5) -> list[float]:
    return [lo + step * k for k in range(int(round((hi - lo) / step)) + 1)]


def test_paper_fit_preset_changes_only_M():
    model = get_model("dual_axle_9dof")
    base, fit = model.param_set(), model.param_set(preset="paper_fit")
    changed = {k for k in base.values if base.values[k] != fit.values[k]}
    assert changed == {"M"}
    assert base.values["M"] == 52.5 and 45.0 < fit.values["M"] < 55.0


def test_paper_fit_preset_sweep_reproduces_the_readme_intervals():
    model = get_model("dual_axle_9dof")
    ps = model.param_set(preset="paper_fit")
    for (lo, hi), want in (((9.5, 22.5), [11.0, 20.5]), ((63.5, 75.0), [65.0, 73.0])):
        rep = run_sweep(model, ps, _grid(lo, hi), (2.0, 10.0), mu=MU)
        assert rep.protocol_coexistence_kmh["axle1"] == [want], (lo, hi)
