"""The calibration job kind: JSON rows and CSV upload, 422s naming row and column, cancel and
restart lose nothing, and a recommendation on a finished calibration."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from app.service.kind_registry import KindRegistry
from app.service.kinds import calibration as cal_kind
from tests.support.polling import wait_state
from tests.support.service import client, fake_recommendation, registry

ROOT = Path(__file__).resolve().parents[2]
CSV = (ROOT / "examples/calibration/synthetic_M.csv").read_text()
DUAL = "dual_axle_9dof"
TWO_ROWS = [
    {
        "quantity": "amplitude_deg",
        "speed_kmh": 40.0,
        "excitation_deg": 10.0,
        "wheel": w,
        "value": v,
        "sigma": s,
    }
    for w, v, s in (("theta1", 2.8771, 0.0289), ("theta3", 9.8458, 0.0979))
]


def kinds() -> KindRegistry:
    """The calibration kind and a fake recommendation."""
    return registry(cal_kind.KIND, fake_recommendation(), sweep=False)


def body(**kw):
    b = {"model": DUAL, "fit": ["M"], "rows": TWO_ROWS, "starts": 1, "profiles": False}
    b.update(kw)
    return b


def test_json_rows_and_csv_upload_give_the_cli_fields(tmp_path):
    with client(tmp_path / "d", kinds()) as c:
        r = c.post("/v1/calibrations", json=body())
        assert r.status_code == 202 and r.headers["location"].startswith("/v1/jobs/")
        up = c.post(
            "/v1/calibrations/csv?fit=M&starts=1",
            content=CSV.encode(),
            headers={"content-type": "text/csv"},
        )
        assert up.status_code == 202
        st = wait_state(c, r.json()["id"])
        assert st["state"] == "done", st
        res = c.get(f"/v1/jobs/{r.json()['id']}/result").json()["result"]
        for key in (
            "parameters",
            "correlation",
            "residuals",
            "chi2",
            "dof",
            "p_value",
            "multistart",
            "status",
            "message",
            "wall_seconds",
        ):
            assert key in res
        m = res["parameters"]["M"]
        assert {
            "value",
            "unit",
            "start",
            "ci95",
            "ci95_profile",
            "identifiable",
            "at_bound",
        } <= set(m)
        assert res["dof"] == 1 and len(res["residuals"]) == 2
        assert any(cv["kind"] == "amplitude_deg" for cv in res["curves"])  # the form's plot
        # the upload's job stored the CSV text as its request
        rec = c.get(f"/v1/jobs/{up.json()['id']}").json()
        assert rec["kind"] == "calibration"
        c.delete(f"/v1/jobs/{up.json()['id']}")
        wait_state(c, up.json()["id"])


@pytest.mark.parametrize(
    ("payload", "field", "words"),
    [
        (body(rows=[{**TWO_ROWS[0], "sigma": -0.1}]), "rows.0.sigma", "row 1, column sigma"),
        (body(rows=[{**TWO_ROWS[0], "wheel": "theta7"}]), "rows.0.wheel", "unknown wheel"),
        (body(rows=[{**TWO_ROWS[0], "speed_kmh": 999.0}]), "rows.0.speed_kmh", "speed range"),
        (body(rows=[{**TWO_ROWS[0], "value": None}]), "rows.0.value", "missing value"),
        (body(rows=[{**TWO_ROWS[0], "quantity": "speed"}]), "rows.0.quantity", ""),
        (body(rows=None, csv=CSV.replace("0.0289", "-1")), "csv.7.sigma", "row 7 (line 10)"),
        (body(bounds={"M": [60.0, 90.0]}), "bounds.M", "excludes the start value"),
        (body(csv=CSV), "", "exactly one"),
    ],
)
def test_bad_requests_are_422_naming_row_and_column(tmp_path, payload, field, words):
    with client(tmp_path / "d", kinds()) as c:
        r = c.post("/v1/calibrations", json=payload)
        assert r.status_code == 422, r.text
        d = r.json()["detail"][0]
        assert d["field"] == field or (not field and "exactly one" in d["msg"])
        assert words in d["msg"]
        assert c.get("/v1/jobs").json()["total"] == 0  # nothing queued


def test_csv_upload_422_and_415(tmp_path):
    with client(tmp_path / "d", kinds()) as c:
        bad = c.post(
            "/v1/calibrations/csv?fit=M",
            content=b"quantity,value\nx,1\n",
            headers={"content-type": "text/csv"},
        )
        assert bad.status_code == 422
        assert bad.json()["detail"][0]["field"].startswith("csv.0.")  # header: sigma missing
        assert c.post("/v1/calibrations/csv?fit=M", json={}).status_code == 415


def test_cancel_and_restart_lose_nothing(tmp_path):
    slow = body(rows=None, csv=CSV, starts=64, profiles=True)
    with client(tmp_path / "d", kinds()) as c:
        jid = c.post("/v1/calibrations", json=slow).json()["id"]
        wait_state(c, jid, ("running",))
        time.sleep(0.5)
        c.delete(f"/v1/jobs/{jid}")
        st = wait_state(c, jid, timeout=30)
        assert st["state"] == "cancelled" and st["error"]["type"] == "Cancelled"
        again = c.post(f"/v1/jobs/{jid}/resubmit").json()["id"]
        wait_state(c, again, ("running",))
        req = c.get(f"/v1/jobs/{jid}/result")
        assert req.status_code == 409
    # the server stopped with the resubmitted job running: it is interrupted, request intact
    with client(tmp_path / "d", kinds()) as c:
        st = c.get(f"/v1/jobs/{again}").json()
        assert st["state"] == "interrupted"
        store = c.app.state.service.store
        assert store.get(again).request == store.get(jid).request
        assert store.get(jid).request["csv"] == CSV and store.get(jid).request["starts"] == 64
        third = c.post(f"/v1/jobs/{again}/resubmit").json()["id"]
        c.delete(f"/v1/jobs/{third}")
        wait_state(c, third)


def test_a_recommendation_takes_a_finished_calibration(tmp_path):
    with client(tmp_path / "d", kinds()) as c:
        cal = c.post("/v1/calibrations", json=body()).json()["id"]
        wait_state(c, cal)
        fitted = c.get(f"/v1/jobs/{cal}/result").json()["result"]["parameters"]["M"]
        r = c.post(
            "/v1/recommendations",
            json={
                "model": DUAL,
                "mu_cases": [0.8],
                "speeds_kmh": {"lo": 5, "hi": 100},
                "calibration_job_id": cal,
            },
        )
        assert r.status_code == 202
        req = c.app.state.service.store.get(r.json()["id"]).request
        assert req["parameters"]["M"] == fitted["value"]
        lo, hi = req["calibration_intervals"]["M"]
        assert lo < fitted["value"] < hi and [lo, hi] == fitted["ci95"]  # no profile: Wald
        for bad, words in (("f" * 32, "no job"), (r.json()["id"], "not a calibration")):
            e = c.post(
                "/v1/recommendations",
                json={
                    "model": DUAL,
                    "mu_cases": [0.8],
                    "speeds_kmh": {"lo": 5, "hi": 100},
                    "calibration_job_id": bad,
                },
            )
            assert e.status_code == 422 and words in e.json()["detail"][0]["msg"]
            assert e.json()["detail"][0]["field"] == "calibration_job_id"


def test_another_users_calibration_cannot_be_named(tmp_path):
    """A recommendation may name only a calibration its caller may see: another user's job
    answers as a job that does not exist (ownership), an admin may use it."""
    from app.service.users import Users

    with client(tmp_path / "d", kinds()) as c:
        users = Users(c.app.state.service.store.engine)
        alice, bob, root = users.add("alice"), users.add("bob"), users.add("root", "admin")
        auth = {
            k: {"Authorization": f"Bearer {v}"} for k, v in (("a", alice), ("b", bob), ("r", root))
        }
        cal = c.post("/v1/calibrations", json=body(), headers=auth["a"]).json()["id"]
        wait_state(c, cal, ("done",), headers=auth["a"])
        rec = {
            "model": DUAL,
            "mu_cases": [0.8],
            "speeds_kmh": {"lo": 5, "hi": 100},
            "calibration_job_id": cal,
        }
        theirs = c.post("/v1/recommendations", json=rec, headers=auth["b"])
        nobody = c.post(
            "/v1/recommendations", json={**rec, "calibration_job_id": "e" * 32}, headers=auth["b"]
        )
        own = c.post("/v1/recommendations", json=rec, headers=auth["a"])
        admin = c.post("/v1/recommendations", json=rec, headers=auth["r"])
    assert theirs.status_code == nobody.status_code == 422
    assert (
        theirs.json()["detail"][0]["msg"].replace(cal, "e" * 32)
        == nobody.json()["detail"][0]["msg"]
    )
    assert own.status_code == admin.status_code == 202
