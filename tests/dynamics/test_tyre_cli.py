"""``shimmy tyre``: values with units, formulas and target parameters; warnings; JSON; plot."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from app.cli import build_parser, main
from app.commands.tyre_option import tyre_param_set
from dynamics import get_model
from tests.dynamics.test_tyre_reduction import table1_coefficients, write_tir

PAC = str(Path(__file__).resolve().parents[2] / "examples" / "tyres" / "pac2002_185_80R14.tir")


def test_prints_each_value_with_unit_formula_and_parameter(capsys):
    assert main(["tyre", PAC]) == 0
    out = capsys.readouterr().out
    assert "reduced at Fz = 4214 N (dual_axle_9dof: Fz)" in out
    for line in ("D   = 3880.13 N", "Kyα = 46479.2 N/rad", "σ   = 0.597497 m", "Dt0 = 0.0594759 m"):
        assert line in out
    assert "PCY1·LCY (4.E21)  -> mf_C" in out and "-> sigma" in out and "-> e" in out
    assert "not represented: PEY3 = 41.47" in out and "warning" not in out


def test_warns_outside_the_load_range_and_json(capsys):
    assert main(["tyre", PAC, "--fz", "9000"]) == 0
    assert "warning: the model's load Fz = 9000 N lies outside" in capsys.readouterr().out
    assert main(["tyre", PAC, "--model", "whole_vehicle_7dof", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["reduced"]["fz"] == pytest.approx(5436.4, abs=0.1)
    assert data["parameters"]["t_p"] == data["reduced"]["trail"]


def test_plot_and_a_bad_file(tmp_path, capsys):
    png = tmp_path / "tyre.png"
    assert main(["tyre", PAC, "--plot", str(png)]) == 0
    assert png.read_bytes()[:4] == b"\x89PNG"
    bad = tmp_path / "bad.tir"
    bad.write_text("[MODEL]\nFITTYP = 61\n[VERTICAL]\nFNOMIN = x\n")
    assert main(["tyre", str(bad)]) == 2
    assert "bad.tir, line 4: FNOMIN: not a number nor a quoted string" in capsys.readouterr().err


CAL = str(Path(PAC).parents[1] / "calibration" / "synthetic_M.csv")


@pytest.mark.parametrize(
    "argv",
    [
        ["sweep"],
        ["analyze"],
        ["recommend"],
        ["recommend", "--mu-range", "0.6:0.8"],
        ["calibrate", "--data", CAL, "--fit", "M"],
        ["map", "--x", "caster_deg=1:2:1", "--y", "mu=0.6:0.8:0.2", "--speed", "60"],
        ["trajectory", "--speed", "60"],
    ],
)
def test_every_vehicle_command_takes_tyre(argv, tmp_path, capsys):
    missing = tmp_path / "absent.tir"
    assert main([*argv, "--tyre", str(missing), "--no-progress"]) == 2
    assert "absent.tir: cannot read" in capsys.readouterr().err


def test_tyre_option_sets_the_tyre_and_set_wins(tmp_path, capsys):
    dual = get_model("dual_axle_9dof")
    args = build_parser().parse_args(["sweep", "--tyre", PAC, "--set", "sigma=0.9"])
    ps = tyre_param_set(dual, args, {"sigma": 0.9})
    assert ps["sigma"] == 0.9 and ps["e"] == pytest.approx(0.0594759, rel=1e-6)
    assert ps["mf_C"] == 1.4675 and ps["k_t1"] == dual.param_set()["k_t1"]
    # Table 1 as a file: the sweep's amplitudes are the default's
    t1 = tmp_path / "table1.tir"
    t1.write_text(write_tir(table1_coefficients()))
    base = ["sweep", "--speeds", "65", "--excitations", "10", "--json", "--no-progress"]
    assert main(base) == 0
    ref = json.loads(capsys.readouterr().out)["amplitude_deg"]
    assert main([*base, "--tyre", str(t1)]) == 0
    captured = capsys.readouterr()
    assert "tyre: table1.tir (MF 6.1) at Fz = 4214 N" in captured.err
    got = json.loads(captured.out)["amplitude_deg"]
    for w in ref:
        assert got[w][0][0] == pytest.approx(ref[w][0][0], abs=1e-6)
