"""422 answers in edge terms: the field as the user sent it (no union tags), units on range
errors, "did you mean" for SI or misspelt names, a decimal-comma hint, and a JSON syntax error
that names the body (with line and column), not a character offset."""

from __future__ import annotations

import pytest

from tests.support import service


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    with service.client(tmp_path_factory.mktemp("e422"), service.builtin()) as c:
        yield c


def _one(r):
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    return detail[0]


def _sweep(**kw):
    return {"model": "dual_axle_9dof", "speeds_kmh": [40.0], **kw}


def test_json_syntax_error_names_the_body_with_line_and_column_and_a_decimal_comma_hint(client):
    raw = '{"model": "dual_axle_9dof",\n "speeds_kmh": [40], "mu": 0,6}'
    e = _one(client.post("/v1/sweeps", content=raw, headers={"content-type": "application/json"}))
    assert e["field"] == "body" and e["loc"] == ["body"]
    assert "line 2, column" in e["msg"] and "decimal point: 0.6" in e["msg"]


def test_union_tags_never_appear_in_field_names(client):
    e = _one(client.post("/v1/sweeps", json=_sweep(mu=3.0)))
    assert e["field"] == "mu" and "value" not in e["loc"]
    assert "dimensionless; got 3" in e["msg"]
    e = _one(client.post("/v1/sweeps", json=_sweep(speeds_kmh={"lo": 5, "hi": 900, "step": 1})))
    assert e["field"] == "speeds_kmh.hi"
    e = _one(client.post("/v1/sweeps", json=_sweep(mu=[0.8, 0.8, 0.8, 2.0])))
    assert e["field"] == "mu.3"


def test_range_errors_carry_the_edge_unit(client):
    e = _one(client.post("/v1/sweeps", json=_sweep(speeds_kmh=[40.0, 500.0])))
    assert e["field"] == "speeds_kmh.1" and "400 km/h (got 500 km/h)" in e["msg"]
    e = _one(client.post("/v1/sweeps", json=_sweep(parameters={"caster_deg": 30})))
    assert "10 deg (got 30 deg)" in e["msg"]
    body = {"model": "dual_axle_9dof", "mu_cases": [0.8], "options": {"min_caster_deg": 30}}
    e = _one(client.post("/v1/recommendations", json=body))
    assert e["field"] == "options.min_caster_deg" and "deg (got 30 deg)" in e["msg"]


def test_si_and_misspelt_names_get_did_you_mean(client):
    e = _one(client.post("/v1/sweeps", json=_sweep(parameters={"caster": 0.04})))
    assert e["field"] == "parameters.caster" and "did you mean `caster_deg`?" in e["msg"]
    e = _one(client.post("/v1/sweeps", json=_sweep(speed=3)))
    assert "did you mean `speeds_kmh`?" in e["msg"]
    e = _one(client.post("/v1/sweeps", json=_sweep(parameters={"k_t7": 1.0})))
    assert "unknown parameter 'k_t7'" in e["msg"]


def test_a_decimal_comma_in_a_string_gets_a_decimal_point_hint(client):
    e = _one(client.post("/v1/sweeps", json=_sweep(mu="0,6")))
    assert e["field"] == "mu" and "use a decimal point: 0.6" in e["msg"]
    e = _one(client.post("/v1/sweeps", json=_sweep(excitations_deg=["2,5"])))
    assert e["field"] == "excitations_deg.0" and "2.5" in e["msg"]
