"""The web form without a browser: the page is generated from GET /v1/models and the OpenAPI
request schemas, stays out of the OpenAPI document, and serves every asset itself (no CDN)."""

from __future__ import annotations

import json
import re
from html.parser import HTMLParser

import pytest

from app.web.fields import num
from app.web.model_view import GROUPS
from app.web.routes import STATIC_DIR
from tests.support import service


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    with service.client(tmp_path_factory.mktemp("web"), service.builtin()) as c:
        yield c


class Inputs(HTMLParser):
    """id -> attributes of every input/select, label[for] -> text, script/link URLs."""

    def __init__(self) -> None:
        super().__init__()
        self.inputs: dict[str, dict] = {}
        self.labels: dict[str, str] = {}
        self.urls: list[str] = []
        self.summaries: list[str] = []
        self._label: str | None = None
        self._summary = False
        self._text: list[str] = []
        self._template = 0

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "template":
            self._template += 1
        if tag in ("input", "select") and "id" in a and not self._template:
            self.inputs[a["id"]] = a
        if tag == "label" and "for" in a:
            self._label, self._text = a["for"], []
        if tag == "summary":
            self._summary, self._text = True, []
        if tag in ("script", "img", "iframe") and a.get("src"):
            self.urls.append(a["src"])
        if tag == "link" and a.get("href"):
            self.urls.append(a["href"])

    def handle_endtag(self, tag):
        if tag == "template":
            self._template -= 1
        if tag == "label" and self._label is not None:
            self.labels[self._label] = " ".join("".join(self._text).split())
            self._label = None
        if tag == "summary" and self._summary:
            self.summaries.append(" ".join("".join(self._text).split()))
            self._summary = False

    def handle_data(self, data):
        if self._label is not None or self._summary:
            self._text.append(data)


def parse(html: str) -> Inputs:
    p = Inputs()
    p.feed(html)
    return p


def test_page_is_html_outside_the_openapi(client):
    r = client.get("/")
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("text/html")
    assert "default-src 'self'" in r.headers["content-security-policy"]
    assert "/" not in client.get("/openapi.json").json()["paths"]
    assert not any(p.startswith("/static") for p in client.get("/openapi.json").json()["paths"])


def test_every_parameter_field_comes_from_the_model_schema(client):
    models = client.get("/v1/models").json()["models"]
    page = parse(client.get("/").text)
    for m in models:
        adhesion = set(m["adhesion_params"])
        for p in m["parameters"]:
            if p["si_name"] in adhesion:
                continue  # the adhesion block (per case), checked below
            fid = f"p-{m['name']}-{p['name']}"
            a = page.inputs[fid]
            assert a["data-field"] == f"parameters.{p['name']}"
            assert a["data-min"] == num(p["min"]) and a["data-max"] == num(p["max"])
            assert a["data-default"] == num(p["default"]) and a["value"] == num(p["default"])
            assert a["data-unit"] == ("" if p["unit"] == "-" else p["unit"])
            label = page.labels[fid]
            assert p["name"] in label
            words = p["description"].replace("(design variable)", "").split()[:3]
            assert " ".join(words).lower() in label.lower()
            assert f"{fid}-hint" in a["aria-describedby"] and f"{fid}-err" in a["aria-describedby"]
    # the groups in engineering order, headed as engineers name them
    dual = next(m for m in models if m["name"] == "dual_axle_9dof")
    groups = [
        g for g in GROUPS if g != "adhesion" and any(p["group"] == g for p in dual["parameters"])
    ]
    heads = [s for s in page.summaries if any(s.startswith(GROUPS[g]) for g in GROUPS)]
    assert [h.split(" ")[0] for h in heads[: len(groups)]] == [
        GROUPS[g].split(" ")[0] for g in groups
    ]


def test_run_settings_carry_the_request_schema_constraints(client):
    doc = client.get("/openapi.json").json()
    comp = doc["components"]["schemas"]
    page = parse(client.get("/").text)
    goals = comp["OptimizerGoals"]["properties"]
    n = page.inputs["goal-n_samples"]
    assert n["data-min"] == num(goals["n_samples"]["minimum"])
    assert n["data-max"] == num(goals["n_samples"]["maximum"]) and n.get("data-integer") == "1"
    assert page.inputs["goal-amplitude_limit_deg"].get("data-exclusive-min") == "1"
    step = page.inputs["speed-step"]
    assert step["data-min"] == num(comp["SpeedRange"]["properties"]["step"]["minimum"])
    exc = page.inputs["excitations"]
    sweep = comp["DualAxle9dofSweepRequest"]["properties"]["excitations_deg"]
    assert exc["data-max"] == num(sweep["items"]["maximum"]) and exc["data-exclusive-min"] == "1"
    assert exc["data-max-items"] == str(sweep["maxItems"])
    # every input and select has a label
    unlabelled = [
        i
        for i, a in page.inputs.items()
        if a.get("type") not in ("radio", "checkbox") and i not in page.labels
    ]
    assert not unlabelled


def test_assets_are_local(client):
    html = client.get("/").text
    page = parse(html)
    assert page.urls and all(u.startswith("/") or u.startswith("data:") for u in page.urls), (
        page.urls
    )
    for u in page.urls:
        if u.startswith("/static/"):
            r = client.get(u)
            assert r.status_code == 200, u
    own = [p for p in STATIC_DIR.rglob("*") if p.is_file() and "vendor" not in p.parts]
    assert {p.suffix for p in own} >= {".js", ".css"}
    for p in own:
        text = p.read_text()
        assert not re.search(r"https?://", text), f"{p.name} refers to another origin"
    r = client.get("/static/vendor/plotly-basic-4.2.0.min.js")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/javascript")
    assert client.get("/static/form.js").headers["content-type"].startswith("text/javascript")
    assert client.get("/static/shimmy.css").headers["content-type"].startswith("text/css")


@pytest.mark.parametrize(
    "path",
    [
        "/static/../web/routes.py",
        "/static/%2e%2e/web/routes.py",
        "/static/",
        "/static/nothing.js",
        "/static/vendor",
    ],
)
def test_static_serves_only_its_files(client, path):
    assert client.get(path).status_code == 404


def test_job_link_and_model_query(client):
    r = client.get(
        "/", params={"job": "3f2a9c0e1b2d4c5f8a6b7c8d9e0f1a2b", "model": "whole_vehicle_7dof"}
    )
    assert r.status_code == 200
    assert '"job": "3f2a9c0e1b2d4c5f8a6b7c8d9e0f1a2b"' in r.text
    assert '<option value="whole_vehicle_7dof" selected>' in r.text
    plain = client.get("/").text
    for payload in ("<script>alert(1)</script>", "</script><script>alert(1)</script>"):
        for key in ("job", "model"):  # an injected script must not reach the page, raw or not
            bad = client.get("/", params={key: payload})
            assert bad.status_code == 200
            assert "alert(1)" not in bad.text, (key, payload)
            assert bad.text.count("<script") == plain.count("<script"), (key, payload)
            if key == "job":
                assert '"job": null' in bad.text  # not a job id: the link is dropped


def test_units_of_the_run_controls_are_the_schema_units(client):
    comp = client.get("/openapi.json").json()["components"]["schemas"]
    page = parse(client.get("/").text)
    goals = comp["OptimizerGoals"]["properties"]
    for key, prop in goals.items():
        if f"goal-{key}" in page.inputs and prop.get("type") in ("number", "integer"):
            assert page.inputs[f"goal-{key}"]["data-unit"] == prop.get("x-unit", ""), key
    assert page.inputs["goal-margin_required"]["data-unit"] == "1/s"  # no unit in its name
    speed = comp["SpeedRange"]["properties"]["step"]["x-unit"]
    assert page.inputs["speed-step"]["data-unit"] == speed == "km/h"
    exc = comp["DualAxle9dofSweepRequest"]["properties"]["excitations_deg"]["x-unit"]
    assert page.inputs["excitations"]["data-unit"] == exc == "deg"


def test_the_script_gets_routes_and_job_states_from_the_page(client):
    html = client.get("/").text
    m = re.search(r'<script type="application/json" id="shimmy-api">(.*?)</script>', html, re.S)
    api = json.loads(m.group(1))
    doc = client.get("/openapi.json").json()["paths"]
    for kind in ("sweep", "analysis", "recommendation"):
        assert "post" in doc[api["kinds"][kind]], kind
    for route, method in (
        ("status", "get"),
        ("result", "get"),
        ("events", "get"),
        ("cancel", "delete"),
    ):
        assert method in doc[api["jobs"][route]], route
    job = "3f2a9c0e1b2d4c5f8a6b7c8d9e0f1a2b"
    assert client.get(api["jobs"]["status"].replace("{job_id}", job)).status_code == 404
    assert client.get(api["form"]).status_code == 200
    states = doc["/v1/jobs"]["get"]["parameters"][2]["schema"]["anyOf"][0]["enum"]
    assert set(api["terminal_states"]) < set(states) and "running" not in api["terminal_states"]
    # the scripts carry no copies of their own: no API paths, no list of terminal states
    for p in STATIC_DIR.glob("*.js"):
        text = p.read_text()
        assert "/v1/" not in text, p.name
        assert not re.search(r'"done",\s*"failed"', text), p.name
