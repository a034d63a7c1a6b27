"""The form's tyre upload in a real browser: the reduced values and the curve appear, a run
carries the file, a bad file shows its message next to the control."""

from __future__ import annotations

from pathlib import Path

from tests.system.test_web_browser import browser, fill, open_form, page, server  # noqa: F401

PAC = Path(__file__).resolve().parents[2] / "examples" / "tyres" / "pac2002_185_80R14.tir"


def test_tir_upload_shows_the_reduction_and_goes_with_the_run(page, server, tmp_path):  # noqa: F811
    open_form(page, server)
    with page.expect_response(lambda r: r.url.endswith("/v1/tyres/reduction")) as resp:
        page.set_input_files("#tyre-file", str(PAC))
    assert resp.value.status == 200
    page.wait_for_selector("#tyre-view:not([hidden])")
    assert "PAC2002" in page.locator("#tyre-summary").inner_text()
    values = page.locator("#tyre-values").inner_text()
    assert "46479.2" in values and "0.0594759" in values  # Kyα (N/rad) and Dt0 (m) at 4214 N
    n = page.evaluate("() => document.getElementById('tyre-plot').data.length")
    assert n == 2
    fill(page, "#speed-lo", "60")
    fill(page, "#speed-hi", "60")
    fill(page, "#excitations", "10")
    with page.expect_response(lambda r: r.url.endswith("/v1/sweeps")) as run:
        page.click("#run-sweep")
    body = run.value.request.post_data_json
    assert body["tyre"]["name"] == PAC.name and body["tyre"]["text"].startswith("$ Source")
    bad = tmp_path / "bad.tir"
    bad.write_text("[MODEL]\nFITTYP = 5\n")
    with page.expect_response(lambda r: r.url.endswith("/v1/tyres/reduction")) as resp:
        page.set_input_files("#tyre-file", str(bad))
    assert resp.value.status == 422
    page.locator("#tyre-file-err:has-text('supported: 61')").wait_for()
    assert page.locator("#tyre-view").is_hidden()
    page.click("#tyre-clear")
    assert page.locator("#tyre-file-err").inner_text() == ""
