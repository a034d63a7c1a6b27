"""The model contract (numbered in the ``dynamics.model.Model`` docstring) over every registered
model, built in or installed as a plug-in, and over the example plug-in of examples/towed_wheel;
deliberately broken models are rejected naming the model and the rule; broken entry points are
reported and skipped, never fatal."""

from __future__ import annotations

import dataclasses
import textwrap
from importlib.metadata import EntryPoint

import numpy as np
import pytest

import dynamics.registry as registry
from dynamics import (
    DEG,
    ModelContractError,
    ModelNotFoundError,
    ParamSpec,
    broken_models,
    get_model,
    list_models,
    register,
)
from dynamics.contract import check_model
from dynamics.params import param_table
from tests.support.finite_differences import fd_jacobian
from tests.support.plugin import example_package

MODELS = list_models()


@pytest.fixture(scope="module")
def towed():
    return example_package().MODEL


def _explain(name, found) -> str:
    return f"model {name!r} breaks the contract: " + "; ".join(str(v) for v in found)


def test_the_built_in_models_are_registered_through_entry_points():
    names = {ep.name for ep in registry.entry_points(group=registry.ENTRY_POINT_GROUP)}
    assert {"dual_axle_9dof", "whole_vehicle_7dof"} <= names
    assert set(MODELS) == names - {b.name for b in broken_models()}


def test_no_installed_plugin_is_broken():
    assert not broken_models(), "; ".join(
        f"{b.name} ({b.source}): {b.reason}" for b in broken_models()
    )


@pytest.mark.parametrize("name", MODELS)
def test_every_registered_model_keeps_the_contract(name):
    found = check_model(get_model(name), samples=6, seed=7)
    assert not found, _explain(name, found)


@pytest.mark.parametrize("name", [*MODELS, "towed_wheel (example)"])
def test_every_models_jacobian_is_its_right_hand_sides_derivative(name, towed):
    """The exact Jacobian (CasADi's derivative, behind every Hopf point, margin and Floquet
    multiplier) against central differences of the model's own right-hand side, for every
    registered model and the example plug-in, at straight running and at a 1° excitation with
    rates. This checks the differentiation, whatever the equations; the equations themselves are
    checked against their specs in test_dual_axle.py, test_whole_vehicle.py and
    test_towed_wheel.py. Bound: h = 1e-7 gives h² |f'''| / 6 + ε |f| / h; row-relative errors
    measured 6.4e-9 at most (the friction tanh(50 θ̇) at x = 0), bound 1e-7."""
    model = towed if name.startswith("towed_wheel") else get_model(name)
    ps = model.param_set()
    x1 = model.excite(1 * DEG, ps) + 0.01 * np.random.default_rng(3).standard_normal(model.nx)
    for x in (np.zeros(model.nx), x1):
        for v_kmh in (2.0, 60.0):
            p = model.pvec(ps, v_kmh / 3.6)
            J = np.asarray(model.jac_x(x, p))
            Jfd = fd_jacobian(lambda y, p=p: model.rhs(y, p), x, 1e-7)
            row = np.max(np.abs(J), axis=1, keepdims=True) + 1e-300
            assert np.max(np.abs(J - Jfd) / row) < 1e-7, (name, v_kmh, x[:3])


def test_the_example_plugin_keeps_the_contract(towed):
    found = check_model(towed, samples=12, seed=3)
    assert not found, _explain(towed.name, found)


@pytest.mark.parametrize("name", MODELS)
def test_straight_running_is_an_equilibrium_independently(name):
    """Rule 5 recomputed here: f(0, p) = 0 at random in-range parameter sets and speeds."""
    model = get_model(name)
    rng = np.random.default_rng(11)
    for _ in range(5):
        ps = model.param_set({s.name: rng.uniform(s.lo, s.hi) for s in model.params})
        v = rng.uniform(0.0, 111.0)
        p = model.pvec(ps, v)
        assert p[-1] == v and list(p[:-1]) == ps.vector()  # rule 3: speed is the last entry
        assert np.abs(model.rhs(np.zeros(model.nx), p)).max() <= 1e-9, name


# --------------------------------------------------------------------------- broken models
def _with(model, **changes):
    return dataclasses.replace(model, name="broken_towed", **changes)


def _no_eq(model):
    def equations(x, p, v):
        return [r + 1.0 if i == 1 else r for i, r in enumerate(model.equations(x, p, v))]

    return {"equations": equations}


def _no_speed(model):
    return {"equations": lambda x, p, v: model.equations(x, p, 0.0 * v)}


def _swapped_outputs(model):
    return {"outputs": lambda x, p, v, xd: [x[2], x[0], x[1]]}


def _bad_unit(model):
    specs = tuple(dataclasses.replace(s, unit="") if s.name == "k" else s for s in model.params)
    return {"params": specs}


def _edge_clash(model):
    toe = ParamSpec("toe", "rad", 0.0, -0.1, 0.1, "toe angle", "geometry", "toe", "deg")
    other = ParamSpec("toe_deg", "-", 0.0, -1.0, 1.0, "another parameter", "geometry")
    return {"params": (*model.params, toe, other)}


BROKEN = {
    "x = 0 not an equilibrium": (_no_eq, 5, "f(0) != 0"),
    "speed ignored": (_no_speed, 3, "do not depend on the speed"),
    "wheel output is not the kingpin angle": (
        _swapped_outputs,
        6,
        "outputs are not the wheel states",
    ),
    "parameter without unit": (_bad_unit, 2, "'k' has no unit string"),
    "edge name of one parameter is another's name": (_edge_clash, 2, "['toe_deg']"),
    "design bound outside the valid range": (
        lambda m: {"design_bounds": {"e": (0.02, 0.9), "k": (200.0, 5000.0)}},
        10,
        "'e' = (0.02, 0.9) leaves the valid range",
    ),
    "design variable without default bound": (
        lambda m: {"design_bounds": {"e": (0.02, 0.25)}},
        10,
        "'k' has no default bound",
    ),
    "unknown adhesion parameter": (lambda m: {"adhesion_params": ("mu9",)}, 8, "'mu9'"),
    "excitation of the wrong shape": (
        lambda m: {"excitation": lambda a, ps: np.array([a, 0.0])},
        11,
        "shape (3,)",
    ),
    "wheel outside every axle": (lambda m: {"axles": {}}, 6, "every wheel exactly once"),
    "unknown amplitude measure": (lambda m: {"amplitude_measure": "rms"}, 13, "'rms'"),
    "state bounds of the wrong length": (lambda m: {"state_bounds": (1.0,)}, 12, "needs 3"),
    "caster parameter not an angle": (lambda m: {"caster_param": "k"}, 10, "in rad"),
}


@pytest.mark.parametrize("case", list(BROKEN))
def test_a_broken_model_is_rejected_naming_model_and_rule(towed, case):
    mutate, rule, text = BROKEN[case]
    bad = _with(towed, **mutate(towed))
    found = check_model(bad, samples=2)
    assert [v.rule for v in found] == [rule], [str(v) for v in found]
    assert found[0].model == "broken_towed" and text in str(found[0])
    assert str(found[0]).startswith(f"rule {rule} (")


def test_register_refuses_a_structurally_broken_model(towed):
    bad = _with(towed, design_bounds={"e": (0.3, 0.1), "k": (200.0, 5000.0)})
    with pytest.raises(ModelContractError) as err:
        register(bad)
    assert err.value.model == "broken_towed"
    assert "rule 10 (design): design bound 'e' = (0.3, 0.1) needs finite lo < hi" in str(err.value)
    assert "broken_towed" not in list_models()


def test_parameter_tables_parse_edge_units_and_continuations():
    (spec,) = param_table(
        """
        [geometry]
        caster deg 2.5 0 10 γ kingpin caster
            angle (design variable)
        """
    )
    assert (spec.name, spec.unit, spec.edge_unit, spec.symbol) == ("caster", "rad", "deg", "γ")
    assert (spec.default, spec.lo, spec.hi) == (2.5 * DEG, 0.0, 10 * DEG)
    assert spec.description == "kingpin caster angle (design variable)"
    assert spec.group == "geometry" and spec.edge_name == "caster_deg"
    with pytest.raises(ValueError, match="needs 7 columns"):
        param_table("k N/m 1 0 2 -")


# --------------------------------------------------------------------------- discovery
@pytest.fixture
def fake_entry_points(monkeypatch, tmp_path, towed):
    """Entry points: a good plug-in (a factory), an import error, a non-model, a name mismatch
    and a contract breach; discovery is reloaded with them and restored afterwards."""
    (tmp_path / "fake_plugins.py").write_text(
        textwrap.dedent(
            """
            import dataclasses
            import shimmy_towed_wheel

            def good():
                return dataclasses.replace(shimmy_towed_wheel.MODEL, name="fake_good")

            MISNAMED = dataclasses.replace(shimmy_towed_wheel.MODEL, name="other_name")
            NO_BOUNDS = dataclasses.replace(
                shimmy_towed_wheel.MODEL, name="fake_no_bounds", design_bounds={}
            )
            NOT_A_MODEL = 42
            """
        )
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    group = registry.ENTRY_POINT_GROUP
    eps = [
        EntryPoint("fake_good", "fake_plugins:good", group),
        EntryPoint("fake_missing", "no_such_module_for_shimmy:MODEL", group),
        EntryPoint("fake_number", "fake_plugins:NOT_A_MODEL", group),
        EntryPoint("fake_misnamed", "fake_plugins:MISNAMED", group),
        EntryPoint("fake_no_bounds", "fake_plugins:NO_BOUNDS", group),
    ]
    real = registry.entry_points
    monkeypatch.setattr(registry, "entry_points", lambda group: [*real(group=group), *eps])
    registry.discover(reload=True)
    yield
    monkeypatch.undo()
    registry.discover(reload=True)


def test_broken_plugins_are_reported_and_skipped(fake_entry_points):
    assert set(MODELS) | {"fake_good"} == set(list_models())
    reasons = {b.name: b.reason for b in broken_models()}
    assert set(reasons) == {"fake_missing", "fake_number", "fake_misnamed", "fake_no_bounds"}
    assert reasons["fake_missing"].startswith("ModuleNotFoundError")
    assert "int, not a dynamics.Model" in reasons["fake_number"]
    assert "entry point 'fake_misnamed' gives model 'other_name'" in reasons["fake_misnamed"]
    assert "rule 10 (design)" in reasons["fake_no_bounds"]
    with pytest.raises(ModelNotFoundError, match="could not be loaded: ModuleNotFoundError"):
        get_model("fake_missing")
    assert get_model("fake_good").name == "fake_good"
    assert get_model("dual_axle_9dof").nx == 22  # the tool keeps working


def test_discovery_is_restored_after_the_fakes():
    assert list_models() == MODELS and not broken_models()
    with pytest.raises(ModelNotFoundError, match="unknown model 'fake_good'"):
        get_model("fake_good")


def test_paramspec_units_are_si_or_declared_edge_units():
    """Rule 2 on the tables: an edge unit declares its SI base, values stay SI inside."""
    for name in MODELS:
        for s in get_model(name).params:
            assert isinstance(s, ParamSpec) and s.unit.strip(), (name, s.name)
            if s.edge_unit:
                assert s.unit == "rad" and s.edge_name == f"{s.name}_{s.edge_unit}", (name, s.name)
