"""The OpenAPI document: every operation has a unique readable id and a typed response schema,
and every response field is described and concretely typed (generated clients:
tests/system/test_generated_clients.py)."""

from __future__ import annotations

import re

import pytest

from app.service import Settings, create_app
from app.service.executors import ThreadExecutor


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    d = tmp_path_factory.mktemp("oapi")
    return create_app(Settings(data_dir=d, sync_limits={"sweep": 4}), executor=ThreadExecutor())


def test_operation_ids_are_unique_and_readable_and_responses_typed(app):
    spec = app.openapi()
    comps = spec["components"]["schemas"]
    ids, untyped = [], []
    for path, ops in spec["paths"].items():
        for method, op in ops.items():
            ids.append(op["operationId"])
            assert re.fullmatch(r"[a-z]+(_[a-z]+)+|[a-z]+", op["operationId"]), op["operationId"]
            assert op.get("tags"), (method, path)
            for code, resp in op["responses"].items():
                content = resp.get("content")
                assert content, f"{method} {path} {code}: no content schema"
                for media, body in content.items():
                    schema = body.get("schema", body.get("itemSchema"))
                    assert schema is not None, f"{method} {path} {code} {media}"
                    _field_problems(schema, comps, f"{method} {path} {code}", set(), untyped)
    assert len(ids) == len(set(ids)), ids
    assert untyped == []


def _field_problems(schema, comps, path, seen, out):
    """Response fields without a description, untyped schemas ({}) and bare objects (a map or
    object whose values accept anything), following $refs."""
    if isinstance(schema, bool):
        if schema:
            out.append(f"{path}: accepts anything")
        return
    if "$ref" in schema:
        name = schema["$ref"].rsplit("/", 1)[1]
        if name not in seen:
            seen.add(name)
            _field_problems(comps[name], comps, name, seen, out)
        return
    if not set(schema) - {"title", "description", "examples", "default", "deprecated"}:
        out.append(f"{path}: untyped (accepts anything)")
    if schema.get("type") == "object" and "properties" not in schema:
        extra = schema.get("additionalProperties", True)
        if extra is True or extra == {}:
            out.append(f"{path}: bare object")
    for key in ("anyOf", "oneOf", "allOf", "prefixItems"):
        for k, sub in enumerate(schema.get(key, [])):
            _field_problems(sub, comps, f"{path}/{key}[{k}]", seen, out)
    for key in ("items", "additionalProperties", "contentSchema"):
        if isinstance(schema.get(key), dict):
            _field_problems(schema[key], comps, f"{path}/{key}", seen, out)
    for name, sub in schema.get("properties", {}).items():
        if not (isinstance(sub, dict) and str(sub.get("description", "")).strip()):
            out.append(f"{path}.{name}: no description")
        _field_problems(sub, comps, f"{path}.{name}", seen, out)


def test_every_response_field_is_described_and_concretely_typed(app):
    spec = app.openapi()
    comps = spec["components"]["schemas"]
    problems: list[str] = []
    seen: set[str] = set()
    for path, ops in spec["paths"].items():
        for method, op in ops.items():
            for code, resp in op["responses"].items():
                for body in resp.get("content", {}).values():
                    for key in ("schema", "itemSchema"):
                        if key in body:
                            _field_problems(
                                body[key], comps, f"{method} {path} {code}", seen, out=problems
                            )
    assert problems == []
    # the recommendation result is reached (not skipped by a missing $ref)
    assert {"Recommendation", "DesignReport", "SampleRecord", "Sensitivities"} <= seen


def test_the_checker_catches_an_undescribed_field_and_a_bare_object():
    comps = {
        "R": {
            "type": "object",
            "properties": {"a": {"type": "number"}, "b": {"type": "object", "description": "x"}},
        }
    }
    out: list[str] = []
    _field_problems({"$ref": "#/components/schemas/R"}, comps, "r", set(), out)
    assert out == ["R.a: no description", "R.b: bare object"]


def test_event_stream_declares_media_type_event_schema_and_string_last_event_id(app):
    op = app.openapi()["paths"]["/v1/jobs/{job_id}/events"]["get"]
    stream = op["responses"]["200"]["content"]["text/event-stream"]
    assert stream["schema"]["type"] == "string"
    data = stream["itemSchema"]["properties"]["data"]
    assert data["contentSchema"] == {"$ref": "#/components/schemas/JobEvent"}
    header = next(p for p in op["parameters"] if p["name"] == "Last-Event-ID")
    types = {s.get("type") for s in header["schema"].get("anyOf", [header["schema"]])}
    assert "string" in types and "integer" not in types


def test_parameter_names_are_not_enums_that_collide_by_case(app):
    """openapi-python-client (defaults) makes enum members upper case: I_k and i_k collide."""
    spec = app.openapi()
    bad = []

    def walk(o, path):
        if isinstance(o, dict):
            vals = [v for v in o.get("enum", []) if isinstance(v, str)]
            if len({v.upper() for v in vals}) != len(vals):
                bad.append(path)
            for k, v in o.items():
                walk(v, f"{path}/{k}")
        elif isinstance(o, list):
            for i, v in enumerate(o):
                walk(v, f"{path}[{i}]")

    walk(spec, "")
    assert bad == []
    fold = spec["components"]["schemas"]["WholeVehicle7dofAnalysisRequest"]["properties"][
        "fold_params"
    ]
    names = [c["const"] for c in fold["items"]["oneOf"]]
    assert {"I_k", "i_k", "m", "mu"} <= set(names)  # the names as the model spells them
    assert all(c["description"] for c in fold["items"]["oneOf"])
