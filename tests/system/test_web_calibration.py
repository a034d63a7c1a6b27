"""The form's calibration tab in headless Chromium against a real `shimmy serve` with API keys:
upload a CSV of measured amplitudes, follow the job (its event stream carries the key), show the
fitted value, its intervals and the two plots, and copy the fitted value into the design form."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.system import test_web_browser as wb
from tests.system.test_web_browser import open_form, pid

pytestmark = pytest.mark.browser
# the browser module's fixtures (a live server, headless Chromium, a recorded page)
server, browser, page = wb.server, wb.browser, wb.page

DATA = Path(__file__).resolve().parents[2] / "examples" / "calibration" / "synthetic_M.csv"


def test_calibration_tab_runs_a_job_with_the_key_and_fills_the_design(page, server, tmp_path):
    # four rows of the shipped synthetic data set (made at M = 60 N·m): a short fit
    lines = DATA.read_text().splitlines()
    header = next(i for i, s in enumerate(lines) if s.startswith("quantity,"))
    csv = tmp_path / "four_rows.csv"
    csv.write_text("\n".join(lines[header : header + 5]) + "\n")
    open_form(page, server)
    page.locator("#calibration").scroll_into_view_if_needed()
    page.set_input_files("#cal-file", str(csv))
    page.fill("#cal-fit", "M")
    page.fill("#cal-bounds", "M=30:90")
    page.fill("#cal-mu", "0.8")
    page.fill("#cal-starts", "1")
    with page.expect_response(lambda r: r.url.endswith("/v1/calibrations")) as resp:
        page.click("#cal-run")
    assert resp.value.status == 202, resp.value.text()
    assert resp.value.request.headers["authorization"] == f"Bearer {wb.SHARED['key']}"
    page.locator("#cal-status:has-text('Calibration done')").wait_for(timeout=300_000)
    table = page.locator("#cal-table").inner_text()
    fitted = float(table.split("\n")[1].split()[1])  # the row "M  <value> N·m ..."
    # the data were made at 60 N·m with 1 % noise: the fit lands near it, not at the start
    assert abs(fitted - 60.0) < 3.0, table
    assert "profile 95 %" in table and "N·m" in table
    for div in ("#cal-plot-data", "#cal-plot-profile"):
        assert page.evaluate(f"() => document.querySelector('{div}').data.length") > 0
    assert page.rec.foreign() == []
    page.click("#cal-use")
    assert abs(float(page.locator(pid("M")).input_value()) - fitted) < 1e-3 * fitted
