"""FMI 2.0 FMUs of the models, checked from outside by FMPy (an independent FMI importer).

The Co-Simulation FMU integrates with the sweep's RK4 at 1 ms, so FMPy stepping it at 1 ms
must give the sweep protocol's settled amplitude (max |θ| over the final 3 s window, here the
window 45-48 s of a 48 s sweep, which FMPy samples at the same instants) to round-off:
1e-6° leaves five orders of magnitude to the 1e-3° convergence tolerance of the protocol and
none to a wrong equation, parameter or unit. The Model Exchange FMU is integrated by FMPy's
CVode (relative tolerance 1e-6 from the FMU's DefaultExperiment): RK4 at 1 ms is accurate to
about 1e-5° (``dynamics.simulate.DT``), so the two agree within 1e-3°. The FMU must run
without this project: it is copied elsewhere and simulated in a fresh venv holding only fmpy.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import venv
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from app.cli import main
from dynamics import get_model
from dynamics.fmu import CompilerNotFoundError, export_fmu
from dynamics.simulate import trajectory
from dynamics.sweep import run_sweep
from dynamics.units import AMPLITUDE_RESOLUTION_DEG

MODELS = ("dual_axle_9dof", "whole_vehicle_7dof")
WHEELS = [f"theta{i}_deg" for i in range(1, 5)]
CASE = {"speed_kmh": 65.0, "mu1": 0.8, "mu2": 0.8, "mu3": 0.8, "mu4": 0.8}


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[tuple[str, str], Path]:
    d = tmp_path_factory.mktemp("fmus")
    out = {}
    for name in MODELS:
        model = get_model(name)
        for kind in ("cs", "me"):
            out[name, kind] = export_fmu(
                model, model.param_set(), d / f"{name}-{kind}.fmu", kind
            ).path
    return out


def _amplitudes(res, lo: float, hi: float) -> np.ndarray:
    """max |θ| (deg) of the four wheels over the samples lo < t <= hi."""
    t = res["time"]
    sel = (t > lo + 5e-4) & (t <= hi + 5e-4)
    return np.array([np.abs(res[w][sel]).max() for w in WHEELS])


def _run(fmu: Path, excitation_deg: float, **kw):
    """FMPy's simulation of 50 s at 65 km/h, mu 0.8, recorded every 1 ms."""
    start = {**CASE, "excitation_deg": excitation_deg}
    return simulate_fmu(str(fmu), stop_time=50.0, output_interval=1e-3, start_values=start, **kw)


def _sweep(excitation_deg: float, t_s: float):
    model = get_model("dual_axle_9dof")
    rep = run_sweep(model, model.param_set(), [65.0], [excitation_deg], mu=0.8, t_min=t_s)
    return rep, np.array([rep.amplitude_deg[w.removesuffix("_deg")][0][0] for w in WHEELS])


@pytest.mark.parametrize("name", MODELS)
@pytest.mark.parametrize("kind", ["cs", "me"])
def test_fmpy_validation_reports_no_problem(fmus, name, kind):
    assert validate_fmu(str(fmus[name, kind])) == []


def test_variables_are_the_edge_names_and_units(fmus):
    md = read_model_description(str(fmus["dual_axle_9dof", "cs"]))
    v = {s.name: s for s in md.modelVariables}
    assert [s.name for s in md.modelVariables if s.causality == "output"] == WHEELS
    assert all(v[w].unit == "deg" for w in WHEELS)
    assert v["speed_kmh"].causality == "input" and v["speed_kmh"].unit == "km/h"
    assert [s.name for s in md.modelVariables if s.causality == "input"][1:] == [
        "mu1",
        "mu2",
        "mu3",
        "mu4",
    ]
    assert v["excitation_deg"].causality == "parameter"
    caster = v["caster_deg"]
    assert (caster.causality, caster.unit, float(caster.start)) == ("parameter", "deg", 2.5)
    assert float(caster.min) == 0.0 and float(caster.max) == 10.0
    assert md.defaultExperiment.stepSize == "0.001"
    md7 = read_model_description(str(fmus["whole_vehicle_7dof", "cs"]))
    outs = {s.name: s.unit for s in md7.modelVariables if s.causality == "output"}
    assert outs == {
        "theta_L_deg": "deg",
        "theta_R_deg": "deg",
        "r_deg_s": "deg/s",
        "v_y_m_s": "m/s",
        "phi_deg": "deg",
    }
    me = read_model_description(str(fmus["dual_axle_9dof", "me"]))
    assert len(me.derivatives) == get_model("dual_axle_9dof").nx


def test_cs_gives_the_sweeps_settled_amplitudes(fmus):
    res = _run(fmus["dual_axle_9dof", "cs"], 10.0)
    rep, want = _sweep(10.0, 48.0)
    assert rep.converged[0][0] and rep.simulated_s[0][0] == 48.0
    got = _amplitudes(res, 45.0, 48.0)
    assert np.all(want > 1.0)  # a shimmy cycle, not straight running
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-6)


def test_cs_small_excitation_decays_as_the_sweep_does(fmus):
    res = _run(fmus["dual_axle_9dof", "cs"], 2.0)
    rep, want = _sweep(2.0, 30.0)
    assert np.all(want < AMPLITUDE_RESOLUTION_DEG)
    assert np.all(_amplitudes(res, 0.0, 3.0) > 1.0)
    assert np.all(_amplitudes(res, 45.0, 50.0) < AMPLITUDE_RESOLUTION_DEG)


def test_a_long_communication_step_is_sub_stepped_at_1_ms(fmus):
    """A 10 ms communication step is ten RK4 steps of 1 ms: the same trajectory as 1 ms steps
    at the common instants (round-off apart), not one RK4 step of 10 ms."""
    fmu = str(fmus["dual_axle_9dof", "cs"])
    start = {**CASE, "excitation_deg": 10.0}
    fine = simulate_fmu(fmu, stop_time=10.0, output_interval=1e-3, start_values=start)
    coarse = simulate_fmu(fmu, stop_time=10.0, output_interval=1e-2, start_values=start)
    assert len(coarse) == 1001
    for w in WHEELS:
        np.testing.assert_allclose(coarse[w], fine[w][::10], rtol=0, atol=1e-9)


def test_me_with_cvode_gives_the_sweeps_amplitudes(fmus):
    res = _run(fmus["dual_axle_9dof", "me"], 10.0, solver="CVode")
    _, want = _sweep(10.0, 48.0)
    np.testing.assert_allclose(_amplitudes(res, 45.0, 48.0), want, rtol=0, atol=1e-3)


def test_whole_vehicle_cs_follows_the_simulators_trajectory(fmus):
    """Every output of the 7-DOF FMU against the project's RK4 trajectory, in edge units."""
    model = get_model("whole_vehicle_7dof")
    ps = model.param_set()
    res = simulate_fmu(
        str(fmus["whole_vehicle_7dof", "cs"]),
        stop_time=5.0,
        output_interval=1e-3,
        start_values={"speed_kmh": 80.0, "excitation_deg": 5.0},
    )
    t, x, msg = trajectory(
        model, model.excite(math.radians(5.0), ps), model.pvec(ps, 80.0 / 3.6), 5.0, record_every=1
    )
    assert msg == "ok" and len(t) == len(res)
    deg = 180.0 / math.pi
    for name, state, fac in [
        ("theta_L_deg", "theta_L", deg),
        ("theta_R_deg", "theta_R", deg),
        ("r_deg_s", "r", deg),
        ("v_y_m_s", "v_y", 1.0),
        ("phi_deg", "phi", deg),
    ]:
        want = x[:, model.state_index(state)] * fac
        assert np.abs(want).max() > 1e-6, name
        np.testing.assert_allclose(res[name], want, rtol=0, atol=1e-9 * np.abs(want).max())


@pytest.mark.slow  # pip installs fmpy and its dependencies into a new venv
def test_the_fmu_runs_in_a_fresh_venv_with_only_fmpy(fmus, tmp_path):
    """Copied to another directory, simulated by a venv with fmpy and nothing of this project
    (the install reaches PyPI); its shared library needs only the C library and libm."""
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    fmu = Path(shutil.copy(fmus["dual_axle_9dof", "cs"], elsewhere / "truck.fmu"))
    with zipfile.ZipFile(fmu) as zf:
        so = zf.extract("binaries/linux64/dual_axle_9dof.so", tmp_path / "unpacked")
    needed = subprocess.run(["readelf", "-d", so], capture_output=True, text=True, check=True)
    libs = {
        line.split("[")[1].split("]")[0] for line in needed.stdout.splitlines() if "NEEDED" in line
    }
    assert libs <= {"libc.so.6", "libm.so.6"}, libs
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    py = env_dir / "bin" / "python"
    clean = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    subprocess.run([py, "-m", "pip", "install", "-q", "fmpy"], check=True, env=clean)
    script = (
        "import json, sys, numpy as np\n"
        "from fmpy import simulate_fmu\n"
        "r = simulate_fmu('truck.fmu', stop_time=50.0, output_interval=1e-3,\n"
        f"                 start_values={dict(CASE, excitation_deg=10.0)!r})\n"
        "sel = (r['time'] > 45.0005) & (r['time'] <= 48.0005)\n"
        f"print(json.dumps([float(np.abs(r[w][sel]).max()) for w in {WHEELS!r}]))\n"
    )
    proc = subprocess.run(
        [py, "-c", script], cwd=elsewhere, env=clean, capture_output=True, text=True, check=True
    )
    _, want = _sweep(10.0, 48.0)
    np.testing.assert_allclose(json.loads(proc.stdout), want, rtol=0, atol=1e-6)
    shown = subprocess.run(
        [py, "-c", "import dynamics"], cwd=elsewhere, env=clean, capture_output=True, text=True
    )
    assert shown.returncode != 0  # the venv does not see this project


def test_provenance_and_calibration(tmp_path, capsys):
    cal = tmp_path / "fit.json"
    cal.write_text(json.dumps({"model": "dual_axle_9dof", "parameters": {"M": {"value": 59.28}}}))
    out = tmp_path / "truck.fmu"
    argv = ["export", "fmu", "--set", "caster_deg=2", "--calibration", str(cal), "--out", str(out)]
    assert main(argv) == 0
    assert "truck.fmu" in capsys.readouterr().out
    md = read_model_description(str(out))
    v = {s.name: s for s in md.modelVariables}
    assert float(v["caster_deg"].start) == 2.0 and float(v["M"].start) == 59.28
    assert "caster_deg=2" in md.description and "M=59.28" in md.description
    with zipfile.ZipFile(out) as zf:
        prov = json.loads(zf.read("resources/provenance.json"))
        names = set(zf.namelist())
    assert prov["model"] == "dual_axle_9dof" and prov["version"]
    assert prov["overrides"] == {"caster_deg": 2.0}
    assert prov["calibration"] == {"source": "fit.json", "values": {"M": 59.28}}
    assert prov["parameters"]["caster_deg"] == 2.0 and prov["parameters"]["M"] == 59.28
    assert {"sources/model.c", "sources/fmi2_wrapper.c", "sources/fmi2Functions.h"} <= names
    assert "sources/LICENSE-fmi2-headers.txt" in names


def _no_leftovers(d: Path) -> None:
    assert list(d.iterdir()) == [], list(d.iterdir())


@pytest.mark.parametrize(
    "args, message",
    [
        (["--set", "no_such_thing=1"], "no_such_thing: unknown parameter"),
        (["--set", "caster_deg=20"], "caster_deg: 20 deg outside valid range [0, 10] deg"),
        (["--model", "no_such_model"], "unknown model"),
        (["--calibration", "missing.json"], "calibration: cannot read"),
    ],
)
def test_bad_input_is_a_clear_error_and_writes_nothing(tmp_path, capsys, args, message):
    d = tmp_path / "out"
    d.mkdir()
    assert main(["export", "fmu", *args, "--out", str(d / "x.fmu")]) == 2
    assert message in capsys.readouterr().err
    _no_leftovers(d)


def test_missing_compiler_is_a_clear_error_and_writes_nothing(tmp_path, monkeypatch, capsys):
    d = tmp_path / "out"
    d.mkdir()
    monkeypatch.setenv("PATH", str(tmp_path / "empty-bin"))
    monkeypatch.delenv("CC", raising=False)
    model = get_model("dual_axle_9dof")
    with pytest.raises(CompilerNotFoundError, match="no C compiler found"):
        export_fmu(model, model.param_set(), d / "x.fmu")
    assert main(["export", "fmu", "--out", str(d / "x.fmu")]) == 2
    assert "no C compiler found" in capsys.readouterr().err
    monkeypatch.setenv("CC", "no-such-cc")
    assert main(["export", "fmu", "--out", str(d / "x.fmu")]) == 2
    assert "CC=no-such-cc" in capsys.readouterr().err
    _no_leftovers(d)


def test_a_value_outside_the_range_is_refused_by_the_fmu(fmus):
    from fmpy.fmi1 import FMICallException  # FMPy's one call-failure exception, all versions

    logged = []

    def logger(component, instance, status, category, message):
        logged.append(message.decode())

    with pytest.raises(FMICallException):
        simulate_fmu(
            str(fmus["dual_axle_9dof", "cs"]),
            stop_time=0.01,
            start_values={"speed_kmh": 500.0},
            logger=logger,
        )
    assert any("speed_kmh: 500 outside its valid range [0, 400] km/h" in m for m in logged)


def test_bad_kind_and_file_name(tmp_path):
    from dynamics.fmu import FmuExportError

    model = get_model("dual_axle_9dof")
    with pytest.raises(FmuExportError, match="kind"):
        export_fmu(model, model.param_set(), tmp_path / "x.fmu", kind="xx")
    with pytest.raises(FmuExportError, match=r"\.fmu"):
        export_fmu(model, model.param_set(), tmp_path / "x.zip")
    _no_leftovers(tmp_path)
