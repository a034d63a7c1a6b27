"""The web form in headless Debian Chromium (Playwright for Python, its bundled driver; no
browser download) against a real `shimmy serve` on a loopback port with a temporary data dir.

Covers: the form built from GET /v1/models, client-side validation that sends nothing, a server
422 shown next to its field, a sweep plot with one trace per wheel and excitation, the stability
report plot, a real recommendation job (smallest budget the schema allows, μ = 0.6) followed over
server-sent events to 100 %, its table with both margins, the margin-first design, the friction
warning and coexistence intervals, downloads (the design-review PDF too), the shareable job link,
cancel, the narrow layout reaching Run, /docs and /redoc with the network blocked, a page without
independently scrolling columns. Screenshots go to test-output/screenshots/.

Authentication is on: the server has users, and every page logs in by typing the engineer's API
key into the form's key field (kept in the tab's sessionStorage, sent as a Bearer header, the
event stream included). ``test_login_with_a_key`` covers the key field itself: 401 without or
with a wrong key, the key kept across a reload, forgotten on request, and another user's job
link answering "not found".
"""

from __future__ import annotations

import csv
import io
import json
import os
import time
from pathlib import Path

import httpx
import pytest
from playwright import sync_api

from tests.support.polling import poll
from tests.support.server import LiveServer

pytestmark = pytest.mark.browser

#: Debian's Chromium (scripts/setup installs it); SHIMMY_CHROMIUM names another executable.
CHROMIUM = Path(os.environ.get("SHIMMY_CHROMIUM", "/usr/bin/chromium"))
ARGS = [
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
SHOTS = Path(__file__).resolve().parents[2] / "test-output" / "screenshots"
MODEL = "dual_axle_9dof"
DESKTOP = {"width": 1280, "height": 800}

if not CHROMIUM.exists():
    pytest.skip(f"needs {CHROMIUM} (apt-get install chromium)", allow_module_level=True)

SHARED: dict[str, str] = {}


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    srv = LiveServer(tmp_path_factory.mktemp("web-e2e"))
    SHARED["key"] = srv.add_user("engineer")
    SHARED["other"] = srv.add_user("someone-else")
    with srv:
        yield srv


def auth(key: str | None = None) -> dict[str, str]:
    """Headers of the test's own requests: the engineer's key."""
    return {"Authorization": f"Bearer {key or SHARED['key']}"}


@pytest.fixture(scope="module")
def catalogue(server):
    return httpx.get(server.url + "/v1/models", timeout=30).json()


@pytest.fixture(scope="module")
def browser():
    SHOTS.mkdir(parents=True, exist_ok=True)
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        yield b
        b.close()


class Recorder:
    """Requests the page sends and console problems (errors, CSP violations)."""

    def __init__(self, page, origin: str) -> None:
        self.requests: list = []
        self.problems: list[str] = []
        self.origin = origin
        page.on("request", self.requests.append)
        page.on("console", self._console)
        page.on("pageerror", lambda e: self.problems.append(f"pageerror: {e}"))

    def _console(self, msg) -> None:
        # HTTP errors the page handles (422 shown next to fields) are logged by Chromium too
        if msg.type == "error" and "the server responded with a status of 4" not in msg.text:
            self.problems.append(msg.text)

    def posts(self) -> list:
        return [r for r in self.requests if r.method == "POST"]

    def foreign(self) -> list[str]:
        return [
            r.url
            for r in self.requests
            if not (r.url.startswith(self.origin) or r.url.startswith(("data:", "blob:")))
        ]


@pytest.fixture
def page(browser, server):
    ctx = browser.new_context(viewport=DESKTOP, accept_downloads=True)
    pg = ctx.new_page()
    pg.set_default_timeout(30_000)
    rec = Recorder(pg, server.url)
    pg.rec = rec
    yield pg
    ctx.close()
    assert not rec.foreign(), f"requests to other origins: {rec.foreign()}"
    assert not rec.problems, f"console errors: {rec.problems}"


def login(page, key: str | None = None) -> None:
    """Type the API key into the form's key field, as a user would."""
    page.fill("#api-key", key or SHARED["key"])
    page.click("#api-key-use")
    page.locator("#api-key-state:has-text('in use for this tab')").wait_for()


def open_form(page, server, query: str = "", key: str | None = None) -> None:
    page.goto(server.url + "/" + query)
    page.wait_for_selector("html[data-ready='1']")
    login(page, key)


def fill(page, selector: str, value: str) -> None:
    """Type a value as a user would: open the field's section first if it is collapsed."""
    summary = page.locator(f"details:not([open]):has({selector}) > summary")
    if summary.count():
        summary.first.click()
    page.fill(selector, value)
    page.locator(selector).dispatch_event("change")


def pid(name: str) -> str:
    return f"#p-{MODEL}-{name}"


def traces(page, div: str) -> list[dict]:
    return page.evaluate(
        "(id) => document.getElementById(id).data.map(t => ({name: t.name, type: t.type, "
        "mode: t.mode || null, dash: (t.line && t.line.dash) || null, yaxis: t.yaxis || 'y', "
        "n: (t.x || []).length}))",
        div,
    )


#: The page's own placement of an element for a screenshot: the lowest bottom edge of the
#: sticky or fixed boxes above it that overlap it sideways (the Run card sticks to the top of
#: the results column) and the element's height, in CSS px.
_PLACE = """e => {
  const r = e.getBoundingClientRect();
  let cover = 0;
  for (const o of document.querySelectorAll("body *")) {
    const pos = getComputedStyle(o).position;
    if ((pos !== "sticky" && pos !== "fixed") || e.contains(o) || o.contains(e)) continue;
    const q = o.getBoundingClientRect();
    if (q.height && q.top < innerHeight / 2 && q.right > r.left && q.left < r.right)
      cover = Math.max(cover, q.bottom);
  }
  return {cover, height: r.height};
}"""


def shot(page, name: str, selector: str | None = None, full: bool = False) -> None:
    """Save a screenshot (evidence for the review, not an assertion): the page, or one element
    placed just below the sticky boxes that would cover it, the window grown first if the
    element does not fit. The page scrolls itself and the shot is a clip of the window:
    Playwright's element screenshot and scroll_into_view_if_needed wait for two equal
    animation frames, which a loaded CI machine once did not deliver within 30 s."""
    path = SHOTS / name
    if selector is None:
        page.screenshot(path=str(path), full_page=full)
        return
    loc = page.locator(selector).first
    loc.wait_for(state="visible")
    vp = page.viewport_size
    loc.evaluate("e => e.scrollIntoView({block: 'start'})")
    place = loc.evaluate(_PLACE)
    top = place["cover"] + 12
    need = int(top + place["height"] + 12)
    grown = need > vp["height"]
    if grown:
        page.set_viewport_size({"width": vp["width"], "height": need})
        page.wait_for_timeout(300)
    loc.evaluate(f"e => window.scrollBy(0, e.getBoundingClientRect().top - {top})")
    page.wait_for_timeout(100)
    box = loc.evaluate(
        "e => { const r = e.getBoundingClientRect(); return {x: Math.max(0, r.left), "
        "y: Math.max(0, r.top), width: Math.max(1, r.width), height: Math.max(1, r.height)}; }"
    )
    page.screenshot(path=str(path), clip=box)
    if grown:
        page.set_viewport_size(vp)


def test_form_is_generated_from_the_model_schema(page, server, catalogue):
    open_form(page, server)
    dual = next(m for m in catalogue["models"] if m["name"] == MODEL)
    adhesion = set(dual["adhesion_params"])
    for p in dual["parameters"]:
        if p["si_name"] in adhesion:
            continue
        el = page.locator(pid(p["name"]))
        assert float(el.get_attribute("data-min")) == p["min"]
        assert float(el.get_attribute("data-max")) == p["max"]
        assert float(el.input_value()) == p["default"]
        assert el.evaluate("e => e.labels.length") == 1
    # the groups are collapsed sections in engineering order; open two to show their fields
    groups = page.locator(f'.params[data-model="{MODEL}"] details.group summary .group-name')
    assert groups.all_inner_texts()[:3] == ["Masses and inertias", "Stiffnesses", "Damping"]
    page.locator(f'.params[data-model="{MODEL}"] details[data-group="geometry"] summary').click()
    caster = page.locator(pid("caster_deg"))
    assert caster.is_visible()
    hint = page.locator(pid("caster_deg") + "-hint").inner_text()
    assert "default 2.5 deg" in hint.lower() and "[0, 10] deg" in hint
    # adhesion: one μ, per axle (2 inputs) or per wheel (4 inputs), labelled
    page.locator(f'input[name="mu-mode-{MODEL}"][value="axle"]').check()
    axle_inputs = page.locator(f'.cases[data-model="{MODEL}"] .case-mode[data-mode="axle"] input')
    assert axle_inputs.count() == len(dual["axles"])
    assert all(i.is_visible() for i in axle_inputs.all())
    fill(page, f"#{axle_inputs.nth(1).get_attribute('id')}", "0.5")
    page.click(f'.add-case[data-model="{MODEL}"]')  # a second case, focused, per axle too
    build = "(kind) => ShimmyForm.buildRequest(kind)"
    assert page.evaluate(build, "recommendation")["mu_cases"] == [[0.8, 0.8, 0.5, 0.5], [0.8] * 4]
    assert page.evaluate(build, "sweep")["mu"] == [0.8, 0.8, 0.5, 0.5]  # per wheel for sweeps
    page.locator(f'.cases[data-model="{MODEL}"] .case').nth(1).locator(".remove-case").click()
    page.locator(f'input[name="mu-mode-{MODEL}"][value="uniform"]').check()
    assert page.evaluate(build, "recommendation")["mu_cases"] == [0.8]
    # every visible control is labelled
    unlabelled = page.evaluate("""() => [...document.querySelectorAll('input, select, button')]
        .filter(e => e.offsetParent !== null)
        .filter(e => !(e.labels && e.labels.length) && !e.textContent.trim() && !e.getAttribute('aria-label'))
        .map(e => e.id || e.name)""")
    assert unlabelled == []
    # keyboard: focus is visible, the model switches with the keyboard
    page.locator("#model").focus()
    page.keyboard.press("Tab")
    outline = page.evaluate("() => getComputedStyle(document.activeElement).outlineStyle")
    assert outline not in ("none", ""), outline
    page.locator("#model").focus()
    page.keyboard.press("ArrowDown")
    other = next(m for m in catalogue["models"] if m["name"] != MODEL)
    page.wait_for_selector(f'.params[data-model="{other["name"]}"]:not([hidden])')
    assert not page.locator(pid("caster_deg")).is_visible()
    modes = page.locator(f'input[name="mu-mode-{other["name"]}"]')
    per_axle = len(other["adhesion_params"]) == len(other["wheels"]) and 1 < len(other["axles"])
    assert modes.count() == (3 if per_axle else 2)
    req = page.evaluate(build, "sweep")
    assert req["model"] == other["name"] and req["parameters"] == {}
    assert req["mu"] == next(
        p["default"] for p in other["parameters"] if p["si_name"] == other["adhesion_params"][0]
    )
    page.locator("#model").select_option(MODEL)
    page.locator(f'.params[data-model="{MODEL}"] details[data-group="stiffness"] summary').click()
    page.evaluate("() => document.getElementById('sec-params').scrollIntoView({block: 'start'})")
    # one page that scrolls as a whole (it prints and screenshots whole); Run stays in view
    assert page.evaluate("() => document.documentElement.scrollHeight > window.innerHeight")
    run = page.locator("#run").bounding_box()
    assert 0 <= run["y"] < 800, run
    shot(page, "form.png")


def test_bad_value_shows_its_message_and_sends_nothing(page, server):
    open_form(page, server)
    fill(page, pid("caster_deg"), "45")
    fill(page, "#excitations", "2, 0")
    page.click("#run-sweep")
    err = page.locator(pid("caster_deg") + "-err")
    assert "45 deg is above the maximum 10 deg" in err.inner_text()
    assert page.locator(pid("caster_deg")).get_attribute("aria-invalid") == "true"
    # the message sits next to the field (same field box) and the field's group opened
    same_box = page.evaluate(f"""() => document.querySelector('{pid("caster_deg")}').closest('.field')
        .contains(document.querySelector('{pid("caster_deg")}-err'))""")
    assert same_box
    assert page.locator('details[data-group="geometry"]').first.get_attribute("open") is not None
    assert "not above the minimum 0 deg" in page.locator("#excitations-err").inner_text()
    summary = page.locator("#errors")
    assert "nothing was sent" in summary.inner_text() and summary.get_attribute("role") == "alert"
    assert page.evaluate("() => document.activeElement.id") == pid("caster_deg")[1:]
    page.locator(pid("caster_deg")).scroll_into_view_if_needed()
    shot(page, "validation-error.png")
    page.click("#run-analysis")
    page.click("#run-recommendation")
    page.wait_for_timeout(300)
    assert page.rec.posts() == [], [r.url for r in page.rec.posts()]
    # fixing the value clears the message while typing
    page.fill(pid("caster_deg"), "3")
    assert page.locator(pid("caster_deg") + "-err").inner_text() == ""
    assert page.locator(pid("caster_deg")).get_attribute("aria-invalid") == "false"


def test_server_rejections_are_shown_next_to_the_field(page, server):
    open_form(page, server)
    fill(page, "#speed-lo", "50")
    fill(page, "#speed-hi", "50")
    with page.expect_response(lambda r: r.url.endswith("/v1/analyses")) as resp:
        page.click("#run-analysis")
    assert resp.value.status == 422
    msg = page.locator("#speeds-err")
    msg.wait_for()
    assert "Server:" in msg.inner_text() and "2 to 2000 speeds" in msg.inner_text()
    # a semantic check of the recommendation (caster box below the minimum caster)
    fill(page, "#speed-lo", "30")
    fill(page, "#speed-hi", "80")
    fill(page, f"#b-{MODEL}-caster_deg-lo", "0.1")
    fill(page, f"#b-{MODEL}-caster_deg-hi", "0.5")
    with page.expect_response(lambda r: r.url.endswith("/v1/recommendations")) as resp:
        page.click("#run-recommendation")
    assert resp.value.status == 422
    box = page.locator(f"#bound-{MODEL}-caster_deg-err")
    box.wait_for()
    assert "minimum caster 0.75 deg" in box.inner_text()
    page.route(
        "**/v1/sweeps",
        lambda route: route.fulfill(
            status=422,
            content_type="application/json",
            body=json.dumps(
                {
                    "detail": [
                        {
                            "loc": ["body", "parameters", "k_t1"],
                            "field": "parameters.k_t1",
                            "msg": "rod too soft",
                            "type": "parameter",
                        }
                    ]
                }
            ),
        ),
    )
    page.click("#run-sweep")
    page.locator(pid("k_t1") + "-err").wait_for()
    assert page.locator(pid("k_t1") + "-err").inner_text() == "Server: rod too soft"


def test_sweep_plot_has_a_trace_per_wheel_and_excitation(page, server, catalogue):
    open_form(page, server)
    fill(page, "#speed-lo", "20")
    fill(page, "#speed-hi", "80")
    fill(page, "#speed-step", "5")
    fill(page, "#excitations", "2, 10")
    fill(page, pid("k_t1"), "600000")
    t0 = time.monotonic()
    with page.expect_response(lambda r: r.url.endswith("/v1/sweeps")) as resp:
        page.click("#run-sweep")
    assert resp.value.status == 200
    body = resp.value.request.post_data_json
    assert body["parameters"] == {"k_t1": 600000} and body["mu"] == 0.8
    assert body["speeds_kmh"] == {"lo": 20, "hi": 80, "step": 5}
    result = resp.value.json()
    page.wait_for_selector("#plot-sweep[data-traces]")
    dual = next(m for m in catalogue["models"] if m["name"] == MODEL)
    tr = traces(page, "plot-sweep")
    assert len(tr) == len(dual["wheels"]) * len(body["excitations_deg"]) == 8
    assert all(t["n"] == 13 for t in tr)
    assert {t["yaxis"] for t in tr} == {"y", "y2"}  # one row per axle
    shapes = page.evaluate("() => document.getElementById('plot-sweep').layout.shapes.length")
    assert shapes == sum(len(v) for v in result["protocol_coexistence_kmh"].values())
    assert page.locator("#progress").get_attribute("value") == "100"
    print(f"sweep: {time.monotonic() - t0:.1f} s")
    with page.expect_download() as dl:
        page.click('[data-download="sweep"][data-format="csv"]')
    rows = list(csv.reader(io.StringIO(Path(dl.value.path()).read_text())))
    assert rows[0][:3] == ["speed_kmh", "excitation_deg", "theta1_deg"] and len(rows) == 1 + 13 * 2
    with page.expect_download() as dl:
        page.click('[data-download="sweep"][data-format="json"]')
    assert json.loads(Path(dl.value.path()).read_text())["result"] == result
    shot(page, "sweep-plot.png", "#result-sweep")


def test_stability_report_plot(page, server):
    open_form(page, server)
    fill(page, "#speed-lo", "5")
    fill(page, "#speed-hi", "100")
    fill(page, "#speed-step", "2.5")
    t0 = time.monotonic()
    with page.expect_response(lambda r: r.url.endswith("/v1/analyses"), timeout=120_000) as resp:
        page.click("#run-analysis")
    assert resp.value.status == 200, resp.value.text()
    rep = resp.value.json()
    page.wait_for_selector("#plot-analysis[data-traces]")
    print(f"analysis: {time.monotonic() - t0:.1f} s")
    tr = traces(page, "plot-analysis")
    cycles = [t for t in tr if t["name"].endswith("limit cycles")]
    n_axles = 2
    assert len(cycles) == len(rep["cycle_branches"]) * n_axles
    for t, b in zip(cycles, rep["cycle_branches"] * n_axles):
        assert t["dash"] == ("solid" if b["stable"] else "dash")
    assert any(not b["stable"] for b in rep["cycle_branches"]) and rep["folds_kmh"]
    folds = [t for t in tr if t["name"].startswith("fold")]
    assert len(folds) == n_axles and all(t["n"] == len(rep["folds_kmh"]) for t in folds)
    assert any(t["name"].startswith("Hopf") for t in tr)
    trig = [t for t in tr if t["name"].startswith("trigger threshold")]
    assert len(trig) == n_axles and all(t["n"] == len(rep["trigger_threshold_deg"]) for t in trig)
    shot(page, "analysis-plot.png", "#result-analysis")


def test_recommendation_job_progress_table_and_link(page, server, catalogue):
    doc = httpx.get(server.url + "/openapi.json", timeout=30).json()
    smallest = int(
        doc["components"]["schemas"]["OptimizerGoals"]["properties"]["n_samples"]["minimum"]
    )
    open_form(page, server)
    assert page.locator("#goal-n_samples").get_attribute("data-min") == str(smallest)
    page.locator("#goals summary").click()
    fill(page, "#goal-n_samples", str(smallest))
    fill(page, f"#mu-{MODEL}-0-all", "0.6")  # μ = 0.6: coexistence and no reachable margin
    fill(page, "#speed-lo", "10")
    fill(page, "#speed-hi", "60")
    t0 = time.monotonic()
    with page.expect_response(lambda r: r.url.endswith("/v1/recommendations")) as resp:
        page.click("#run-recommendation")
    assert resp.value.status == 202, resp.value.text()
    job = resp.value.json()["id"]
    body = resp.value.request.post_data_json
    assert body["mu_cases"] == [0.6] and body["options"]["n_samples"] == smallest
    assert body["speeds_kmh"] == {"lo": 10, "hi": 60} and body["bounds"] is None
    assert page.locator("#cancel").is_enabled()
    seen = []

    def progress_until_values() -> int:
        seen.append(int(page.locator("#progress").get_attribute("value")))
        return page.locator("#rec-values").count()

    poll(progress_until_values, timeout=240, interval=0.5, what="the recommended values")
    print(f"recommendation: {time.monotonic() - t0:.1f} s, progress seen {sorted(set(seen))}")
    page.wait_for_selector("#rec-values")
    assert page.locator("#progress").get_attribute("value") == "100"
    assert page.locator("#progress-text").inner_text() == "100 %"
    assert seen == sorted(seen) and any(0 < v < 100 for v in seen), seen
    assert page.locator("#status").get_attribute("aria-live") == "polite"
    assert "done" in page.locator("#status").inner_text()
    assert any(r.url.endswith(f"/v1/jobs/{job}/events") for r in page.rec.requests)
    result = httpx.get(f"{server.url}/v1/jobs/{job}/result", headers=auth(), timeout=30).json()
    (rec,) = result["result"]["recommendations"]
    rows = page.locator("#rec-values tbody tr")
    assert rows.count() == 1
    for var in rec["design_variables"]:
        cell = rows.first.locator(f'td[data-var="{var}"] strong').inner_text()
        assert float(cell) == pytest.approx(rec["recommended"][var], rel=1e-3)
    margin = rows.first.locator('td[data-col="hopf-margin"] strong').inner_text()
    assert float(margin) == pytest.approx(rec["hopf_margin"]["achieved"], rel=1e-2)
    # both margins, defined where they are shown
    nominal = rows.first.locator('[data-role="margin-nominal"]').inner_text()
    assert float(nominal.split()[-1]) == pytest.approx(rec["hopf_margin"]["nominal"], rel=1e-2)
    definition = page.locator('[data-role="margin-definition"]').inner_text()
    assert "−max Re λ" in definition and "friction excluded" in definition
    # the margin-first alternative the message mentions
    assert rec["margin_first"] is not None, rec["status"]
    mf = page.locator('[data-role="margin-first"]').inner_text()
    assert all(var in mf for var in rec["margin_first"]["design"]) and "Hopf margin" in mf
    assert f"{rec['margin_first']['achieved']:.3g}"[:4] in mf
    # the plain warning: the design relies on kingpin friction (straight running unstable
    # with friction excluded inside the operating range)
    assert rec["after"]["margin"]["unstable_kmh"], rec["after"]["margin"]
    warning = page.locator('[data-role="warning"]').first.inner_text()
    assert "relies on kingpin friction between" in warning and "km/h" in warning
    # coexistence as intervals in km/h (nominal: the band of two attractors), not as a width
    coex = rows.first.locator('td[data-col="coexistence"]').inner_text()
    (lo, hi) = rec["before"]["protocol_coexistence_kmh"]["axle1"][0]
    assert f"{lo:.3g}–{hi:.3g} km/h" in coex, coex
    # the design-review report downloads (PDF)
    with page.expect_download() as dl:
        page.click("#report-pdf")
    assert Path(dl.value.path()).read_bytes()[:5] == b"%PDF-"
    assert dl.value.suggested_filename == f"shimmy-recommendation-{job}.pdf"
    asked = [r for r in page.rec.requests if "/report" in r.url]  # fetched with the key
    assert asked and asked[-1].headers["authorization"] == f"Bearer {SHARED['key']}"
    traces_rec = traces(page, "plot-recommendation")
    assert {t["name"] for t in traces_rec} >= {
        "coexistence, before",
        "coexistence, after",
        "max swing, before",
        "max swing, after",
    }
    link = page.locator("#share-link")
    assert link.get_attribute("href") == f"/?job={job}"
    assert page.evaluate("() => location.search") == f"?job={job}"
    with page.expect_download() as dl:
        page.click('[data-download="recommendation"][data-format="csv"]')
    table = list(csv.DictReader(io.StringIO(Path(dl.value.path()).read_text())))
    assert len(table) == 1 and table[0]["status"] == rec["status"]
    # before/after overlay of amplitude vs speed: two sweeps (nominal, recommended) at this μ
    page.click("#compare-run")
    page.wait_for_selector("#plot-compare[data-traces]", timeout=120_000)
    cmp = traces(page, "plot-compare")
    assert len(cmp) == 2 * 2 * len(
        rec["before"]["sweep"]["excitations_deg"]
    )  # axles × designs × A₀
    assert {t["name"].split(",")[0] for t in cmp} == {"before", "after"}
    shot(page, "recommendation-table.png", "#result-recommendation")
    SHARED["job"] = job
    # the shareable link loads the finished job: result and the form it came from (a new tab
    # has no key yet: the job loads once it is entered)
    other = page.context.new_page()
    other.goto(f"{server.url}/?job={job}")
    other.locator("#errors:has-text('Not authorised')").wait_for()
    login(other)
    other.wait_for_selector("#rec-values")
    assert other.locator("#rec-values tbody tr").count() == 1
    assert other.locator("#goal-n_samples").input_value() == str(smallest)
    assert other.locator("#speed-lo").input_value() == "10"
    other.close()


def test_narrow_window(browser, server):
    ctx = browser.new_context(viewport={"width": 390, "height": 844}, device_scale_factor=1)
    pg = ctx.new_page()
    rec = Recorder(pg, server.url)
    query = f"?job={SHARED['job']}" if "job" in SHARED else ""
    open_form(pg, server, query)
    if query:
        pg.wait_for_selector("#rec-values")
    overflow = pg.evaluate("() => document.documentElement.scrollWidth - window.innerWidth")
    assert overflow <= 0, f"page is {overflow}px wider than the window"
    for sel in ("#run-sweep", "#run-analysis", "#run-recommendation", "#cancel"):
        box = pg.locator(sel).bounding_box()
        assert box["x"] >= 0 and box["x"] + box["width"] <= 390, sel
    # Run is reachable without scrolling past the whole form: the buttons ride along at the
    # bottom of the window, on top of the form, whatever the scroll position
    form_end = pg.evaluate(
        "() => document.getElementById('design-form').getBoundingClientRect().bottom"
    )
    for y in (0, int(form_end / 2), int(form_end) - 844):
        pg.evaluate(f"window.scrollTo(0, {y})")
        for kind in ("sweep", "analysis", "recommendation"):
            box = pg.locator(f"#quick-run-{kind}").bounding_box()
            assert box and 0 <= box["y"] and box["y"] + box["height"] <= 844, (y, kind, box)
            cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
            hit = pg.evaluate(f"document.elementFromPoint({cx}, {cy}).id")
            assert hit == f"quick-run-{kind}", (y, kind, hit)
    pg.evaluate("window.scrollTo(0, 0)")
    pg.locator("#run").scroll_into_view_if_needed()
    shot(pg, "narrow.png")
    if query:  # the table becomes one block per case: nothing to scroll sideways
        wrap = pg.evaluate(
            "() => { const w = document.getElementById('rec-table'); "
            "return w.scrollWidth - w.clientWidth; }"
        )
        assert wrap <= 0
        shot(pg, "narrow-recommendation.png", "#result-recommendation")
    shot(pg, "narrow-full.png", full=True)
    ctx.close()
    assert not rec.problems and not rec.foreign()


def test_cancel_a_running_job(page, server):
    open_form(page, server)
    page.check("#as-job")
    fill(page, "#speed-lo", "5")
    fill(page, "#speed-hi", "100")
    fill(page, "#speed-step", "0.5")
    with page.expect_response(lambda r: r.url.endswith("/v1/sweeps")) as resp:
        page.click("#run-sweep")
    assert resp.value.status == 202
    job = resp.value.json()["id"]
    poll(
        lambda: page.locator("#status").inner_text(),
        lambda status: "running" in status,
        interval=0.2,
        what="the sweep to run",
    )
    page.click("#cancel")
    page.locator("#errors:has-text('cancelled')").wait_for(timeout=60_000)
    state = httpx.get(f"{server.url}/v1/jobs/{job}", headers=auth(), timeout=30).json()["state"]
    assert state == "cancelled"
    assert page.locator("#run-sweep").is_enabled() and not page.locator("#cancel").is_enabled()
    assert not page.locator("#result-sweep").is_visible()


def test_docs_render_offline(browser, server):
    """/docs (Swagger UI) and /redoc render the operations with every other origin blocked."""
    ctx = browser.new_context(viewport=DESKTOP)
    blocked: list[str] = []

    def only_local(route):
        if route.request.url.startswith(server.url):
            route.continue_()
        else:
            blocked.append(route.request.url)
            route.abort()

    ctx.route("**/*", only_local)
    pg = ctx.new_page()
    pg.goto(server.url + "/docs")
    pg.wait_for_selector(".opblock", timeout=30_000)
    ops = pg.locator(".opblock").count()
    assert ops >= 10, ops
    assert pg.locator("text=Run a speed sweep").count() >= 1
    shot(pg, "docs.png")
    pg.goto(server.url + "/redoc")
    pg.wait_for_function(
        "() => [...document.querySelectorAll('h2')].some(h => h.textContent.includes('Run a speed "
        "sweep'))",
        timeout=30_000,
    )
    shot(pg, "redoc.png")
    ctx.close()
    assert not [u for u in blocked if "cdn" in u or "fonts" in u], blocked


def test_page_prints_whole_and_the_toolbar_leaves_titles_free(page, server):
    """No independently scrolling column hides results; the model list is not cut off."""
    open_form(page, server)
    scrollers = page.evaluate(
        "() => [...document.querySelectorAll('*')].filter(e => { const s = getComputedStyle(e);"
        " return /(auto|scroll)/.test(s.overflowY) && e.scrollHeight > e.clientHeight + 1; })"
        ".map(e => e.id || e.className)"
    )
    assert scrollers == [], scrollers
    sel = page.locator("#model")
    width = page.evaluate(
        "() => { const s = document.getElementById('model'); const c = document.createElement('canvas')"
        ".getContext('2d'); c.font = getComputedStyle(s).font; return Math.max(...[...s.options]"
        ".map(o => c.measureText(o.text).width)); }"
    )
    assert sel.bounding_box()["width"] >= width + 24, (sel.bounding_box(), width)
    config = page.evaluate(
        "() => import('/static/plot-base.js').then(m => [m.CONFIG, m.baseLayout()])"
    )
    assert config[0]["displayModeBar"] == "hover" and config[1]["modebar"]["orientation"] == "v"


def test_login_with_a_key(page, server):
    page.goto(server.url + "/")
    page.wait_for_selector("html[data-ready='1']")
    assert "needs your API key" in page.locator("#api-key-state").inner_text()
    fill(page, "#speed-lo", "40")  # a small sweep: answered directly
    fill(page, "#speed-hi", "50")
    fill(page, "#speed-step", "5")
    fill(page, "#excitations", "2")
    assert page.locator("#api-key").get_attribute("type") == "password"
    # no key: the server answers 401, the page says so and puts the focus on the key field
    with page.expect_response(lambda r: r.url.endswith("/v1/sweeps")) as resp:
        page.click("#run-sweep")
    assert resp.value.status == 401
    assert "authorization" not in resp.value.request.headers
    page.locator("#errors:has-text('Not authorised')").wait_for()
    assert page.evaluate("() => document.activeElement.id") == "api-key"
    assert "needs an API key" in page.locator("#api-key-state").inner_text()
    # a wrong key: 401 again, "not accepted"
    page.fill("#api-key", "shimmy_000000000000_" + "x" * 43)
    page.press("#api-key", "Enter")
    with page.expect_response(lambda r: r.url.endswith("/v1/sweeps")) as resp:
        page.click("#run-sweep")
    assert resp.value.status == 401
    page.locator("#api-key-state:has-text('not accepted')").wait_for()
    # the right key: the sweep runs, with the key as a Bearer header
    login(page)
    assert page.locator("#api-key").input_value() == ""  # not left in the field
    shot(page, "api-key.png", "#run")
    with page.expect_response(lambda r: r.url.endswith("/v1/sweeps")) as resp:
        page.click("#run-sweep")
    assert resp.value.status == 200, resp.value.text()
    assert resp.value.request.headers["authorization"] == f"Bearer {SHARED['key']}"
    page.wait_for_selector("#plot-sweep[data-traces]")
    stored = page.evaluate("() => sessionStorage.getItem('shimmy.apiKey')")
    assert stored == SHARED["key"]
    assert page.evaluate("() => localStorage.length") == 0 and page.context.cookies() == []
    # kept across a reload of the tab
    page.reload()
    page.wait_for_selector("html[data-ready='1']")
    assert "in use for this tab" in page.locator("#api-key-state").inner_text()
    for sel, v in (("#speed-lo", "40"), ("#speed-hi", "50"), ("#speed-step", "5")):
        fill(page, sel, v)
    fill(page, "#excitations", "2")
    page.check("#as-job")  # a job this time: followed over the event stream, with the key
    with page.expect_response(lambda r: r.url.endswith("/v1/sweeps")) as resp:
        page.click("#run-sweep")
    assert resp.value.status == 202
    page.wait_for_selector("#plot-sweep[data-traces]", timeout=120_000)
    events = [r for r in page.rec.requests if r.url.endswith("/events")]
    assert events and events[-1].headers["authorization"] == f"Bearer {SHARED['key']}"
    # another user's job: "not found", as for a job that does not exist
    theirs = httpx.post(
        f"{server.url}/v1/sweeps",
        json={"model": MODEL, "speeds_kmh": [40.0], "excitations_deg": [2.0]},
        headers={**auth(SHARED["other"]), "Prefer": "respond-async"},
        timeout=30,
    ).json()["id"]
    page.goto(f"{server.url}/?job={theirs}")
    page.wait_for_selector("html[data-ready='1']")
    page.locator("#errors:has-text('not found')").wait_for()
    # forgotten on request
    page.click("#api-key-forget")
    assert page.evaluate("() => sessionStorage.getItem('shimmy.apiKey')") is None
    assert "needs your API key" in page.locator("#api-key-state").inner_text()
