"""End to end: POST a recommendation for the sample truck to a live `shimmy serve`, follow its
progress over server-sent events, fetch the result and compare it with `shimmy recommend`."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import httpx
import numpy as np
import pytest

from dynamics import KMH, get_model
from tests.support.server import LiveServer

from .test_report_and_progress import check_pdf
from .test_service_e2e import read_sse

pytestmark = pytest.mark.slow


def _strip(rec: dict) -> dict:
    """Fields that must agree between service and CLI (timings excluded)."""
    return {
        "mu": rec["mu"],
        "recommended": rec["recommended"],
        "status": rec["status"],
        "hopf_margin": rec["hopf_margin"],
        "after_swing": rec["after"]["max_swing_deg"],
        "before_swing": rec["before"]["max_swing_deg"],
        "evaluations": rec["model_evaluations"],
    }


def test_recommendation_job_over_http_matches_the_cli(tmp_path):
    with LiveServer(tmp_path / "srv") as srv, httpx.Client(base_url=srv.url, timeout=30) as c:
        r = c.post(
            "/v1/recommendations",
            json={
                "model": "dual_axle_9dof",
                "mu_cases": [0.4],
                "speeds_kmh": {"lo": 5, "hi": 100},
                "seed": 0,
            },
        )
        assert r.status_code == 202, r.text
        job_id = r.json()["id"]
        assert r.headers["location"] == f"/v1/jobs/{job_id}"
        events = read_sse(c, f"/v1/jobs/{job_id}/events")
        states = [e["state"] for e in events if e["type"] == "state"]
        assert states[-1] == "done", events[-3:]
        progress = [e["progress"] for e in events if e["type"] == "progress"]
        assert progress and progress == sorted(progress) and progress[-1] == 1.0
        served = c.get(f"/v1/jobs/{job_id}/result").json()["result"]["recommendations"]
        # the design-review report: HTML with the figures embedded, the PDF with as many
        html = c.get(f"/v1/jobs/{job_id}/report", params={"format": "html"}, timeout=300).text
        figures = html.count("<figure>")
        assert figures >= 3  # bifurcation diagrams before and after, amplitude curves
        for needle in ("Case 1: μ = 0.4", "Hopf margin", "Before and after", "spec", job_id):
            assert needle in html, needle
        pdf = c.get(f"/v1/jobs/{job_id}/report.pdf", timeout=300)
        (tmp_path / "r.pdf").write_bytes(pdf.content)
        # μ = 0.4: no limit cycles before or after, so the figures are black and grey
        check_pdf(tmp_path / "r.pdf", tmp_path, figures, colour=False)
    assert len(served) == 1

    exe = Path(sys.executable).with_name("shimmy")
    out = subprocess.run(
        [
            str(exe),
            "recommend",
            "--mu",
            "0.4",
            "--speeds",
            "5:100",
            "--seed",
            "0",
            "--json",
            "--no-progress",
        ],
        capture_output=True,
        text=True,
        timeout=600,
        env={**os.environ, "SHIMMY_THREADS": "1"},
    )
    assert out.returncode == 0, out.stderr
    cli = json.loads(out.stdout)["recommendations"]  # the API's result body
    assert _strip(served[0]) == _strip(cli[0])
    # the evidence is there: re-verified metrics after the change, margin with its verdict
    assert (
        served[0]["after"]["max_swing_deg"]["axle2"]
        <= served[0]["before"]["max_swing_deg"]["axle2"]
    )
    # the margin verdict, recomputed without the optimizer: −max Re λ of the oscillatory modes
    # of the friction-excluded Jacobian at x = 0 (numpy) on a 0.5 km/h grid over its speeds
    hm = served[0]["hopf_margin"]
    m = get_model("dual_axle_9dof")
    ps = m.with_adhesion(m.param_set(served[0]["recommended"]), 0.4).copy(M=0.0)
    lo, hi = hm["speeds_kmh"]
    worst = -np.inf
    for v in np.arange(lo, hi + 1e-9, 0.5):
        lam = np.linalg.eigvals(np.asarray(m.jac_x(np.zeros(m.nx), m.pvec(ps, v * KMH))))
        worst = max(worst, lam[np.abs(lam.imag) > 0.5].real.max())
    assert -worst == pytest.approx(hm["achieved"], abs=2e-3)  # 0.5 km/h grid vs 1 km/h + IPOPT
    assert hm["met"] is (hm["achieved"] >= hm["required"])
    assert hm["met"] and hm["reachable"]  # low adhesion: the margin is reachable and met
