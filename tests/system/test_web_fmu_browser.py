"""The form's "Download FMU" in a real browser: beside the report links of a stability report,
it queues an FMU export of the form's parameter set, follows the job and saves the FMU, whose
parameters are the form's values and whose kind is the one chosen."""

from __future__ import annotations

import io
import xml.etree.ElementTree as ET
import zipfile

import pytest

from dynamics.fmu import find_compiler
from dynamics.fmu.errors import CompilerNotFoundError
from tests.system.test_web_browser import (  # noqa: F401
    MODEL,
    browser,
    fill,
    open_form,
    page,
    pid,
    server,
    shot,
)


def _compiler() -> bool:
    try:
        find_compiler()
    except CompilerNotFoundError:
        return False
    return True


pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not _compiler(), reason="no C compiler (gcc) for the FMU's binary"),
]


def _starts(data: bytes) -> tuple[ET.Element, dict[str, float]]:
    zf = zipfile.ZipFile(io.BytesIO(data))
    root = ET.fromstring(zf.read("modelDescription.xml"))
    starts = {}
    for sv in root.iter("ScalarVariable"):
        real = sv.find("Real")
        if real is not None and real.get("start") is not None:
            starts[sv.get("name")] = float(real.get("start"))
    return root, starts


def test_download_fmu_beside_the_report_exports_the_forms_parameters(page, server, tmp_path):  # noqa: F811
    open_form(page, server)
    fill(page, pid("caster_deg"), "3")
    fill(page, "#speed-lo", "30")
    fill(page, "#speed-hi", "70")
    fill(page, "#speed-step", "10")
    with page.expect_response(lambda r: r.url.endswith("/v1/analyses"), timeout=120_000) as resp:
        page.click("#run-analysis")
    assert resp.value.status == 200, resp.value.text()
    page.wait_for_selector("#plot-analysis[data-traces]")
    button = page.locator("button[data-fmu='analysis']")
    button.wait_for(state="visible")
    page.select_option("select[data-fmu-kind='analysis']", "me")
    with page.expect_request(lambda r: r.url.endswith("/v1/exports/fmu")) as req:
        with page.expect_download(timeout=300_000) as dl:
            button.click()
    body = req.value.post_data_json
    assert body["model"] == MODEL and body["kind"] == "me"
    assert body["parameters"]["caster_deg"] == 3.0
    path = tmp_path / dl.value.suggested_filename
    dl.value.save_as(path)
    assert path.name == f"{MODEL}-me.fmu"
    root, starts = _starts(path.read_bytes())
    assert root.find("ModelExchange") is not None and root.find("CoSimulation") is None
    assert starts["caster_deg"] == 3.0  # the form's value went into the FMU
    page.locator("[data-fmu-status='analysis']:has-text('FMU downloaded')").wait_for()
    shot(page, "analysis-fmu.png", "#result-analysis .downloads")
