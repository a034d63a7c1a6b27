"""Clients generated from the published OpenAPI document with each generator's *default*
settings drive a live ``shimmy serve``: openapi-python-client (Python) and openapi-typescript +
openapi-fetch (TypeScript, type-checked by tsc --strict and run by node). Each submits a sweep job
and a recommendation job, streams their server-sent events (phases, ETA) through the generated
operation and reads the typed results. Authentication is on (the server has users): both clients
send the user's API key as a Bearer token (openapi-python-client's ``AuthenticatedClient``, from
the document's security scheme; openapi-fetch's headers), and the Python one is refused (401)
without a key or with a wrong one."""

from __future__ import annotations

import importlib
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import httpx
import pytest

from tests.support.server import LiveServer
from tests.support.skip_policy import strict_skips

pytestmark = pytest.mark.slow

#: npm packages of the TypeScript client (versions pinned for a reproducible check).
NPM_TOOLS = (
    "openapi-typescript@7.13.0",
    "openapi-fetch@0.17.0",
    "typescript@5.9.3",
    "@types/node@20",
)
CLIENT_TS = Path(__file__).with_name("clients") / "client.ts"
REC_BODY = {
    "model": "dual_axle_9dof",
    "mu_cases": [0.8],
    "speeds_kmh": {"lo": 40.0, "hi": 60.0},
    "options": {"n_samples": 4},
}


def _unavailable(why: str) -> None:
    """Outside CI the TypeScript half skips with the reason; under CI (strict skips) it fails:
    scripts/setup installs node and npm there and the npm registry must be reachable."""
    if strict_skips():
        pytest.fail(f"CI: {why}")
    pytest.skip(why)


def _npm_tools() -> Path:
    """node_modules with the TypeScript tools, installed once into the shimmy cache folder."""
    if shutil.which("npm") is None or shutil.which("node") is None:
        _unavailable(
            "node and npm are needed for the TypeScript client (scripts/setup installs them)"
        )
    cache = Path(os.environ.get("SHIMMY_CACHE_DIR", Path.home() / ".cache" / "shimmy"))
    home = cache / (
        "ts-client-" + "-".join(t.replace("@", "_").replace("/", "_") for t in NPM_TOOLS)
    )
    if not (home / "node_modules" / ".bin" / "tsc").exists():
        home.mkdir(parents=True, exist_ok=True)
        (home / "package.json").write_text('{"private": true, "type": "module"}\n')
        out = subprocess.run(
            ["npm", "install", "--no-audit", "--no-fund", "--silent", *NPM_TOOLS],
            cwd=home,
            capture_output=True,
            text=True,
            timeout=600,
        )
        if out.returncode != 0:  # offline: no npm registry to install the tools from
            _unavailable(f"npm install {' '.join(NPM_TOOLS)} failed: {out.stderr.strip()[-300:]}")
    return home


def _sse_events(raw: bytes) -> list[dict]:
    """The data of each event in a text/event-stream body."""
    out = []
    for block in raw.decode().replace("\r\n", "\n").split("\n\n"):
        data = [ln[6:] for ln in block.split("\n") if ln.startswith("data: ")]
        if data:
            out.append(json.loads("\n".join(data)))
    return out


def _check_events(events: list[dict], what: str) -> None:
    states = [e["state"] for e in events if e["type"] == "state"]
    assert states[-1] == "done", (what, events[-3:])
    phases = [e.get("phase") for e in events if e["type"] == "progress" and e.get("phase")]
    assert phases, (what, "no phase in the progress events")
    running = [e for e in events if e["type"] == "progress" and e["state"] == "running"]
    assert all(e["elapsed_s"] is not None for e in running), what


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    d = tmp_path_factory.mktemp("clients")
    srv = LiveServer(d / "srv", env={"SHIMMY_WORKERS": "2"})
    key = srv.add_user("client-user")  # a server with users needs a key on every job route
    with srv:
        spec = httpx.get(srv.url + "/openapi.json", timeout=30).json()
        (d / "openapi.json").write_text(json.dumps(spec))
        yield srv, d, key


def _python_client(srv, d: Path, key: str, out: dict) -> None:
    """Generate with defaults (no config file), then run a sweep and a recommendation job."""
    exe = Path(sys.executable).with_name("openapi-python-client")
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    gen = subprocess.run(
        [
            str(exe),
            "generate",
            "--path",
            str(d / "openapi.json"),
            "--output-path",
            str(d / "pyclient"),
            "--meta",
            "none",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    out["generate"] = gen.stdout + gen.stderr
    assert gen.returncode == 0, out["generate"]
    pkg = d / "pyclient"
    sys.path.insert(0, str(d))
    try:
        name = pkg.name
        client_mod = importlib.import_module(name)
        models = importlib.import_module(name + ".models")
        api = name + ".api."
        create_sweep = importlib.import_module(api + "sweeps.create_sweep")
        create_rec = importlib.import_module(api + "recommendations.create_recommendation")
        events_op = importlib.import_module(api + "jobs.stream_job_events")
        get_job = importlib.import_module(api + "jobs.get_job")
        get_result = importlib.import_module(api + "jobs.get_job_result")
        timeout = httpx.Timeout(300.0)
        client = client_mod.AuthenticatedClient(base_url=srv.url, token=key, timeout=timeout)
        anonymous = client_mod.Client(base_url=srv.url, timeout=timeout)
        wrong = client_mod.AuthenticatedClient(
            base_url=srv.url, token="shimmy_000000000000_" + "x" * 43, timeout=timeout
        )
        for c in (anonymous, wrong):
            denied = get_job.sync_detailed("0" * 32, client=c)
            assert denied.status_code == 401
            assert denied.headers["www-authenticate"].startswith("Bearer")
            assert isinstance(denied.parsed, models.ErrorResponse)
        bad = models.DualAxle9DofSweepRequest.from_dict(
            {"model": "dual_axle_9dof", "speeds_kmh": [40.0], "mu": 3.0}
        )
        err = create_sweep.sync(client=client, body=bad)
        assert isinstance(err, models.ValidationErrorResponse)
        assert err.detail[0].field.startswith("mu")
        body = models.DualAxle9DofSweepRequest.from_dict(
            {
                "model": "dual_axle_9dof",
                "speeds_kmh": {"lo": 40, "hi": 60, "step": 10},
                "excitations_deg": [2.0, 10.0],
            }
        )
        job = create_sweep.sync_detailed(client=client, body=body, prefer="respond-async")
        assert job.status_code == 202 and isinstance(job.parsed, models.JobStatus)
        assert job.parsed.owner == "client-user"
        ev = events_op.sync_detailed(job.parsed.id, client=client)
        sweep_events = [models.JobEvent.from_dict(e).to_dict() for e in _sse_events(ev.content)]
        res = get_result.sync(job.parsed.id, client=client)
        assert type(res).__name__ == "SweepJobResult" and res.result.cases == 6
        rbody = models.DualAxle9DofRecommendationRequest.from_dict(REC_BODY)
        rjob = create_rec.sync_detailed(client=client, body=rbody)
        assert rjob.status_code == 202, rjob.content
        rev = events_op.sync_detailed(rjob.parsed.id, client=client)
        rec_events = [models.JobEvent.from_dict(e).to_dict() for e in _sse_events(rev.content)]
        rres = get_result.sync(rjob.parsed.id, client=client)
        assert type(rres).__name__ == "RecommendationJobResult"
        first = rres.result.recommendations[0]
        out.update(
            sweep_events=sweep_events,
            rec_events=rec_events,
            rec_status=first.status,
            margin=first.hopf_margin.achieved,
            nominal=first.hopf_margin.nominal,
            definition=first.hopf_margin.definition,
        )
    finally:
        sys.path.remove(str(d))
        for m in [m for m in sys.modules if m.split(".")[0] == "pyclient"]:
            del sys.modules[m]


@pytest.fixture(scope="module")
def python_run(served) -> dict:
    """The Python client's run (generated with defaults), shared by both tests."""
    srv, d, key = served
    py: dict = {}
    _python_client(srv, d, key, py)
    return py


def test_python_client_generated_with_defaults_runs_jobs_and_streams(python_run):
    py = python_run
    # defaults, no config: the one piece left out is the text/csv upload (openapi-python-client
    # sends only JSON, form, multipart and octet-stream bodies); its client calls the JSON route
    # POST /v1/calibrations with the CSV as text instead
    warned = re.findall(r"WARNING parsing (\S+ \S+)", py["generate"])
    assert warned in ([], ["POST /v1/calibrations/csv"]), py["generate"]
    assert "Unsupported content type text/csv" in py["generate"] or not warned
    assert py["generate"].count("WARNING") == len(warned), py["generate"]
    for what, events in (
        ("python sweep", py["sweep_events"]),
        ("python recommendation", py["rec_events"]),
    ):
        _check_events(events, what)
    phases = {e.get("phase") or "" for e in py["rec_events"]}
    assert any("sampling" in p for p in phases) and any("verifying" in p for p in phases), phases
    assert "friction excluded" in py["definition"]


def test_typescript_client_generated_with_defaults_runs_jobs_and_streams(served, python_run):
    srv, d, key = served
    tools = _npm_tools()
    ts = d / "tsclient"
    ts.mkdir()
    (ts / "package.json").write_text('{"private": true, "type": "module"}\n')
    (ts / "node_modules").symlink_to(tools / "node_modules")
    bin_ = tools / "node_modules" / ".bin"
    gen = subprocess.run(
        [str(bin_ / "openapi-typescript"), str(d / "openapi.json"), "-o", str(ts / "schema.d.ts")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert gen.returncode == 0, gen.stdout + gen.stderr
    shutil.copy(CLIENT_TS, ts / "client.ts")
    tsc = subprocess.run(
        [
            str(bin_ / "tsc"),
            "--strict",
            "--target",
            "es2022",
            "--module",
            "nodenext",
            "--moduleResolution",
            "nodenext",
            "--skipLibCheck",
            "--types",
            "node",
            "client.ts",
        ],
        cwd=ts,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert tsc.returncode == 0, tsc.stdout + tsc.stderr  # the generated types check the calls
    node = subprocess.run(
        ["node", "client.js", srv.url, key], cwd=ts, capture_output=True, text=True, timeout=900
    )
    assert node.returncode == 0, node.stderr + srv.log()
    tsout = json.loads(node.stdout)
    assert "dual_axle_9dof" in tsout["models"]
    assert tsout["sweep"]["cases"] == 6
    for what, events in (
        ("ts sweep", tsout["sweep"]["events"]),
        ("ts recommendation", tsout["recommendation"]["events"]),
    ):
        _check_events(events, what)
    # the same request gives the same answer through both clients
    py = python_run
    assert py["rec_status"] == tsout["recommendation"]["status"]
    assert py["margin"] == tsout["recommendation"]["margin"]
    assert py["nominal"] == tsout["recommendation"]["nominal_margin"]
    assert "friction excluded" in tsout["recommendation"]["definition"]
