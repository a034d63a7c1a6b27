"""The service on a cluster: /healthz reports the Dask scheduler named by DASK_SCHEDULER_ADDRESS,
map chunks go there when it is healthy, and when it is not the job runs in the local worker
process instead (the documented failover) with the same numbers and the reason in its result."""

from __future__ import annotations

import base64
import io
import socket
from pathlib import Path

import distributed
import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.service.app import create_app
from app.service.executors import ThreadExecutor
from app.service.routes import health
from app.service.settings import Settings
from tests.support.polling import wait_state

BODY = {
    "model": "dual_axle_9dof",
    "x": {"name": "caster_deg", "lo": 1.5, "hi": 2.5, "step": 1.0},
    "y": {"name": "mu", "lo": 0.6, "hi": 0.8, "step": 0.2},
    "speeds_kmh": [65.0],
    "excitations_deg": [2.0, 10.0],
}


def _result(c: TestClient, jid: str, timeout: float = 120.0) -> dict:
    """The result of job jid once it is done."""
    st = wait_state(c, jid, timeout=timeout)
    assert st["state"] == "done", st
    return c.get(f"/v1/jobs/{jid}/result").json()["result"]


def _map_job(c: TestClient) -> dict:
    return _result(c, c.post("/v1/maps", json=BODY).json()["id"])


def _arrays(res: dict) -> dict:
    with np.load(io.BytesIO(base64.b64decode(res["npz_base64"]))) as z:
        return {k: z[k] for k in ("max_amplitude_deg", "amplitude_difference_deg", "coexistence")}


@pytest.fixture(scope="module")
def local_result(tmp_path_factory) -> dict:
    d = tmp_path_factory.mktemp("local")
    with TestClient(create_app(Settings(data_dir=d), executor=ThreadExecutor())) as c:
        assert c.get("/healthz").json()["cluster"] is None  # none configured
        return _map_job(c)


def test_healthy_cluster_takes_the_chunks_with_the_same_numbers(
    tmp_path: Path, monkeypatch, local_result
):
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True) as cluster:
        monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", cluster.scheduler_address)
        health._probe.clear()
        with TestClient(create_app(Settings(data_dir=tmp_path), executor=ThreadExecutor())) as c:
            info = c.get("/healthz").json()["cluster"]
            res = _map_job(c)
    assert info["state"] == "ok" and info["workers"] == 2, info
    assert info["address"] == cluster.scheduler_address
    assert res["runner"]["name"] == "dask" and res["runner"]["fallback"] is None, res["runner"]
    assert local_result["runner"]["name"] == "inline"
    for k, a in _arrays(local_result).items():
        assert np.array_equal(a, _arrays(res)[k]), k


def test_unreachable_scheduler_fails_over_to_the_local_pool(
    tmp_path: Path, monkeypatch, local_result
):
    with socket.socket() as s:  # a loopback port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", address)
    health._probe.clear()
    with TestClient(create_app(Settings(data_dir=tmp_path), executor=ThreadExecutor())) as c:
        info = c.get("/healthz").json()
        res = _map_job(c)
    assert info["status"] == "ok"  # the service itself is healthy: it fails over
    assert info["cluster"]["state"] == "unreachable" and info["cluster"]["workers"] == 0
    assert address in info["cluster"]["message"]
    assert res["runner"]["name"] == "inline" and address in res["runner"]["fallback"]
    for k, a in _arrays(local_result).items():
        assert np.array_equal(a, _arrays(res)[k]), k


CSV = (
    Path(__file__).resolve().parents[2] / "examples" / "calibration" / "synthetic_M.csv"
).read_text()
CALIBRATION = {"model": "dual_axle_9dof", "csv": CSV, "fit": ["M"], "mu": 0.8, "starts": 4}


def _calibration_job(c: TestClient) -> dict:
    r = c.post("/v1/calibrations", json=CALIBRATION | {"profiles": False})
    assert r.status_code == 202, r.text
    return _result(c, r.json()["id"], timeout=300)


def test_calibration_multistart_runs_on_the_cluster_and_finds_the_same_fit(
    tmp_path: Path, monkeypatch
):
    with TestClient(create_app(Settings(data_dir=tmp_path / "a"), executor=ThreadExecutor())) as c:
        here = _calibration_job(c)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True) as cluster:
        monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", cluster.scheduler_address)
        health._probe.clear()
        app = create_app(Settings(data_dir=tmp_path / "b"), executor=ThreadExecutor())
        with TestClient(app) as c:
            net = _calibration_job(c)
    assert here["multistart"]["runner"]["name"] == "inline"
    ms = net["multistart"]
    assert ms["runner"]["name"] == "dask" and ms["runner"]["workers"] == 2, ms["runner"]
    # the same Sobol starts; on the cluster each runs to convergence (no joining), so the
    # optimum agrees to the solver's tolerance, not bit for bit
    assert [r["start"] for r in ms["runs"]] == [r["start"] for r in here["multistart"]["runs"]]
    assert all(r["status"] == "converged" for r in ms["runs"]), ms["runs"]
    m_net, m_here = net["parameters"]["M"]["value"], here["parameters"]["M"]["value"]
    assert m_net == pytest.approx(m_here, rel=1e-4)
    assert abs(m_net - 60.0) < 2.0  # the data were made at 60 N·m with 1 % noise
    assert net["chi2"] == pytest.approx(here["chi2"], rel=1e-4, abs=1e-6)
