"""``shimmy tyre``: values with units, formulas and target parameters; warnings; JSON; plot."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from app.cli import main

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
