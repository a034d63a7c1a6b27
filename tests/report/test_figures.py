"""The report's amplitude-curve figure: amplitudes below the resolution (the numerical rest of a
decayed run) are drawn at 0, real swings as they are, on an axis of at least 1°."""

from __future__ import annotations

from app.report import figures
from dynamics import get_model
from dynamics.units import AMPLITUDE_RESOLUTION_DEG


def _curves(rows):
    return {"speeds_kmh": [10.0, 20.0], "excitations_deg": [2.0, 10.0], "axles": rows}


def test_amplitudes_below_the_resolution_are_drawn_at_zero():
    model = get_model("dual_axle_9dof")
    noise = [[2e-6, 5e-7], [1e-6, 3e-6]]  # deg: a decayed run's rest
    swing = [[0.0, 3.2], [0.0, 2.9]]
    rec = {
        "speeds_kmh": [5.0, 100.0],
        "mu": [0.6] * 4,
        "nominal": {},
        "before": {"amplitude_curves": _curves({"axle1": swing, "axle2": noise})},
        "after": {"amplitude_curves": _curves({"axle1": noise, "axle2": noise})},
    }
    fig = figures.amplitude_curves(model, rec)
    ax1, ax2 = fig.axes
    drawn = {ln.get_label(): list(ln.get_ydata()) for ln in ax1.get_lines()}
    assert drawn["nominal, excitation 10°"] == [3.2, 2.9]  # swings as they are
    assert drawn["recommended, excitation 2°"] == [0.0, 0.0]  # the rest of a decay: 0
    assert all(y == 0.0 for ln in ax2.get_lines() for y in ln.get_ydata())
    assert max(max(r) for r in noise) < AMPLITUDE_RESOLUTION_DEG
    assert ax2.get_ylim() == (0.0, 1.0)  # not a 1e-6 axis that makes noise look like shimmy
    assert ax1.get_ylim()[1] >= 3.2
