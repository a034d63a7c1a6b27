"""Units as schema data: every numeric field with a unit carries ``x-unit`` in the OpenAPI
document, and it agrees with the unit the project's naming convention puts in the name
(``_kmh``, ``_deg``, ``_s``, ...) and, for parameters, with the model catalogue."""

from __future__ import annotations

import tempfile

import pytest

from app.service import Settings, create_app
from app.service.executors import ThreadExecutor

#: Name suffix -> unit (the standard: edge values carry their unit in the name). Longest first.
SUFFIX_UNITS = [
    ("_per_s", "1/s"),
    ("_seconds", "s"),
    ("_bytes", "B"),
    ("_kmh", "km/h"),
    ("_deg", "deg"),
    ("_hz", "Hz"),
    ("_s", "s"),
]
#: Fields named after a unit whose values mix units by design.
MIXED = {
    "trigger_threshold_deg",  # records of speed_kmh (km/h) and <wheel>_deg (deg)
    "dspeed_kmh",  # d(speed)/d(design variable): km/h per the variable's unit
}
#: Units without a name suffix: margins (1/s, also a suffix unit) and the Lyapunov coefficient.
OTHER_UNITS = {"1/rad²"}


@pytest.fixture(scope="module")
def app_and_doc():
    with tempfile.TemporaryDirectory() as d:
        app = create_app(Settings(data_dir=d), executor=ThreadExecutor())
        yield app, app.openapi()


@pytest.fixture(scope="module")
def catalogue(app_and_doc):
    from fastapi.testclient import TestClient

    with TestClient(app_and_doc[0]) as c:
        return c.get("/v1/models").json()["models"]


def _suffix_unit(name: str) -> str | None:
    return next((u for s, u in SUFFIX_UNITS if name.endswith(s)), None)


def test_names_with_a_unit_carry_it_as_data(app_and_doc):
    _, doc = app_and_doc
    checked = 0
    for comp_name, comp in doc["components"]["schemas"].items():
        if comp_name.endswith(("Parameters", "DesignBounds")):
            continue  # model parameters keep their papers' symbols (mu_s: static); see below
        for prop, ps in comp.get("properties", {}).items():
            unit = _suffix_unit(prop)
            if unit is None or prop in MIXED:
                continue
            assert ps.get("x-unit") == unit, f"{comp_name}.{prop}: {ps.get('x-unit')!r}"
            checked += 1
    assert checked > 60  # grids, results, limits


def test_every_x_unit_is_a_unit_and_sits_on_a_number(app_and_doc, catalogue):
    _, doc = app_and_doc
    units = {u for _, u in SUFFIX_UNITS} | OTHER_UNITS
    units |= {p["unit"] for m in catalogue for p in m["parameters"] if p["unit"] != "-"}

    def numeric(s: dict) -> bool:
        if s.get("type") in ("number", "integer") or "$ref" in s:
            return True
        subs = [s.get("items"), s.get("additionalProperties")]
        subs += s.get("anyOf", []) + s.get("oneOf", [])
        return any(isinstance(x, dict) and numeric(x) for x in subs)

    found = 0
    for comp_name, comp in doc["components"]["schemas"].items():
        for prop, ps in comp.get("properties", {}).items():
            if "x-unit" in ps:
                found += 1
                assert ps["x-unit"] in units, (comp_name, prop, ps["x-unit"])
                assert numeric(ps), f"{comp_name}.{prop} has a unit but no numbers"
    assert found > 100


def test_parameter_units_are_the_catalogue_units(app_and_doc, catalogue):
    comps = app_and_doc[1]["components"]["schemas"]
    for m in catalogue:
        name = "".join(p[:1].upper() + p[1:] for p in m["name"].split("_"))
        props = comps[f"{name}Parameters"]["properties"]
        bounds = comps[f"{name}DesignBounds"]["properties"]
        for p in m["parameters"]:
            want = None if p["unit"] == "-" else p["unit"]
            assert props[p["name"]].get("x-unit") == want, (m["name"], p["name"])
            if p["name"] in bounds:
                assert bounds[p["name"]].get("x-unit") == want, (m["name"], p["name"])
        assert any(p["unit"] not in ("-", "deg") for p in m["parameters"])  # SI units too
