"""A stability-report job on a live server: its event stream is never silent for more than 2 s
and names the phases; its design-review report downloads as HTML (self-contained) and PDF, and
the PDF, rendered by poppler's pdftoppm, has the pages and embedded figures it should. The CLI's
``--report`` writes the same kind of file."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import httpx
import numpy as np
import pytest

from tests.support.server import LiveServer

pytestmark = pytest.mark.slow

BODY = {
    "model": "dual_axle_9dof",
    "mu": 0.6,
    "speeds_kmh": {"lo": 1.0, "hi": 120.0, "step": 1.0},
    # two fold curves: a job of several seconds even on a quiet machine (the gap check below
    # means something only when the job runs for longer than the gap bound)
    "fold_params": ["caster_deg", "k_t1"],
}


def timed_events(client: httpx.Client, url: str) -> list[tuple[float, dict]]:
    """(arrival time, data) of every server-sent event of a stream, until it ends."""
    out, cur = [], {}
    with client.stream("GET", url, headers={"Accept": "text/event-stream"}, timeout=300) as r:
        assert r.status_code == 200
        for line in r.iter_lines():
            if not line:
                if "data" in cur:
                    out.append((time.monotonic(), json.loads(cur["data"])))
                cur = {}
            elif not line.startswith(":"):
                key, _, value = line.partition(": ")
                cur[key] = value
    return out


def pdf_pages(pdf: Path, out: Path) -> list[np.ndarray]:
    """The PDF's pages rendered by pdftoppm (PNG, 40 dpi) as RGB arrays."""
    import matplotlib.image as mpimg

    subprocess.run(["pdftoppm", "-png", "-r", "40", str(pdf), str(out / "page")], check=True)
    files = sorted(out.glob("page-*.png"), key=lambda p: int(re.findall(r"\d+", p.stem)[-1]))
    return [mpimg.imread(f)[..., :3] for f in files]


def coloured(img: np.ndarray) -> float:
    """Fraction of pixels that are clearly coloured (plot lines; text is black or grey)."""
    return float(np.mean(img.max(axis=2) - img.min(axis=2) > 0.25))


def frame_width(img: np.ndarray) -> float:
    """Widest row of axes frames, as a fraction of the page width: per pixel row the summed
    length of its dark runs longer than a fifth of the page (the frames of panels side by
    side add up); a plot's frames span most of the page, text and tables have no such runs."""
    best = 0
    long_run = img.shape[1] // 5
    for row in img.min(axis=2) < 0.75:
        edges = np.flatnonzero(np.diff(np.concatenate(([0], row.astype(np.int8), [0]))))
        if edges.size:
            runs = edges[1::2] - edges[::2]
            best = max(best, int(runs[runs > long_run].sum()))
    return best / img.shape[1]


def check_pdf(pdf: Path, tmp: Path, figures: int, colour: bool = True) -> int:
    """Page count and embedded figures of a report PDF; returns the page count. colour: the
    figures have coloured lines (cycles); without cycles they are black and grey only."""
    if shutil.which("pdftoppm") is None:
        pytest.skip("pdftoppm (poppler-utils) is needed; scripts/setup installs it")
    info = subprocess.run(["pdfinfo", str(pdf)], capture_output=True, text=True, check=True)
    n = int(re.search(r"Pages:\s+(\d+)", info.stdout).group(1))
    pages = pdf_pages(pdf, tmp)
    assert len(pages) == n >= 1 + figures  # text first, then one page per figure
    listed = subprocess.run(["pdfimages", "-list", str(pdf)], capture_output=True, text=True)
    images = [ln.split() for ln in listed.stdout.splitlines()[2:] if ln.strip()]
    assert len(images) == figures
    assert all(int(im[3]) >= 1000 for im in images)  # width in px: figures at 200 dpi
    on = [int(im[0]) for im in images]  # the page of each embedded figure
    assert len(set(on)) == figures and 1 not in on  # one page each, after the text
    for page in on:  # what pdftoppm draws there is a plot: axes frames (and coloured lines)
        assert frame_width(pages[page - 1]) > 0.5, (page, frame_width(pages[page - 1]))
        if colour:  # thin red fold curves in two panels cover about 0.2 % of the page
            assert coloured(pages[page - 1]) > 0.001, (page, coloured(pages[page - 1]))
    text = [k for k in range(1, n + 1) if k not in on]
    assert all(frame_width(pages[k - 1]) < 0.3 for k in text)  # the check tells them apart
    return n


def test_progress_has_no_silent_gap_and_the_report_downloads(tmp_path):
    with LiveServer(tmp_path / "srv") as srv, httpx.Client(base_url=srv.url, timeout=60) as c:
        r = c.post("/v1/analyses", json=BODY, headers={"Prefer": "respond-async"})
        assert r.status_code == 202, r.text
        job = r.json()
        events = timed_events(c, job["links"]["events"])
        states = [d["state"] for _, d in events if d["type"] == "state"]
        assert states[-1] == "done", events[-3:]
        start = next(t for t, d in events if d["state"] == "running")
        end = next(t for t, d in events if d["state"] == "done")
        running = [t for t, _ in events if start <= t <= end]
        gaps = np.diff(running)
        assert end - start > 3.0  # long enough to mean something
        assert gaps.max() <= 2.0, f"silent for {gaps.max():.2f} s"
        phases = [d.get("phase") or "" for _, d in events if d["type"] == "progress"]
        assert any("continuation at μ = 0.6" in p for p in phases), set(phases)
        assert any("fold curve" in p for p in phases), set(phases)
        etas = [d["eta_s"] for _, d in events if d["type"] == "progress" and d["eta_s"] is not None]
        assert etas and all(e >= 0 for e in etas)

        report = job["links"]["report"]
        html = c.get(report, params={"format": "html"})
        assert html.status_code == 200 and html.headers["content-type"].startswith("text/html")
        text = html.text
        assert "<script" not in text and "http://" not in text and "https://" not in text
        figures = text.count("<figure>")
        assert figures == 2 == text.count("data:image/png;base64,")  # diagram + fold curves
        for needle in ("Vehicle variant", "Spec version", "known departures", "Tips of the fold"):
            assert needle in text, needle
        assert job["id"] in text
        pdf = c.get(report + ".pdf")
        assert pdf.status_code == 200 and pdf.content.startswith(b"%PDF")
        assert 'filename="shimmy-analysis-' in pdf.headers["content-disposition"]
        (tmp_path / "r.pdf").write_bytes(pdf.content)
        check_pdf(tmp_path / "r.pdf", tmp_path, figures)
        # a job that is not done has no report; nor a sweep
        sweep = c.post(
            "/v1/sweeps",
            json={"model": "dual_axle_9dof", "speeds_kmh": [40.0]},
            headers={"Prefer": "respond-async"},
        ).json()
        timed_events(c, sweep["links"]["events"])
        assert c.get(sweep["links"]["report"]).status_code == 409


def test_cli_report_writes_a_pdf_and_refuses_a_wrong_name(tmp_path):
    exe = Path(sys.executable).with_name("shimmy")
    bad = subprocess.run(
        [str(exe), "analyze", "--mu", "0.6", "--report", str(tmp_path / "r.docx")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert bad.returncode == 2 and ".pdf or .html" in bad.stderr  # before any work
    out = subprocess.run(
        [str(exe), "analyze", "--mu", "0.6", "--no-progress", "--report", str(tmp_path / "r.pdf")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    assert "tip" not in out.stdout  # no fold curve asked for
    check_pdf(tmp_path / "r.pdf", tmp_path, figures=1)
