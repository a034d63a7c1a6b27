"""Protocol-level calibration rows: synthetic protocol edges made by the sweep at a
known M are recovered by the derivative-free path within its stated tolerance (the edges are
resolved to the grid step: the fitted model reproduces every edge on the grid, and M is within
one grid step of fold movement of the truth)."""

from __future__ import annotations

from dynamics import get_model
from dynamics.sweep import run_sweep
from optimizer.calibration import CalibrationSettings, calibrate, parse_rows

MU = [0.6, 0.6, 0.6, 0.6]
WINDOWS = {"lo": (8.0, 24.0), "hi": (40.0, 62.0)}


def test_protocol_edges_recover_M():
    model = get_model("dual_axle_9dof")
    truth = model.param_set({"M": 60.0})
    rows = []
    for edge, (lo, hi) in WINDOWS.items():
        speeds = [lo + k for k in range(int(hi - lo) + 1)]
        rep = run_sweep(model, truth, speeds, (2.0, 10.0), mu=MU)
        (iv,) = rep.protocol_coexistence_kmh["axle1"]
        rows.append(
            dict(
                quantity="protocol_edge_kmh",
                mu=MU,
                axle="both",
                edge=edge,
                value=iv[0] if edge == "lo" else iv[1],
                sigma=0.5,
                speed_lo_kmh=lo,
                speed_hi_kmh=hi,
            )
        )
    s = CalibrationSettings(n_starts=4, profiles=False)
    res = calibrate(model, model.param_set(), parse_rows(rows, model), ["M"], settings=s).to_dict()
    assert res["status"] == "ok"
    assert all(r["model"] == r["value"] for r in res["residuals"]), res["residuals"]
    assert abs(res["parameters"]["M"]["value"] - 60.0) / 60.0 < 0.05
