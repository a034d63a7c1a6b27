"""The design-review report of a recommendation on calibrated parameters has the calibration
fit: the report route hands the named calibration job's result to the renderer, and the
section shows the fitted values with units, both 95 % intervals, identifiability, the goodness
of fit and the intervals the recommendation carries."""

from __future__ import annotations

import app.report as report
from app.report.calibration import calibration_section
from tests.service.test_calibration_service import DUAL, body, kinds
from tests.support.polling import wait_state
from tests.support.service import client


def test_the_report_route_passes_the_named_calibration(tmp_path, monkeypatch):
    seen = {}

    def fake_render(fmt, kind, request, result, job_id, created_at, calibration=None):
        seen.update(request=request, calibration=calibration)
        return b"<html></html>"

    monkeypatch.setattr(report, "render", fake_render)
    with client(tmp_path / "d", kinds()) as c:
        cal = c.post("/v1/calibrations", json=body()).json()["id"]
        wait_state(c, cal)
        fit = c.get(f"/v1/jobs/{cal}/result").json()["result"]
        rec = c.post(
            "/v1/recommendations",
            json={"model": DUAL, "mu_cases": [0.8], "calibration_job_id": cal},
        ).json()["id"]
        wait_state(c, rec)
        r = c.get(f"/v1/jobs/{rec}/report", params={"format": "html"})
        assert r.status_code == 200, r.text
    assert seen["calibration"] == fit
    sec = calibration_section(seen["request"], seen["calibration"])
    fitted, carried = sec.tables
    (row,) = fitted.rows
    m = fit["parameters"]["M"]
    assert row[0] == "M" and row[1] == f"{m['value']:.4g} N·m" and row[4] == "yes"
    assert row[2] == f"[{m['ci95'][0]:.4g}, {m['ci95'][1]:.4g}] N·m"
    assert row[3] == "–"  # profiles: false in this fit
    assert carried.rows == [["M", f"[{m['ci95'][0]:.4g}, {m['ci95'][1]:.4g}]"]]
    assert f"{fit['dof']} degrees of freedom" in sec.paragraphs[1]


def test_no_section_without_a_calibration_and_a_note_when_it_is_gone():
    assert calibration_section({"model": DUAL}, None) is None
    sec = calibration_section(
        {"calibration_job_id": "c" * 32, "calibration_intervals": {"M": [50.0, 60.0]}}, None
    )
    assert "no longer stored" in " ".join(sec.paragraphs)
    assert sec.tables[0].rows == [["M", "[50, 60]"]]
