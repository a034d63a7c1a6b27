"""The job store's life on SQLite and PostgreSQL (DATABASE_URL_TEST; its cases skip without
it): migration of a database at the previous schema revision with jobs, results and events in
it, refusal of a newer one, and ``shimmy db backup`` taken while jobs run, restored with
``shimmy db restore`` and checked.

The previous revision (0001) is built two ways: from the DDL that shimmy's ``create_all`` emitted
before migrations existed (tests/support/schema_rev1/*.sql, no ``alembic_version`` table: what
deployed databases look like), and with ``alembic upgrade 0001``.
"""

from __future__ import annotations

import json
import os
import sqlite3
import subprocess
import sys
import threading
import time
import uuid
from datetime import UTC, datetime, timedelta
from pathlib import Path
from urllib.parse import quote

import pytest
import sqlalchemy as sa
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from fastapi.testclient import TestClient

from app.service import Settings, create_app
from app.service.executors import ThreadExecutor
from app.service.migrate import SchemaTooNew, current_revision, head_revision, target_metadata
from app.service.migrate import upgrade as migrate_to
from app.service.preflight import check_store
from app.service.settings import ConfigError
from app.service.store import JobStore
from app.service.users import Users
from tests.support.polling import poll

PG = os.environ.get("DATABASE_URL_TEST")
REV1 = Path(__file__).resolve().parents[1] / "support" / "schema_rev1"
SHIMMY = Path(sys.executable).with_name("shimmy")
T0 = datetime(2025, 3, 1, 9, 30, 0, 123456, tzinfo=UTC)
REQUEST = {"model": "dual_axle_9dof", "speeds_kmh": [40.0], "excitations_deg": [2.0]}


@pytest.fixture(scope="module")
def sweep_result() -> dict:
    """A real one-case sweep report (what a done sweep job stores)."""
    from dynamics import get_model
    from dynamics.sweep import run_sweep

    model = get_model("dual_axle_9dof")
    return run_sweep(model, model.param_set({}), [40.0], [2.0]).to_dict()


class Backend:
    """Fresh, empty databases of one kind (``new()``), dropped at the end."""

    def __init__(self, kind: str, tmp: Path) -> None:
        self.kind, self.tmp, self.made = kind, tmp, []
        if kind == "postgresql":
            self.base = Settings(database_url=PG).effective_database_url
            self.admin = sa.create_engine(self.base)

    def new(self) -> str:
        if self.kind == "sqlite":
            d = self.tmp / f"db{len(self.made)}"
            d.mkdir()
            self.made.append(d)
            return f"sqlite:///{d / 'shimmy.db'}"
        schema = f"shimmy_test_{uuid.uuid4().hex[:12]}"
        with self.admin.begin() as conn:
            conn.execute(sa.text(f'CREATE SCHEMA "{schema}"'))
        self.made.append(schema)
        sep = "&" if "?" in self.base else "?"
        return f"{self.base}{sep}options={quote(f'-csearch_path={schema}')}"

    def close(self) -> None:
        if self.kind == "postgresql":
            with self.admin.begin() as conn:
                for schema in self.made:
                    conn.execute(sa.text(f'DROP SCHEMA "{schema}" CASCADE'))
            self.admin.dispose()


@pytest.fixture(params=["sqlite", "postgresql"])
def backend(request, tmp_path):
    if request.param == "postgresql":
        if not PG:
            pytest.skip("DATABASE_URL_TEST not set (no PostgreSQL server)")
    b = Backend(request.param, tmp_path)
    yield b
    b.close()


def settings_for(url: str, tmp: Path) -> Settings:
    return Settings(database_url=url, data_dir=tmp / "data")


# ----------------------------------------------------------------------------- revision 1
def legacy_schema(url: str) -> None:
    """The pre-migration schema, statement by statement, from the captured DDL."""
    kind = "sqlite" if url.startswith("sqlite") else "postgresql"
    text = (REV1 / f"{kind}.sql").read_text()
    body = "\n".join(ln for ln in text.splitlines() if not ln.startswith("--"))
    eng = sa.create_engine(url)
    with eng.begin() as conn:
        for stmt in body.split(";"):
            if stmt.strip():
                conn.exec_driver_sql(stmt)
    eng.dispose()


def populate(url: str, result: dict) -> dict[str, list[dict]]:
    """Jobs in every state with results and events, written through the revision-1 tables as
    they are in the database (reflected); returns what was written, table -> rows."""
    eng = sa.create_engine(url)
    md = sa.MetaData()
    md.reflect(eng)
    jobs, results, events = (
        md.tables[t] for t in ("shimmy_jobs", "shimmy_job_results", "shimmy_job_events")
    )
    rows: dict[str, list[dict]] = {
        "shimmy_jobs": [],
        "shimmy_job_results": [],
        "shimmy_job_events": [],
    }
    specs = [
        ("done", 1.0, None, None),
        ("failed", 0.5, "Newton iteration did not converge at μ = 0.8 ✓", "ConvergenceError"),
        ("queued", 0.0, None, None),
        ("interrupted", 0.25, "the server stopped while the job was running", "Interrupted"),
        ("done", 1.0, None, None),
    ]
    ids = [uuid.uuid4().hex for _ in specs]
    for k, (state, progress, reason, etype) in enumerate(specs):
        t = T0 + timedelta(minutes=k)
        request = {**REQUEST, "speeds_kmh": [40.0 + k]}
        job = {
            "id": ids[k],
            "kind": "sweep" if k != 1 else "analysis",
            "state": state,
            "progress": progress,
            "request": json.dumps(request, separators=(",", ":")),
            "created_at": t,
            "started_at": None if state == "queued" else t + timedelta(seconds=1),
            "finished_at": t + timedelta(seconds=9)
            if state in ("done", "failed", "interrupted")
            else None,
            "updated_at": t + timedelta(seconds=9),
            "cancel_requested": False,
            "error_reason": reason,
            "error_type": etype,
            "resubmitted_from": ids[3] if k == 4 else None,
            "resubmitted_as": ids[4] if k == 3 else None,
            "event_seq": 3,
        }
        rows["shimmy_jobs"].append(job)
        for seq, (typ, st, pr) in enumerate(
            [
                ("state", "queued", 0.0),
                ("progress", "running", progress / 2),
                ("state", state, progress),
            ],
            1,
        ):
            rows["shimmy_job_events"].append(
                {
                    "job_id": ids[k],
                    "seq": seq,
                    "type": typ,
                    "state": st,
                    "progress": pr,
                    "message": reason if seq == 3 else None,
                    "at": t + timedelta(seconds=seq),
                }
            )
        if state == "done":
            result = {**sweep_result_variant(result, k)}
            rows["shimmy_job_results"].append(
                {
                    "job_id": ids[k],
                    "result": json.dumps(result, separators=(",", ":")),
                    "created_at": t + timedelta(seconds=9),
                }
            )
    with eng.begin() as conn:
        for name in ("shimmy_jobs", "shimmy_job_results", "shimmy_job_events"):
            conn.execute(md.tables[name].insert(), rows[name])
    eng.dispose()
    del jobs, results, events
    return rows


def sweep_result_variant(result: dict, k: int) -> dict:
    """``result`` with distinct numbers per job (k), tiny and huge ones among them."""
    out = json.loads(json.dumps(result))
    out["wall_seconds"] = 1e-300 if k == 0 else 1.5e300
    return out


def assert_intact(store: JobStore, written: dict[str, list[dict]]) -> None:
    """Every job, result and event written at revision 1, field by field, through the store."""
    assert store.count_active() == 1
    for job in written["shimmy_jobs"]:
        rec = store.get(job["id"])
        assert rec is not None, job["id"]
        for k, v in job.items():
            got = getattr(rec, k)
            if k == "request":
                assert got == json.loads(v)
            else:
                assert got == v, (k, got, v)
        assert rec.owner is None
        ev = store.events_after(job["id"], 0)
        want = [e for e in written["shimmy_job_events"] if e["job_id"] == job["id"]]
        assert [(e.seq, e.type, e.state, e.progress, e.message, e.at) for e in ev] == [
            (e["seq"], e["type"], e["state"], e["progress"], e["message"], e["at"]) for e in want
        ]
    for res in written["shimmy_job_results"]:
        assert store.get_result_text(res["job_id"]) == res["result"]
    listed, total = store.list(limit=100, offset=0)
    assert total == len(written["shimmy_jobs"]) == len(listed)


@pytest.mark.parametrize("how", ["create_all", "alembic"])
def test_a_revision_1_store_with_jobs_is_migrated_intact(backend, tmp_path, how, sweep_result):
    url = backend.new()
    if how == "create_all":
        legacy_schema(url)
    else:
        assert migrate_to(JobStore(url).engine, "0001").after == "0001"
    written = populate(url, sweep_result)
    store = JobStore(url)
    check_store(settings_for(url, tmp_path), store)  # what every start-up runs
    with store.engine.connect() as conn:
        assert current_revision(conn) == head_revision()
        # the migrated schema is exactly the one the code declares (tables, columns, indexes)
        assert compare_metadata(MigrationContext.configure(conn), target_metadata()) == []
    assert_intact(store, written)
    check_store(settings_for(url, tmp_path), store)  # a second start changes nothing
    assert_intact(store, written)
    store.dispose()

    # the service on the migrated store: legacy jobs have no owner, so admins see them
    app = create_app(settings_for(url, tmp_path), executor=ThreadExecutor())
    with TestClient(app) as c:
        users = Users(app.state.service.store.engine)
        admin, eng = users.add("root", "admin"), users.add("alice")
        page = c.get("/v1/jobs", headers={"Authorization": f"Bearer {admin}"}).json()
        assert page["total"] == len(written["shimmy_jobs"])
        done = written["shimmy_job_results"][0]
        r = c.get(f"/v1/jobs/{done['job_id']}/result", headers={"Authorization": f"Bearer {admin}"})
        assert r.status_code == 200 and r.json()["result"] == json.loads(done["result"])
        assert c.get("/v1/jobs", headers={"Authorization": f"Bearer {eng}"}).json()["total"] == 0


def test_migration_0001_is_the_schema_create_all_made(backend):
    legacy, fresh = backend.new(), backend.new()
    legacy_schema(legacy)
    migrate_to(JobStore(fresh).engine, "0001")

    def shape(url: str) -> dict:
        eng = sa.create_engine(url)
        with eng.connect() as conn:
            insp = sa.inspect(conn)
            out = {
                t: (
                    [(c["name"], str(c["type"]), c["nullable"]) for c in insp.get_columns(t)],
                    insp.get_pk_constraint(t)["constrained_columns"],
                    sorted((i["name"], tuple(i["column_names"])) for i in insp.get_indexes(t)),
                    sorted(
                        (tuple(f["constrained_columns"]), f["referred_table"])
                        for f in insp.get_foreign_keys(t)
                    ),
                )
                for t in insp.get_table_names()
                if t != "alembic_version"
            }
        eng.dispose()
        return out

    assert shape(legacy) == shape(fresh) and len(shape(legacy)) == 3


def test_a_store_newer_than_the_code_is_refused_and_left_untouched(backend, tmp_path):
    url = backend.new()
    store = JobStore(url)
    check_store(settings_for(url, tmp_path), store)
    store.create("sweep", {"model": "dual_axle_9dof"})
    with store.engine.begin() as conn:
        conn.execute(sa.text("UPDATE alembic_version SET version_num = '0099_future'"))
    with store.engine.connect() as conn:
        before = {
            t: conn.execute(sa.text(f"SELECT count(*) FROM {t}")).scalar()
            for t in sa.inspect(conn).get_table_names()
        }
    with pytest.raises(SchemaTooNew, match="newer than this shimmy knows") as exc:
        check_store(settings_for(url, tmp_path), store)
    assert "'0099_future'" in str(exc.value) and "left untouched" in str(exc.value)
    with store.engine.connect() as conn:
        assert current_revision(conn) == "0099_future"
        after = {
            t: conn.execute(sa.text(f"SELECT count(*) FROM {t}")).scalar()
            for t in sa.inspect(conn).get_table_names()
        }
    assert after == before
    store.dispose()
    if backend.kind == "sqlite":  # the server says so and exits 2 (before binding anything)
        out = subprocess.run(
            [str(SHIMMY), "serve", "--port", "1"],
            env={**os.environ, "DATABASE_URL": url},
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert out.returncode == 2 and "newer than this shimmy knows" in out.stderr, out.stderr


def test_a_pre_migration_store_of_an_unknown_shape_is_refused(backend, tmp_path):
    url = backend.new()
    legacy_schema(url)
    eng = sa.create_engine(url)
    with eng.begin() as conn:
        conn.exec_driver_sql("ALTER TABLE shimmy_jobs ADD COLUMN surprise INTEGER")
    store = JobStore(url)
    with pytest.raises(ConfigError, match="does not match revision 0001"):
        check_store(settings_for(url, tmp_path), store)
    with eng.connect() as conn:
        assert "alembic_version" not in sa.inspect(conn).get_table_names()
    eng.dispose()
    store.dispose()


# ----------------------------------------------------------------------------- backups
class Writer(threading.Thread):
    """Jobs going through their lives (queued, running, progress, done or failed) without
    pause, as a busy server writes them, until stopped."""

    def __init__(self, url: str, result: dict) -> None:
        super().__init__(daemon=True)
        self.result = result
        self.store = JobStore(url)
        self.stop = threading.Event()
        self.made = 0
        self.error: BaseException | None = None

    def run(self) -> None:
        try:
            while not self.stop.is_set():
                rec = self.store.create("sweep", REQUEST, owner="alice")
                self.made += 1
                time.sleep(0.01)  # a busy server, not a tight loop
                self.store.mark_running(rec.id)
                for f in (0.25, 0.5, 0.75):
                    self.store.set_progress(rec.id, f)
                if self.made % 4:
                    self.store.complete(rec.id, sweep_result_variant(self.result, self.made))
                else:
                    self.store.fail(rec.id, "did not converge", "ConvergenceError")
        except BaseException as exc:  # noqa: BLE001 - reported by the test
            self.error = exc
        finally:
            self.store.dispose()


def shimmy_cli(url: str, *args: str) -> subprocess.CompletedProcess:
    out = subprocess.run(
        [str(SHIMMY), *args],
        env={**os.environ, "DATABASE_URL": url},
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    return out


def table_rows(url: str) -> dict[str, list[tuple]]:
    """Every row of every table, sorted; datetimes as UTC instants (backend-neutral)."""
    eng = sa.create_engine(url)
    out = {}
    with eng.connect() as conn:
        for t in target_metadata().sorted_tables:
            rows = []
            for r in conn.execute(sa.select(t)):
                rows.append(
                    tuple(
                        (v if v.tzinfo else v.replace(tzinfo=UTC)) if isinstance(v, datetime) else v
                        for v in r
                    )
                )
            out[t.name] = sorted(rows, key=repr)
    eng.dispose()
    return out


def assert_consistent(path: Path) -> dict[str, int]:
    """A backup is one moment of the store: every done job has its result, no other job has
    one, and each job's event counter equals its events."""
    conn = sqlite3.connect(path)
    try:
        assert conn.execute("PRAGMA integrity_check").fetchall() == [("ok",)]
        jobs = conn.execute("SELECT id, state, event_seq FROM shimmy_jobs").fetchall()
        results = {r[0] for r in conn.execute("SELECT job_id FROM shimmy_job_results")}
        seqs = dict(
            conn.execute(
                "SELECT job_id, count(*) FROM shimmy_job_events GROUP BY job_id"
            ).fetchall()
        )
        maxes = dict(
            conn.execute(
                "SELECT job_id, max(seq) FROM shimmy_job_events GROUP BY job_id"
            ).fetchall()
        )
    finally:
        conn.close()
    assert {j for j, s, _ in jobs if s == "done"} == results
    for job_id, _state, seq in jobs:
        assert seqs[job_id] == maxes[job_id] == seq, job_id
    return {"jobs": len(jobs), "results": len(results)}


def test_backup_while_jobs_run_and_restore(backend, tmp_path, sweep_result):
    url = backend.new()
    store = JobStore(url)
    check_store(settings_for(url, tmp_path), store)
    admin = Users(store.engine).add("root", "admin")
    store.dispose()
    writer = Writer(url, sweep_result)
    writer.start()
    try:
        poll(lambda: writer.made, lambda n: n >= 30, what="30 jobs written")
        backups = []
        for k in range(2):  # online: the writer keeps going during and between the copies
            before = writer.made
            dest = tmp_path / f"backup-{k}.db"
            out = shimmy_cli(url, "db", "backup", str(dest))
            assert out.stdout.startswith("backup: ") and "revision 0002" in out.stdout
            backups.append((dest, before, writer.made))
    finally:
        writer.stop.set()
        writer.join(30)
    assert writer.error is None, writer.error
    for dest, before, after in backups:
        n = assert_consistent(dest)
        assert before <= n["jobs"] <= after + 1, (n, before, after)
    assert backups[1][1] > backups[0][1]  # jobs were written between the two backups

    # restore into a new, empty store of the same kind; refused over a non-empty one
    dest = backups[1][0]
    target = backend.new()
    out = shimmy_cli(target, "db", "restore", str(dest))
    assert out.stdout.startswith("restored: ")
    assert table_rows(target) == table_rows(f"sqlite:///{dest}")
    again = subprocess.run(
        [str(SHIMMY), "db", "restore", str(dest)],
        env={**os.environ, "DATABASE_URL": target},
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert again.returncode == 2 and "not empty" in again.stderr
    # the restored service: the same users and keys, jobs, results and events
    n = assert_consistent(dest)
    app = create_app(settings_for(target, tmp_path), executor=ThreadExecutor())
    with TestClient(app) as c:
        hdr = {"Authorization": f"Bearer {admin}"}
        # (the service starts the snapshot's queued job again: count before it can finish)
        assert c.get("/v1/jobs", headers=hdr, params={"limit": 1}).json()["total"] == n["jobs"]
        page = c.get("/v1/jobs", headers=hdr, params={"limit": 200, "state": "done"}).json()
        assert page["total"] >= n["results"]
        job = page["items"][-1]
        res = c.get(f"/v1/jobs/{job['id']}/result", headers=hdr).json()
        assert res["result"]["wall_seconds"] == 1.5e300 and job["owner"] == "alice"
        assert res["result"]["amplitude_deg"] == sweep_result["amplitude_deg"]
        with c.stream("GET", f"/v1/jobs/{job['id']}/events", headers=hdr) as s:
            lines = [x for x in s.iter_lines() if x.startswith("data: ")]
        assert len(lines) == 6 and '"state":"done"' in lines[-1]
    if backend.kind == "sqlite":  # a SQLite backup also serves as the store file itself
        d = tmp_path / "direct"
        d.mkdir()
        (d / "shimmy.db").write_bytes(dest.read_bytes())
        direct = JobStore(f"sqlite:///{d / 'shimmy.db'}")
        check_store(Settings(data_dir=d), direct)
        assert direct.list(limit=1, offset=0)[1] == n["jobs"]
        direct.dispose()
