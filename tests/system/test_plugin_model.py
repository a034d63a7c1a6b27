"""The example model plug-in end to end, with no edit to the project: ``examples/towed_wheel``
(and a deliberately broken plug-in) installed into a temporary target, the tool run in
subprocesses with ``PYTHONPATH=target`` so that this process, the rest of the suite and the
OpenAPI snapshot never see them.

The friction-excluded Hopf speeds are compared with the closed form re-derived here
(Routh–Hurwitz on the cubic characteristic polynomial, README of the example). Tolerance: the
Hopf solver refines each point by Newton to a relative 1e-11 in speed; 1e-9 leaves room for
the km/h conversion and nothing else.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import httpx
import pytest

from dynamics import KMH
from tests.support.plugin import EXAMPLE_DIR
from tests.support.server import LiveServer

SHIMMY = Path(sys.executable).with_name("shimmy")
BROKEN_PYPROJECT = """
[build-system]
requires = ["setuptools>=61"]
build-backend = "setuptools.build_meta"

[project]
name = "shimmy-broken-example"
version = "0.0.1"

[project.entry-points."shimmy.models"]
broken_example = "shimmy_broken_example:MODEL"

[tool.setuptools]
packages = ["shimmy_broken_example"]
"""


def _pip_install(src: Path, target: Path) -> None:
    cmd = [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation"]
    subprocess.run([*cmd, "--target", str(target), str(src)], check=True, capture_output=True)


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    """Environment whose PYTHONPATH holds the installed example and a broken plug-in."""
    root = tmp_path_factory.mktemp("plugins")
    target = root / "site"
    src = root / "towed_wheel"  # build from a copy: no build output in the source tree
    shutil.copytree(EXAMPLE_DIR, src, ignore=shutil.ignore_patterns("build", "*.egg-info"))
    _pip_install(src, target)
    broken = root / "broken"
    (broken / "shimmy_broken_example").mkdir(parents=True)
    (broken / "pyproject.toml").write_text(BROKEN_PYPROJECT)
    (broken / "shimmy_broken_example" / "__init__.py").write_text(
        'raise RuntimeError("deliberately broken example plug-in")\n'
    )
    _pip_install(broken, target)
    path = os.pathsep.join(p for p in (str(target), os.environ.get("PYTHONPATH")) if p)
    return {**os.environ, "PYTHONPATH": path, "SHIMMY_THREADS": "1", "MPLBACKEND": "Agg"}


def shimmy(env, *args: str, timeout: float = 600) -> str:
    proc = subprocess.run(
        [str(SHIMMY), *args], env=env, capture_output=True, text=True, timeout=timeout
    )
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def closed_form_hopf_kmh(p: dict[str, float]) -> list[float]:
    """Roots in v of a2 a1 − a3 a0 = J c v² + [c² σ + J C e (e − σ)] v + c σ (C e² + k σ)
    (M = 0), in km/h."""
    J, k, c, e, s, C = (p[n] for n in ("J", "k", "c", "e", "sigma", "C_alpha"))
    b = c * c * s + J * C * e * (e - s)
    disc = b * b - 4 * J * c * c * s * (C * e * e + k * s)
    if b >= 0 or disc <= 0:
        return []
    return [(-b + sign * math.sqrt(disc)) / (2 * J * c) / KMH for sign in (-1, 1)]


def run_json(env, command: str, *extra: str):
    """``shimmy COMMAND EXTRA --json`` parsed (command split at spaces)."""
    return json.loads(shimmy(env, *command.split(), *extra, "--json", "--no-progress"))


@pytest.fixture(scope="module")
def report(env):
    return run_json(env, "analyze --model towed_wheel")


def test_models_lists_the_plugin_and_reports_the_broken_one(env):
    out = shimmy(env, "models", "-v")
    assert "towed_wheel: Towed caster wheel with elastic tyre (example plug-in)" in out
    assert "dual_axle_9dof: 9-DOF" in out and "whole_vehicle_7dof: 7-DOF" in out
    assert any(line.split()[:2] == ["e", "0.1"] for line in out.splitlines())
    broken = [line for line in out.splitlines() if line.startswith("broken_example:")]
    assert len(broken) == 1, out
    assert "not loaded" in broken[0]
    assert "RuntimeError: deliberately broken example plug-in" in broken[0]


def test_analyze_friction_excluded_hopf_speeds_equal_the_closed_form(report):
    assert report["model"] == "towed_wheel" and report["status"] == "ok"
    want = closed_form_hopf_kmh(report["parameters"])
    excluded = [h for h in report["hopf_points"] if h["friction"] == "excluded"]
    assert len(want) == 2 and [h["speed_kmh"] for h in excluded] == pytest.approx(want, rel=1e-9)
    assert [h["direction"] for h in excluded] == ["stability_lost", "stability_regained"]
    # friction included: the smoothed friction adds M σ_r of damping, no Hopf point; shimmy
    # lives on an isola of cycles born at two folds, inside the friction-excluded interval
    assert not [h for h in report["hopf_points"] if h["friction"] == "included"]
    folds = report["folds_kmh"]
    assert len(folds) == 2 and want[0] < folds[0] < folds[1] < want[1]
    assert report["coexistence_kmh"] == [pytest.approx(folds)]


def test_sweep_shows_shimmy_only_on_the_unstable_side(env, report):
    v1, v2 = closed_form_hopf_kmh(report["parameters"])
    inside = [v1 + 4, 0.5 * (v1 + v2), v2 - 4]
    outside = [v1 - 5, v2 + 5]
    speeds = ",".join(f"{v:.3f}" for v in sorted(inside + outside))
    rep = run_json(env, "sweep --model towed_wheel --set M=0 --excitations 2,10 --speeds", speeds)
    assert all(all(row) for row in rep["converged"])
    for v, amps in zip(rep["speeds_kmh"], rep["amplitude_deg"]["psi"]):
        if v1 < v < v2:
            assert min(amps) > 0.5, (v, amps)
        else:
            assert max(amps) < 0.01, (v, amps)
    # with the kingpin friction (default M) shimmy needs a large excitation, and still only
    # where the frictionless wheel is unstable
    rep = run_json(env, "sweep --model towed_wheel --speeds 5:130:5 --excitations 0.5,10")
    small = [a[0] for a in rep["amplitude_deg"]["psi"]]
    large = [a[1] for a in rep["amplitude_deg"]["psi"]]
    assert max(small) < 0.01 and max(large) > 1.0
    assert all(v1 < v < v2 for v, a in zip(rep["speeds_kmh"], large) if a > 0.01)


def test_recommend_returns_a_status_and_a_shimmy_free_design(env):
    (rec,) = run_json(env, "recommend --model towed_wheel --mu 0.8")["recommendations"]
    assert rec["model"] == "towed_wheel" and rec["status"] in ("ok", "nominal_ok")
    assert rec["design_variables"] == ["e", "k"]
    assert rec["bounds"] == {"e": [0.02, 0.25], "k": [200.0, 5000.0]}
    assert rec["goals"]["no_coexistence"] and rec["goals"]["amplitude_under_limit"]
    # independent: the recommended wheel has no friction-excluded Hopf point in the
    # margin's speed range (closed form)
    design = rec["after"]["design"]
    params = run_json(env, "sweep --model towed_wheel --speeds 50")["parameters"]
    lo, hi = rec["hopf_margin"]["speeds_kmh"]
    assert all(not lo <= v <= hi for v in closed_form_hopf_kmh({**params, **design}))


def test_live_service_lists_the_plugin_and_the_form_offers_it(env, tmp_path):
    extra = {"PYTHONPATH": env["PYTHONPATH"]}
    with LiveServer(tmp_path / "srv", env=extra) as srv, httpx.Client(base_url=srv.url) as c:
        models = {m["name"]: m for m in c.get("/v1/models", timeout=30).json()["models"]}
        assert {"dual_axle_9dof", "whole_vehicle_7dof", "towed_wheel"} <= set(models)
        tw = models["towed_wheel"]
        assert tw["wheels"] == ["psi"] and tw["adhesion_params"] == ["mu"]
        # the catalogue shows the declared design box, no caster, and the skipped plug-in
        assert tw["design_bounds"] == {"e": [0.02, 0.25], "k": [200.0, 5000.0]}
        assert tw["caster_param"] is None and models["dual_axle_9dof"]["caster_param"] == "caster"
        skipped = c.get("/v1/models", timeout=30).json()["skipped"]
        assert [b["name"] for b in skipped] == ["broken_example"]
        assert "deliberately broken" in skipped[0]["reason"]
        doc = c.get("/openapi.json", timeout=30).json()["components"]["schemas"]
        goal = doc["TowedWheelOptimizerGoals"]["properties"]["min_caster_deg"]["description"]
        assert "binds nothing" in goal
        assert {p["name"] for p in tw["parameters"]} >= {"J", "k", "c", "e", "sigma", "M"}
        page = c.get("/", timeout=30)
        assert page.status_code == 200
        assert '<option value="towed_wheel">' in page.text
        r = c.post(
            "/v1/sweeps",
            json={"model": "towed_wheel", "speeds_kmh": [60.0], "excitations_deg": [10.0]},
            timeout=120,
        )
        assert r.status_code == 200, r.text
        assert r.json()["amplitude_deg"]["psi"][0][0] > 1.0
