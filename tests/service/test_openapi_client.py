"""The OpenAPI document generates a working typed client (openapi-python-client, offline) that
authenticates with an API key (its ``AuthenticatedClient``, from the document's bearer security
scheme), and every operation has a unique readable id and a typed response schema."""

from __future__ import annotations

import importlib
import json
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.service import Settings, create_app
from app.service.executors import ThreadExecutor
from app.service.users import Users


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    d = tmp_path_factory.mktemp("oapi")
    app = create_app(Settings(data_dir=d, sync_limits={"sweep": 4}), executor=ThreadExecutor())
    app.state.test_key = Users(app.state.service.store.engine).add("client-user")
    return app


def _untyped(schema, comps, path, seen, out):
    """Collect paths of schemas that accept anything ({} / Any), following $refs."""
    if isinstance(schema, bool):
        return
    if "$ref" in schema:
        name = schema["$ref"].rsplit("/", 1)[1]
        if name not in seen:
            seen.add(name)
            _untyped(comps[name], comps, name, seen, out)
        return
    keys = set(schema) - {"title", "description", "examples", "default", "deprecated"}
    if not keys:
        out.append(path)
    for key in ("anyOf", "oneOf", "allOf", "prefixItems"):
        for k, sub in enumerate(schema.get(key, [])):
            _untyped(sub, comps, f"{path}/{key}[{k}]", seen, out)
    for key in ("items", "additionalProperties", "contentSchema"):
        if isinstance(schema.get(key), dict):
            _untyped(schema[key], comps, f"{path}/{key}", seen, out)
    for name, sub in schema.get("properties", {}).items():
        _untyped(sub, comps, f"{path}.{name}", seen, out)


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
                    _untyped(schema, comps, f"{method} {path} {code}", set(), untyped)
    assert len(ids) == len(set(ids)), ids
    assert untyped == []


def test_generated_client_drives_a_sweep_and_a_job(app, tmp_path):
    spec_path = tmp_path / "openapi.json"
    spec_path.write_text(json.dumps(app.openapi()))
    cfg = tmp_path / "config.yaml"
    # literal enums: parameter names such as I_k and i_k differ only in case
    # text/csv (the calibration upload) is sent as raw bytes by the generated client
    cfg.write_text(
        "literal_enums: true\npackage_name_override: shimmy_client\n"
        "content_type_overrides:\n  text/csv: application/octet-stream\n"
    )
    exe = Path(sys.executable).with_name("openapi-python-client")
    out = subprocess.run(
        [
            str(exe),
            "generate",
            "--path",
            str(spec_path),
            "--output-path",
            str(tmp_path / "shimmy_client"),
            "--meta",
            "none",
            "--config",
            str(cfg),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "Warning" not in out.stdout + out.stderr, out.stdout + out.stderr

    sys.path.insert(0, str(tmp_path))
    try:
        client_mod = importlib.import_module("shimmy_client")
        models = importlib.import_module("shimmy_client.models")
        api = "shimmy_client.api."
        list_models = importlib.import_module(api + "models.list_models")
        create_sweep = importlib.import_module(api + "sweeps.create_sweep")
        get_job = importlib.import_module(api + "jobs.get_job")
        get_job_result = importlib.import_module(api + "jobs.get_job_result")

        with TestClient(app) as http:
            # the generated clients' own httpx.Client, on the app in-process
            to_app = {"transport": http._transport}
            base = "http://testserver"
            client = client_mod.AuthenticatedClient(
                base_url=base, token=app.state.test_key, httpx_args=to_app
            )
            anonymous = client_mod.Client(base_url=base, httpx_args=to_app)
            wrong = client_mod.AuthenticatedClient(
                base_url=base, token="shimmy_000000000000_" + "x" * 43, httpx_args=to_app
            )
            for c in (anonymous, wrong):
                denied = get_job.sync_detailed("0" * 32, client=c)
                assert denied.status_code == 401
                assert denied.headers["www-authenticate"].startswith("Bearer")
                assert isinstance(denied.parsed, models.ErrorResponse)

            catalogue = list_models.sync(client=client)
            assert isinstance(catalogue, models.ModelList)
            assert "dual_axle_9dof" in [m.name for m in catalogue.models]

            body = models.DualAxle9DofSweepRequest.from_dict(
                {
                    "model": "dual_axle_9dof",
                    "speeds_kmh": [40.0, 60.0],
                    "excitations_deg": [2.0, 10.0],
                    "parameters": {"caster_deg": 3.0},
                }
            )
            report = create_sweep.sync(client=client, body=body)
            assert isinstance(report, models.SweepReport), report
            assert report.cases == 4 and report.speeds_kmh == [40.0, 60.0]

            big = models.DualAxle9DofSweepRequest.from_dict(
                {
                    "model": "dual_axle_9dof",
                    "speeds_kmh": {"lo": 40.0, "hi": 60.0, "step": 10.0},
                    "excitations_deg": [2.0, 10.0],
                }
            )
            accepted = create_sweep.sync_detailed(client=client, body=big)
            assert accepted.status_code == 202
            job = accepted.parsed
            assert isinstance(job, models.JobStatus) and job.owner == "client-user"
            deadline = time.monotonic() + 60
            while job.state not in ("done", "failed") and time.monotonic() < deadline:
                time.sleep(0.05)
                job = get_job.sync(job.id, client=client)
            assert job.state == "done"
            result = get_job_result.sync(job.id, client=client)
            assert type(result).__name__ == "SweepJobResult"
            assert result.result.cases == 6

            bad = models.DualAxle9DofSweepRequest.from_dict(
                {"model": "dual_axle_9dof", "speeds_kmh": [40.0], "mu": 3.0}
            )
            err = create_sweep.sync(client=client, body=bad)
            assert isinstance(err, models.ValidationErrorResponse)
            assert err.detail[0].field.startswith("mu")
    finally:
        sys.path.remove(str(tmp_path))
        for name in [m for m in sys.modules if m.split(".")[0] == "shimmy_client"]:
            del sys.modules[name]
