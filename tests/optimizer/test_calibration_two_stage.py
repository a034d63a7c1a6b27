"""The two-stage method of protocol-level data: synthetic protocol rows made by the
sweep protocol at a known M (outer edges of the interval with multiple limit cycles, max swing
per axle) are recovered by stage 1 (outer edges as folds of cycles, max swings as branch
peaks, least squares) within the protocol grid's resolution, and stage 2 evaluates the rows by
the protocol again at the fit."""

from __future__ import annotations

from dynamics import get_model
from dynamics.sweep import run_sweep
from optimizer.calibration import CalibrationSettings, calibrate, parse_rows

MU = [0.6, 0.6, 0.6, 0.6]
LO, HI, STEP = 8.0, 70.0, 1.0


def test_two_stage_recovers_M_from_protocol_rows():
    model = get_model("dual_axle_9dof")
    truth = model.param_set({"M": 60.0})
    speeds = [LO + STEP * k for k in range(int((HI - LO) / STEP) + 1)]
    rep = run_sweep(model, truth, speeds, (2.0, 10.0), mu=MU)
    ivs = rep.protocol_coexistence_kmh["axle1"]
    assert ivs, "the truth has an interval with multiple limit cycles"
    common = dict(mu=MU, sigma=0.5, speed_lo_kmh=LO, speed_hi_kmh=HI)
    rows = [
        dict(quantity="protocol_edge_kmh", axle="both", edge="lo", value=ivs[0][0], **common),
        dict(quantity="protocol_edge_kmh", axle="both", edge="hi", value=ivs[-1][1], **common),
    ]
    for axle in ("1", "2"):
        swing = rep.max_swing_deg[f"axle{axle}"]
        rows.append(dict(common, quantity="max_swing_deg", axle=axle, value=swing, sigma=0.1))
    s = CalibrationSettings(
        n_starts=2,
        profiles=False,
        protocol_method="two_stage",
        protocol_speed_step_kmh=STEP,
        evaluate_start=False,
    )
    res = calibrate(
        model, model.param_set(), parse_rows(rows, model), ["M"], {"M": (30.0, 100.0)}, settings=s
    ).to_dict()
    assert res["status"] == "ok"
    assert "intervals are stage 1's" in res["message"]
    # stage 1 fitted the smooth equivalents: the folds lie within a grid step of the edges
    st = res["stages"]
    assert st["method"] == "two_stage" and len(st["stage1"]["rows"]) == 4
    for r in st["stage1"]["rows"]:
        tol = STEP if r["quantity"] == "fold_kmh" else 0.2
        assert abs(r["model"] - r["value"]) <= tol, r
    # M recovered within the fold movement of one grid step
    assert abs(res["parameters"]["M"]["value"] - 60.0) / 60.0 < 0.05
    # stage 2: the protocol at the fit reproduces the edges within a grid step
    for r in res["residuals"]:
        assert r["model"] is not None, r
        tol = STEP if r["quantity"] == "protocol_edge_kmh" else 0.2
        assert abs(r["model"] - r["value"]) <= tol + 1e-9, r
