"""The vehicle card's tyre upload: the control, its route and the script that calls it."""

from __future__ import annotations

import json
import re

from tests.web.test_web import client, parse  # noqa: F401  (the module's page fixture)


def test_vehicle_card_has_a_tir_upload_wired_to_the_reduction_route(client):  # noqa: F811
    html = client.get("/").text
    page = parse(html)
    a = page.inputs["tyre-file"]
    assert a["type"] == "file" and ".tir" in a["accept"] and "data-field" not in a
    assert "tyre-file-hint" in a["aria-describedby"] and "tyre-file-err" in a["aria-describedby"]
    assert "Tyre property file" in page.labels["tyre-file"]
    m = re.search(r'<script type="application/json" id="shimmy-api">(.*?)</script>', html, re.S)
    api = json.loads(m.group(1))
    assert api["tyre"] == "/v1/tyres/reduction"
    assert "/v1/tyres/reduction" in client.get("/openapi.json").json()["paths"]
    js = client.get("/static/form-tyre.js").text
    assert "API.tyre" in js and "tyre: state.tyre" in js
    assert "tyreField()" in client.get("/static/form-request.js").text
