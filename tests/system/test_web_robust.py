"""The form's robust section in headless Chromium against a real `shimmy serve`: client-side
checks that send nothing, the request body of a robust recommendation (then cancelled), a
server 422 shown next to the uncertain-parameter field, and the robust result block (audit
table and the scaled-plane plot) drawn from a result."""

from __future__ import annotations

import httpx
import pytest

from tests.support.polling import wait_state
from tests.system import test_web_browser as wb
from tests.system.test_web_browser import fill, open_form, shot, traces

pytestmark = pytest.mark.browser
# the browser module's fixtures (a live server, headless Chromium, a recorded page)
server, browser, page = wb.server, wb.browser, wb.page


def _robust(page, lo: str, hi: str, uncertain: str = "", audit: str = "64") -> None:
    page.locator("#robust summary").click()
    page.check("#robust-on")
    fill(page, "#robust-mu-lo", lo)
    fill(page, "#robust-mu-hi", hi)
    page.fill("#robust-uncertain", uncertain)
    fill(page, "#robust-audit", audit)


def test_robust_inputs_are_checked_then_sent_as_the_box(page, server):
    open_form(page, server)
    _robust(page, "0.8", "0.4", "M=65:40")
    page.click("#run-recommendation")
    page.wait_for_timeout(300)
    assert "below the highest" in page.locator("#robust-mu-err").inner_text()
    assert "must be below the highest" in page.locator("#robust-uncertain-err").inner_text()
    assert page.rec.posts() == []
    fill(page, "#robust-mu-lo", "0.4")
    fill(page, "#robust-mu-hi", "0.8")
    page.fill("#robust-uncertain", "M=40:65")
    with page.expect_response(lambda r: r.url.endswith("/v1/recommendations")) as resp:
        page.click("#run-recommendation")
    assert resp.value.status == 202, resp.value.text()
    body = resp.value.request.post_data_json
    assert body["mu_range"] == [0.4, 0.8] and body["uncertain"] == {"M": [40, 65]}
    assert body["mu_cases"] is None and body["audit_samples"] == 64
    job = resp.value.json()["id"]
    page.click("#cancel")
    page.locator("#errors:has-text('cancelled')").wait_for(timeout=120_000)
    with httpx.Client(base_url=server.url, headers=wb.auth(), timeout=30) as c:
        wait_state(c, job, ("cancelled",), timeout=60)


def test_server_rejection_of_an_uncertain_parameter_is_shown_next_to_it(page, server):
    open_form(page, server)
    _robust(page, "0.4", "0.8", "Mx=40:65")
    with page.expect_response(lambda r: r.url.endswith("/v1/recommendations")) as resp:
        page.click("#run-recommendation")
    assert resp.value.status == 422
    page.locator("#robust-uncertain-err:has-text('unknown parameter')").wait_for()


ROBUST = {
    "model": "dual_axle_9dof",
    "mu": [0.6] * 4,
    "speeds_kmh": [5.0, 100.0],
    "design_variables": ["caster_deg"],
    "nominal": {"caster_deg": 2.5},
    "recommended": {"caster_deg": 0.75},
    "status": "ok",
    "message": "robust",
    "hopf_margin": {"achieved": -1.0, "required": 0.05, "met": False},
    "before": None,
    "after": None,
    "robust": {
        "box": {
            "mu": {"lo": 0.4, "hi": 0.8, "unit": "-"},
            "M": {"lo": 40.0, "hi": 65.0, "unit": "N·m"},
        },
        "required_distance": 2**0.5,
        "distance": 1.42,
        "met": True,
        "closest_critical": {
            "kind": "tip",
            "parameters": {"mu": 0.82, "M": 41.2},
            "scaled": {"mu": 1.09, "M": -0.90},
            "speed_kmh": 33.8,
        },
        "normal": {"scaled": {"mu": 0.77, "M": -0.64}},
        "manifold": {
            "kind": "tip",
            "scaled": [[1.5, 0.5], [1.09, -0.9], [0.9, -2.0]],
            "speed_kmh": [30, 33.8, 36],
        },
        "audit": {
            "design": {"caster_deg": 0.75},
            "samples": 2048,
            "corner_points": 80,
            "shimmy": 0,
            "coexistence": 0,
            "worst_amplitude_deg": 0.0,
            "flagged_scaled": [],
        },
        "nominal_audit": {
            "design": {"caster_deg": 0.86},
            "samples": 2048,
            "corner_points": 80,
            "shimmy": 57,
            "coexistence": 57,
            "worst_amplitude_deg": 7.7,
            "flagged_scaled": [[0.9, -0.9, 25.0, True, True]],
            "per_mu": {"mu": [0.8, 0.8, 0.8, 0.8]},
        },
    },
}


def test_robust_result_block_shows_the_audits_and_the_scaled_plane(page, server):
    open_form(page, server)
    page.evaluate(
        """async (rec) => { const m = await import('/static/form-results.js');
        m.show('recommendation', {result: {recommendations: [rec]}, request: {model: rec.model}}); }""",
        ROBUST,
    )
    page.wait_for_selector("#robust-result:not([hidden]) #robust-audit")
    cells = page.locator("#robust-audit tbody tr").all_inner_texts()
    assert any(c.startswith("Shimmy") and "0" in c and "57" in c for c in cells), cells
    names = {t["name"] for t in traces(page, "plot-robust")}
    assert {"uncertain box", "critical manifold (tip)", "closest critical point"} <= names
    assert any(n.startswith("nominal per-μ design") for n in names)
    shot(page, "robust-result.png", "#robust-result")
