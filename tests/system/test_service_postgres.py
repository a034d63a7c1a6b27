"""The job store and the service on PostgreSQL (DATABASE_URL_TEST; skipped when unset, which
fails a CI run: tests/skip_allowlist.txt does not allow it).

CI: scripts/test starts a private cluster with scripts/pg-test-server and exports
DATABASE_URL_TEST. Each test run uses its own schema (dropped afterwards).
"""

from __future__ import annotations

import os
import uuid
from urllib.parse import quote

import psycopg  # noqa: F401  (the driver behind postgresql+psycopg URLs; a test extra)
import pytest
import sqlalchemy as sa

from tests.support.polling import wait_state

URL = os.environ.get("DATABASE_URL_TEST")
pytestmark = [
    pytest.mark.postgres,
    pytest.mark.skipif(not URL, reason="DATABASE_URL_TEST not set (no PostgreSQL server)"),
]


@pytest.fixture
def pg_url():
    from app.service.settings import Settings

    base = Settings(database_url=URL).effective_database_url
    schema = f"shimmy_test_{uuid.uuid4().hex[:12]}"
    engine = sa.create_engine(base)
    with engine.begin() as conn:
        conn.execute(sa.text(f'CREATE SCHEMA "{schema}"'))
    sep = "&" if "?" in base else "?"
    yield f"{base}{sep}options={quote(f'-csearch_path={schema}')}"
    with engine.begin() as conn:
        conn.execute(sa.text(f'DROP SCHEMA "{schema}" CASCADE'))
    engine.dispose()


def test_store_transitions_results_and_events_on_postgres(pg_url):
    from app.service.store import JobStore

    store = JobStore(pg_url)
    store.create_schema()
    try:
        assert store.url.startswith("postgresql")
        with store.engine.connect() as conn:
            assert conn.dialect.name == "postgresql"
        rec = store.create("sweep", {"model": "dual_axle_9dof", "speeds_kmh": [40.0]})
        assert rec.state == "queued" and rec.created_at.tzinfo is not None
        assert store.mark_running(rec.id) and not store.mark_running(rec.id)
        assert store.set_progress(rec.id, 0.5)
        assert store.complete(rec.id, {"cases": 1, "amplitude_deg": {"theta1": [[1.5]]}})
        assert not store.fail(rec.id, "late", "X")  # a finished job stays done
        got = store.get(rec.id)
        assert got.state == "done" and got.progress == 1.0 and got.finished_at is not None
        assert store.get_result(rec.id) == {"cases": 1, "amplitude_deg": {"theta1": [[1.5]]}}
        ev = store.events_after(rec.id, 0)
        assert [(e.seq, e.type, e.state) for e in ev] == [
            (1, "state", "queued"),
            (2, "state", "running"),
            (3, "progress", "running"),
            (4, "state", "done"),
        ]
        assert [e.seq for e in store.events_after(rec.id, 2)] == [3, 4]

        run = store.create("sweep", {})
        store.mark_running(run.id)
        queued = store.create("sweep", {})
        interrupted, still_queued = store.recover("server died")
        assert interrupted == [run.id] and [q.id for q in still_queued] == [queued.id]
        assert store.get(run.id).state == "interrupted"
        new = store.create("sweep", {}, resubmitted_from=run.id)
        assert store.get(run.id).resubmitted_as == new.id
        page, total = store.list(limit=2, offset=0)
        assert total == 4 and len(page) == 2
    finally:
        store.dispose()


def test_service_runs_a_job_on_postgres_and_survives_a_new_instance(pg_url, tmp_path):
    from fastapi.testclient import TestClient

    from app.service import Settings, create_app
    from app.service.executors import ThreadExecutor

    settings = Settings(data_dir=tmp_path, database_url=pg_url, sync_limits={"sweep": 0})
    body = {"model": "dual_axle_9dof", "speeds_kmh": [40.0, 60.0], "excitations_deg": [2.0]}
    with TestClient(create_app(settings, executor=ThreadExecutor())) as c:
        assert c.get("/healthz").json()["database"] == "ok"
        job_id = c.post("/v1/sweeps", json=body).json()["id"]
        wait_state(c, job_id, ("done",), timeout=60)
        result = c.get(f"/v1/jobs/{job_id}/result").json()
        assert result["result"]["cases"] == 2
    with TestClient(create_app(settings, executor=ThreadExecutor())) as c:  # a restart
        assert c.get(f"/v1/jobs/{job_id}/result").json() == result
        assert c.get("/v1/jobs").json()["total"] == 1
