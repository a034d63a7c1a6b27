"""The calibration tab of the form, server side: rendered when the service offers the kind,
posting to the route the page names, and its script served; the browser run (upload, plots,
"use these values") was checked by hand with headless Chromium (see the report)."""

from __future__ import annotations

import json
import re

import pytest

from app.service.kind_registry import KindRegistry
from app.service.kinds import calibration, sweep
from tests.support import service


@pytest.fixture(scope="module")
def app_client(tmp_path_factory):
    def make(kinds=None):
        return service.client(
            tmp_path_factory.mktemp("web"), kinds if kinds is not None else service.builtin()
        )

    return make


def test_calibration_tab_posts_to_the_route_the_page_names(app_client):
    with app_client() as c:
        page = c.get("/").text
        for el in (
            "cal-file",
            "cal-fit",
            "cal-run",
            "cal-use",
            "cal-plot-data",
            "cal-plot-profile",
        ):
            assert f'id="{el}"' in page
        api = json.loads(re.search(r'id="shimmy-api">(.*?)</script>', page, re.S).group(1))
        assert api["kinds"]["calibration"] == "/v1/calibrations"
        js = c.get("/static/form-calibration.js")
        assert js.status_code == 200 and "API.kinds.calibration" in js.text
        assert "paramInputs()" in js.text  # "use these values" writes the parameter fields
        assert "form-calibration.js" in c.get("/static/form.js").text


def test_no_tab_without_the_kind(app_client):
    with app_client(KindRegistry([sweep.KIND])) as c:
        assert 'id="cal-file"' not in c.get("/").text
    assert calibration.KIND.path == "/v1/calibrations"
