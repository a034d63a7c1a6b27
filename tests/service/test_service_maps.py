"""POST /v1/maps: a design-space map job whose compressed arrays equal a direct run_map."""

from __future__ import annotations

import base64
import io
from pathlib import Path

import numpy as np

from dynamics.maps import MapAxis, run_map
from tests.support.polling import wait_state
from tests.support.service import builtin, client

BODY = {
    "model": "dual_axle_9dof",
    "x": {"name": "caster_deg", "lo": 1.5, "hi": 3.5, "step": 1.0},
    "y": {"name": "mu", "lo": 0.6, "hi": 0.8, "step": 0.2},
    "speeds_kmh": [65.0],
    "excitations_deg": [2.0, 10.0],
}


def test_map_job_equals_direct_map(tmp_path: Path, dual):
    with client(tmp_path, builtin()) as c:
        r = c.post("/v1/maps", json=BODY)
        assert r.status_code == 202 and r.headers["location"].startswith("/v1/jobs/")
        jid = r.json()["id"]
        st = wait_state(c, jid)
        assert st["state"] == "done", st
        res = c.get(f"/v1/jobs/{jid}/result").json()["result"]
    arrays = np.load(io.BytesIO(base64.b64decode(res["npz_base64"])))
    ref = run_map(
        dual,
        dual.param_set(),
        MapAxis("caster_deg", [1.5, 2.5, 3.5]),
        MapAxis("mu", [0.6, 0.8]),
        [65.0],
        (2.0, 10.0),
    )
    assert np.array_equal(arrays["max_amplitude_deg"], ref.max_amplitude_deg.astype(np.float32))
    assert np.array_equal(arrays["coexistence"], ref.coexistence)
    assert res["summary"]["cases"] == 12 and res["summary"]["x"]["values"] == [1.5, 2.5, 3.5]
    assert len(res["npz_base64"]) < 10_000  # compact: compressed arrays, not a JSON grid


def test_map_request_errors_name_the_field(tmp_path: Path):
    with client(tmp_path, builtin()) as c:
        same = {**BODY, "y": {"name": "caster_deg", "lo": 1, "hi": 2, "step": 1}}
        nospeed = {**BODY, "speeds_kmh": []}
        unknown = {**BODY, "x": {"name": "nonsense", "lo": 1, "hi": 2, "step": 1}}
        huge = {**BODY, "x": {"name": "caster_deg", "lo": 0, "hi": 10, "step": 0.01}}
        for body, field in (
            (same, "y.name"),
            (nospeed, "speeds_kmh"),
            (unknown, "x.name"),
            (huge, "x"),
        ):
            r = c.post("/v1/maps", json=body)
            assert r.status_code == 422, r.text
            assert r.json()["detail"][0]["field"] == field
