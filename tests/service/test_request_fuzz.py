"""Bad input at the API: property-based tests over the *generated* request schema (OpenAPI).

* Any finite, in-range request of a small sweep (1–2 cases, every model, random parameter
  subsets with values anywhere in their ranges, endpoints included, random μ and preset) is
  answered 200 with a report, or 422 ``computation_failed`` with a reason: never a 5xx, never
  NaN/Infinity in the body, every failed case listed with its reason, within the sync bound.
  The same through a job (``Prefer: respond-async``): done with a result or failed with a reason.
* Out-of-range, non-finite and mistyped values of every numeric field answer 422 naming the
  field as the user wrote it (``parameters.<edge name>``, ``mu``, ``speeds_kmh.0``, ...).
* Stiff and degenerate corners (largest stiffnesses, smallest inertias, extreme speed and
  excitation) answer promptly with reported case failures.
* The per-case wall-time cap reaches the numerics (sync, thread jobs, process-pool jobs).

Numbers: ``EXAMPLES_OK`` in-range requests per model, ``EXAMPLES_BAD`` rejected ones in all;
the counts are printed at the end of the module (``request-fuzz: ...``).
"""

from __future__ import annotations

import json
import math
import time
from collections import Counter

import pytest
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st
from pydantic import BaseModel, ConfigDict

from app.service.executors import LocalProcessExecutor, ThreadExecutor
from app.service.kind_registry import JobKind
from app.service.kinds import sweep as sweep_kind
from app.service.validation_errors import UNION_TAGS
from dynamics import get_model, list_models
from tests.support.jobs import FakeResult, options_job
from tests.support.polling import wait_state
from tests.support.service import builtin, client, registry

MODELS = list_models()
EXAMPLES_OK = 60  # per model, synchronous; plus EXAMPLES_JOB through jobs
EXAMPLES_JOB = 15
EXAMPLES_BAD = 300
SYNC_TIMEOUT_S = 30.0
COUNT: Counter[str] = Counter()


class Empty(BaseModel):
    """Request of the test-only kind: nothing."""

    model_config = ConfigDict(extra="forbid")


@pytest.fixture(scope="module", autouse=True)
def report_counts(request):
    yield
    line = "request-fuzz: " + ", ".join(f"{k}={v}" for k, v in sorted(COUNT.items()))
    tr = request.config.pluginmanager.get_plugin("terminalreporter")
    capman = request.config.pluginmanager.get_plugin("capturemanager")
    if tr is not None and capman is not None:
        with capman.global_and_fixture_disabled():
            tr.write_line("")
            tr.write_line(line)


@pytest.fixture(scope="module")
def api(tmp_path_factory):
    d = tmp_path_factory.mktemp("input")
    with client(d, builtin(), ThreadExecutor(workers=1), sync_timeout_s=SYNC_TIMEOUT_S) as c:
        yield c, c.app.openapi()


def strict_json(text: str):
    """Parse JSON refusing NaN/Infinity (what a strict client does)."""

    def bad(token):
        raise AssertionError(f"non-finite number {token} in a response")

    return json.loads(text, parse_constant=bad)


# --------------------------------------------------------------------------- schema -> data
def _resolve(spec: dict, schema: dict) -> dict:
    while "$ref" in spec:
        spec = schema["components"]["schemas"][spec["$ref"].rsplit("/", 1)[1]]
    return spec


def _number(prop: dict) -> st.SearchStrategy[float]:
    lo = prop.get("minimum", prop.get("exclusiveMinimum"))
    hi = prop.get("maximum", prop.get("exclusiveMaximum"))
    excl_lo, excl_hi = "exclusiveMinimum" in prop, "exclusiveMaximum" in prop
    inner = st.floats(
        lo, hi, exclude_min=excl_lo, exclude_max=excl_hi, allow_nan=False, allow_infinity=False
    )
    ends = [x for x, ex in ((lo, excl_lo), (hi, excl_hi)) if not ex]
    if lo is not None and lo > 0 and hi / lo > 100:  # wide positive range: log-uniform
        inner = st.floats(math.log(lo), math.log(hi)).map(lambda z: min(hi, max(lo, math.exp(z))))
    return st.one_of(st.sampled_from(ends), inner) if ends else inner


def _request_component(schema: dict, model: str) -> dict:
    for name, comp in schema["components"]["schemas"].items():
        props = comp.get("properties", {})
        if name.endswith("SweepRequest") and props.get("model", {}).get("const") == model:
            return comp
    raise AssertionError(f"no sweep request component for {model}")


@st.composite
def sweep_requests(draw, schema: dict, model: str) -> dict:
    """A small in-range sweep request, drawn from the OpenAPI request schema."""
    comp = _request_component(schema, model)
    props = comp["properties"]
    params = _resolve(props["parameters"], schema)["properties"]
    names = draw(st.lists(st.sampled_from(sorted(params)), max_size=8, unique=True))
    body: dict = {"model": model, "parameters": {n: draw(_number(params[n])) for n in names}}
    presets = [v["const"] for v in props["preset"]["anyOf"] if "const" in v]
    if presets and draw(st.booleans()):
        body["preset"] = draw(st.sampled_from(presets))
    mu_one, mu_list = props["mu"]["anyOf"][0]["oneOf"]
    mu = draw(st.sampled_from(["none", "one", "list"]))
    if mu == "one":
        body["mu"] = draw(_number(mu_one))
    elif mu == "list":
        n = mu_list["minItems"]
        body["mu"] = draw(st.lists(_number(mu_list["items"]), min_size=n, max_size=n))
    speed = props["speeds_kmh"]["oneOf"][0]["items"]
    body["speeds_kmh"] = draw(st.lists(_number(speed), min_size=1, max_size=2))
    body["excitations_deg"] = [draw(_number(props["excitations_deg"]["items"]))]
    return body


def check_report(body: dict, rep: dict) -> None:
    n_s, n_e = len(body["speeds_kmh"]), len(body["excitations_deg"])
    assert rep["cases"] == n_s * n_e
    failed = {(f["speed_kmh"], f["excitation_deg"]) for f in rep["failures"]}
    assert all(f["reason"] for f in rep["failures"])
    for i, v in enumerate(rep["speeds_kmh"]):
        for e, a in enumerate(rep["excitations_deg"]):
            assert rep["status"][i][e], "every case has a status"
            amps = [rep["amplitude_deg"][w][i][e] for w in rep["amplitude_deg"]]
            if (v, a) in failed:
                assert all(x is None for x in amps)
            else:
                assert all(x is not None and math.isfinite(x) and x >= 0 for x in amps)


def post_sweep(c, body: dict, **kw):
    t0 = time.monotonic()
    r = c.post("/v1/sweeps", json=body, **kw)
    el = time.monotonic() - t0
    assert r.status_code < 500, r.text
    assert el < SYNC_TIMEOUT_S + 5
    return r


# --------------------------------------------------------------------------- in range
@pytest.mark.parametrize("model", MODELS)
def test_in_range_small_sweeps_answer_a_report_or_a_reported_failure(api, model):
    c, schema = api

    @seed(20241214)
    @settings(
        max_examples=EXAMPLES_OK,
        deadline=None,
        derandomize=False,
        suppress_health_check=list(HealthCheck),
    )
    @given(body=sweep_requests(schema, model))
    def check(body):
        COUNT["in_range_sync"] += 1
        r = post_sweep(c, body)
        out = strict_json(r.text)
        if r.status_code == 422:  # a numerical failure of the whole request, with its reason
            assert [d["type"] for d in out["detail"]] == ["computation_failed"], out
            assert out["detail"][0]["msg"]
            COUNT["in_range_reported_failure"] += 1
            return
        assert r.status_code == 200, r.text
        check_report(body, out)
        COUNT["in_range_failed_cases"] += len(out["failures"])

    check()


def test_in_range_sweeps_as_jobs_end_done_or_failed_with_a_reason(api):
    c, schema = api

    @seed(20241215)
    @settings(
        max_examples=EXAMPLES_JOB,
        deadline=None,
        derandomize=False,
        suppress_health_check=list(HealthCheck),
    )
    @given(data=st.data())
    def check(data):
        COUNT["in_range_job"] += 1
        body = data.draw(sweep_requests(schema, data.draw(st.sampled_from(MODELS))))
        r = post_sweep(c, body, headers={"Prefer": "respond-async"})
        assert r.status_code == 202, r.text
        job_id = r.json()["id"]
        job = wait_state(c, job_id, timeout=60)
        assert job["state"] in ("done", "failed"), job
        if job["state"] == "failed":
            assert job["error"]["reason"] and job["error"]["type"] != "WorkerDied"
            return
        res = c.get(f"/v1/jobs/{job_id}/result")
        check_report(body, strict_json(res.text)["result"])

    check()


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("corner", ["stiff_light", "soft_light", "all_max", "all_min"])
def test_stiff_and_degenerate_corners_answer_promptly_with_reasons(api, model, corner):
    c, _ = api
    m = get_model(model)
    over = {}
    for s in m.params:
        stiff = s.unit.startswith("N") and "/" in s.unit and "s" not in s.unit.split("/")[0]
        inertia = s.unit in ("kg·m²", "kg")
        if corner == "all_max":
            over[s.edge_name] = s.to_edge(s.hi)
        elif corner == "all_min":
            over[s.edge_name] = s.to_edge(s.lo)
        elif inertia:
            over[s.edge_name] = s.to_edge(s.lo)
        elif stiff:
            over[s.edge_name] = s.to_edge(s.hi if corner == "stiff_light" else s.lo)
    body = {
        "model": model,
        "parameters": over,
        "speeds_kmh": [0.0, 400.0],
        "excitations_deg": [45.0],
    }
    t0 = time.monotonic()
    r = post_sweep(c, body)
    COUNT["corners"] += 1
    assert time.monotonic() - t0 < 20, "a degenerate set must not hold a worker"
    out = strict_json(r.text)
    if r.status_code == 422:
        assert out["detail"][0]["type"] in ("computation_failed", "parameter"), out
        assert out["detail"][0]["msg"]
        return
    assert r.status_code == 200, r.text
    check_report(body, out)


# --------------------------------------------------------------------------- out of range
def _bad_cases(model: str, schema: dict) -> list[tuple[str, dict]]:
    """(field name expected in the 422, property schema) for every numeric field."""
    comp = _request_component(schema, model)
    props = comp["properties"]
    params = _resolve(props["parameters"], schema)["properties"]
    out = [(f"parameters.{n}", p) for n, p in params.items()]
    mu_one, mu_list = props["mu"]["anyOf"][0]["oneOf"]
    out += [("mu.value", mu_one), ("mu.per_wheel.1", mu_list["items"])]
    out += [("speeds_kmh.list.0", props["speeds_kmh"]["oneOf"][0]["items"])]
    rng = _resolve(props["speeds_kmh"]["oneOf"][1], schema)["properties"]
    out += [(f"speeds_kmh.range.{k}", rng[k]) for k in ("lo", "hi", "step")]
    out += [("excitations_deg.0", props["excitations_deg"]["items"])]
    return out


def _place(body: dict, field: str, token: str) -> str:
    """The request as JSON text with the raw JSON ``token`` at ``field``."""
    marker = "__BAD__"
    b = json.loads(json.dumps(body))
    parts = field.split(".")
    if parts[0] == "parameters":
        b["parameters"] = {parts[1]: marker}
    elif field == "mu.value":
        b["mu"] = marker
    elif field.startswith("mu.per_wheel"):
        n = len(get_model(b["model"]).adhesion_params)
        b["mu"] = [0.8] * n
        b["mu"][1] = marker
    elif field == "speeds_kmh.list.0":
        b["speeds_kmh"] = [marker, 40.0]
    elif field.startswith("speeds_kmh.range"):
        b["speeds_kmh"] = {"lo": 10.0, "hi": 20.0, "step": 5.0}
        b["speeds_kmh"][parts[2]] = marker
    elif field == "excitations_deg.0":
        b["excitations_deg"] = [marker]
    return json.dumps(b).replace(f'"{marker}"', token)


@st.composite
def bad_values(draw, prop: dict) -> str:
    """A raw JSON token outside the property's range, non-finite, or of the wrong type."""
    lo = prop.get("minimum", prop.get("exclusiveMinimum"))
    hi = prop.get("maximum", prop.get("exclusiveMaximum"))
    options = [
        st.sampled_from(["NaN", "Infinity", "-Infinity", "1e999", "-1e999"]),
        st.sampled_from(['"1.0"', "true", "false", "null", "[]", "{}", '"NaN"']),
    ]
    if hi is not None:
        options.append(st.floats(hi, 1e300, exclude_min=True).map(repr))
    if lo is not None:
        lo_ok = "exclusiveMinimum" not in prop
        options.append(st.floats(-1e300, lo, exclude_max=lo_ok).map(repr))
    return draw(st.one_of(options))


@seed(20241216)
@settings(
    max_examples=EXAMPLES_BAD,
    deadline=None,
    derandomize=False,
    suppress_health_check=list(HealthCheck),
)
@given(data=st.data())
def test_out_of_range_non_finite_and_mistyped_values_are_422_naming_the_field(api, data):
    c, schema = api
    model = data.draw(st.sampled_from(MODELS))
    field, prop = data.draw(st.sampled_from(_bad_cases(model, schema)))
    token = data.draw(bad_values(prop))
    base = {"model": model, "speeds_kmh": [40.0], "excitations_deg": [2.0]}
    raw = _place(base, field, token)
    COUNT["rejected"] += 1
    r = c.post("/v1/sweeps", content=raw, headers={"content-type": "application/json"})
    assert r.status_code == 422, (raw, r.status_code, r.text)
    fields = [d["field"] for d in strict_json(r.text)["detail"]]
    # the field as the user wrote it: no union tags (mu.value -> mu, speeds_kmh.list.0 -> ...0)
    edge = ".".join(p for p in field.split(".") if p not in UNION_TAGS)
    if field.startswith(("mu", "speeds")):  # a union: a wrong type may be named at the union
        expected = {edge, edge.rsplit(".", 1)[0], edge.split(".")[0]}
    else:
        expected = {edge}
    assert expected & set(fields), (raw, fields)
    assert not UNION_TAGS & {p for f in fields for p in f.split(".")}, fields


# --------------------------------------------------------------------------- per-case cap
def test_the_per_case_wall_time_cap_reaches_the_numerics(tmp_path, monkeypatch):
    """SHIMMY_CASE_MAX_SECONDS is handed to run_sweep(max_seconds=...) when run_sweep takes
    it (sync answers and jobs), and to any kind whose job function accepts case_max_seconds,
    also in worker processes."""
    seen = []
    real = sweep_kind.run_sweep

    def run_sweep(*args, max_seconds: float = 0.0, **kw):  # a run_sweep that takes the cap
        seen.append(max_seconds)
        return real(*args, **kw)

    monkeypatch.setattr(sweep_kind, "run_sweep", run_sweep)
    with client(tmp_path, registry(), case_max_seconds=7.5) as c:
        body = {"model": MODELS[0], "speeds_kmh": [40.0], "excitations_deg": [2.0]}
        assert c.post("/v1/sweeps", json=body).status_code == 200
        job = c.post("/v1/sweeps", json=body, headers={"Prefer": "respond-async"}).json()
        wait_state(c, job["id"])
        assert c.get("/v1/models").json()["limits"]["case_max_seconds"] == 7.5
    assert seen == [7.5, 7.5]

    opts = JobKind(
        name="opts",
        request_model=Empty,
        run=options_job,
        run_options=("case_max_seconds",),
        result_schema=FakeResult,
        path="/v1/test-opts",
        operation_id="create_opts",
        tag="jobs",
        summary="echo the run options",
        cost=None,
    )
    ex = LocalProcessExecutor(workers=1)
    with client(tmp_path, registry(opts, sweep=False), ex, case_max_seconds=7.5) as c:
        job = c.post("/v1/test-opts", json={}).json()
        wait_state(c, job["id"])
        res = c.get(f"/v1/jobs/{job['id']}/result").json()
    assert res["result"]["echo"] == {"case_max_seconds": 7.5}
