"""Job store: jobs, their results and their event log, in SQL (SQLite by default, PostgreSQL).

Guarantees:

* a result is written in the same transaction that marks its job ``done``: once a client can
  see ``done``, the result is there (and survives a crash: SQLite runs in WAL mode with
  ``synchronous=FULL``; PostgreSQL commits durably);
* every state change and progress report appends an event with a per-job sequence number
  (the SSE event id), so an event stream can be resumed with ``Last-Event-ID``;
* state transitions are guarded (``UPDATE ... WHERE state IN (...)``), so a late message from a
  worker cannot turn a cancelled job back into a running one.

One service instance per database: at start-up the instance marks every ``running`` job
``interrupted`` (their worker processes died with the previous instance).

Each job has an ``owner`` (the name of the user who submitted it; None in single-user mode and
for jobs made before users existed). The tables are in :mod:`app.service.tables`; the schema is
made and upgraded by the Alembic migrations (:mod:`app.service.migrate`).
"""

from __future__ import annotations

import json
import math
import threading
import uuid
from collections.abc import Iterable
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

import sqlalchemy as sa
from sqlalchemy.engine import Engine

from .tables import as_utc, events, jobs, results

__all__ = [
    "JobStore",
    "JobRecord",
    "EventRecord",
    "encode_json",
    "NonFiniteResult",
    "AlreadyResubmitted",
    "JOB_STATES",
    "TERMINAL_STATES",
]

#: Every state a job can be in, in the order of its life.
JOB_STATES = ("queued", "running", "done", "failed", "cancelled", "interrupted")
#: The states a job never leaves.
TERMINAL_STATES = frozenset({"done", "failed", "cancelled", "interrupted"})


class AlreadyResubmitted(Exception):  # noqa: N818
    """The job was resubmitted already (its ``resubmitted_as`` is set)."""


class NonFiniteResult(ValueError):
    """A result contained NaN or infinity (not representable in JSON)."""


def encode_json(obj: Any) -> str:
    """Strict JSON (no NaN/inf): raises :class:`NonFiniteResult` naming the problem."""
    try:
        return json.dumps(obj, allow_nan=False, separators=(",", ":"))
    except ValueError as exc:
        raise NonFiniteResult(f"result is not finite JSON: {exc}") from None


def _now() -> datetime:
    return datetime.now(UTC)


@dataclass(frozen=True)
class JobRecord:
    id: str
    kind: str
    state: str
    progress: float
    request: dict
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    updated_at: datetime
    cancel_requested: bool
    error_reason: str | None
    error_type: str | None
    resubmitted_from: str | None
    resubmitted_as: str | None
    event_seq: int
    owner: str | None = None

    @classmethod
    def from_row(cls, row: Any) -> JobRecord:
        m = row._mapping
        return cls(
            id=m["id"],
            kind=m["kind"],
            state=m["state"],
            progress=float(m["progress"]),
            request=json.loads(m["request"]),
            created_at=as_utc(m["created_at"]),
            started_at=as_utc(m["started_at"]),
            finished_at=as_utc(m["finished_at"]),
            updated_at=as_utc(m["updated_at"]),
            cancel_requested=bool(m["cancel_requested"]),
            error_reason=m["error_reason"],
            error_type=m["error_type"],
            resubmitted_from=m["resubmitted_from"],
            resubmitted_as=m["resubmitted_as"],
            event_seq=int(m["event_seq"]),
            owner=m["owner"],
        )


@dataclass(frozen=True)
class EventRecord:
    job_id: str
    seq: int
    type: str
    state: str
    progress: float
    message: str | None
    at: datetime


def _sqlite_pragmas(dbapi_connection, _record) -> None:
    cur = dbapi_connection.cursor()
    cur.execute("PRAGMA journal_mode=WAL")
    cur.execute("PRAGMA synchronous=FULL")
    cur.execute("PRAGMA busy_timeout=30000")
    cur.execute("PRAGMA foreign_keys=ON")
    cur.close()


class JobStore:
    """SQL job store. ``url``: SQLAlchemy URL (``sqlite:///path`` or ``postgresql+psycopg://``)."""

    def __init__(self, url: str, engine: Engine | None = None) -> None:
        self.url = url
        if engine is None:
            kw: dict[str, Any] = {"future": True}
            if url.startswith("sqlite"):
                kw["connect_args"] = {"check_same_thread": False, "timeout": 30}
            else:
                kw["pool_pre_ping"] = True
            engine = sa.create_engine(url, **kw)
            if url.startswith("sqlite"):
                sa.event.listen(engine, "connect", _sqlite_pragmas)
        self.engine = engine
        # Writes are serialized in-process: SQLite has one writer anyway, and the per-job event
        # sequence is then race-free on every backend.
        self._write = threading.RLock()

    # ------------------------------------------------------------------ lifecycle
    def create_schema(self) -> None:
        """Make or upgrade the schema to the newest revision (:func:`app.service.migrate.upgrade`;
        :class:`~app.service.migrate.SchemaTooNew` when the database is newer than the code)."""
        from .migrate import upgrade

        upgrade(self.engine)

    def dispose(self) -> None:
        self.engine.dispose()

    def ping(self) -> None:
        with self.engine.connect() as conn:
            conn.execute(sa.text("SELECT 1"))

    # ------------------------------------------------------------------ helpers
    def _event(self, conn, job_id: str, type_: str, message: str | None = None) -> None:
        conn.execute(
            jobs.update().where(jobs.c.id == job_id).values(event_seq=jobs.c.event_seq + 1)
        )
        row = conn.execute(
            sa.select(jobs.c.event_seq, jobs.c.state, jobs.c.progress).where(jobs.c.id == job_id)
        ).one()
        conn.execute(
            events.insert().values(
                job_id=job_id,
                seq=row.event_seq,
                type=type_,
                state=row.state,
                progress=float(row.progress),
                message=message,
                at=_now(),
            )
        )

    def _transition(
        self,
        job_id: str,
        to: str,
        from_states: Iterable[str],
        message: str | None = None,
        **values: Any,
    ) -> bool:
        now = _now()
        with self._write, self.engine.begin() as conn:
            res = conn.execute(
                jobs.update()
                .where(jobs.c.id == job_id, jobs.c.state.in_(list(from_states)))
                .values(state=to, updated_at=now, **values)
            )
            if res.rowcount != 1:
                return False
            self._event(conn, job_id, "state", message)
            return True

    # ------------------------------------------------------------------ writes
    def create(
        self,
        kind: str,
        request: dict,
        resubmitted_from: str | None = None,
        owner: str | None = None,
    ) -> JobRecord:
        """A queued job of ``owner`` (None: nobody's, single-user mode)."""
        job_id = uuid.uuid4().hex
        now = _now()
        with self._write, self.engine.begin() as conn:
            conn.execute(
                jobs.insert().values(
                    id=job_id,
                    kind=kind,
                    state="queued",
                    progress=0.0,
                    request=encode_json(request),
                    created_at=now,
                    updated_at=now,
                    cancel_requested=False,
                    resubmitted_from=resubmitted_from,
                    event_seq=0,
                    owner=owner,
                )
            )
            self._event(conn, job_id, "state")
            if resubmitted_from is not None:
                res = conn.execute(
                    jobs.update()
                    .where(jobs.c.id == resubmitted_from, jobs.c.resubmitted_as.is_(None))
                    .values(resubmitted_as=job_id, updated_at=now)
                )
                if res.rowcount != 1:
                    raise AlreadyResubmitted(resubmitted_from)
        rec = self.get(job_id)
        assert rec is not None
        return rec

    def mark_running(self, job_id: str) -> bool:
        return self._transition(job_id, "running", ["queued"], started_at=_now())

    def set_progress(self, job_id: str, fraction: float, phase: str | None = None) -> bool:
        """Record progress; ``phase`` (what is being done) becomes the event's message."""
        fraction = min(1.0, max(0.0, float(fraction))) if math.isfinite(fraction) else 0.0
        with self._write, self.engine.begin() as conn:
            res = conn.execute(
                jobs.update()
                .where(jobs.c.id == job_id, jobs.c.state == "running")
                .values(progress=fraction, updated_at=_now())
            )
            if res.rowcount != 1:
                return False
            self._event(conn, job_id, "progress", phase)
            return True

    def complete(self, job_id: str, result: dict | str) -> bool:
        """Store the result and mark the job done, in one transaction."""
        text = result if isinstance(result, str) else encode_json(result)
        now = _now()
        with self._write, self.engine.begin() as conn:
            res = conn.execute(
                jobs.update()
                .where(jobs.c.id == job_id, jobs.c.state.in_(["running", "queued"]))
                .values(state="done", progress=1.0, finished_at=now, updated_at=now)
            )
            if res.rowcount != 1:
                return False
            conn.execute(results.insert().values(job_id=job_id, result=text, created_at=now))
            self._event(conn, job_id, "state")
            return True

    def fail(self, job_id: str, reason: str, error_type: str) -> bool:
        return self._transition(
            job_id,
            "failed",
            ["running", "queued"],
            reason,
            finished_at=_now(),
            error_reason=reason,
            error_type=error_type,
        )

    def cancel(self, job_id: str, reason: str = "cancelled by request") -> bool:
        return self._transition(
            job_id,
            "cancelled",
            ["running", "queued"],
            reason,
            finished_at=_now(),
            cancel_requested=True,
            error_reason=reason,
            error_type="Cancelled",
        )

    def request_cancel(self, job_id: str) -> bool:
        with self._write, self.engine.begin() as conn:
            res = conn.execute(
                jobs.update()
                .where(jobs.c.id == job_id, jobs.c.state.in_(["running", "queued"]))
                .values(cancel_requested=True, updated_at=_now())
            )
            return res.rowcount == 1

    def interrupt(self, job_id: str, reason: str) -> bool:
        return self._transition(
            job_id,
            "interrupted",
            ["running"],
            reason,
            finished_at=_now(),
            error_reason=reason,
            error_type="Interrupted",
        )

    def recover(self, reason: str) -> tuple[list[str], list[JobRecord]]:
        """Start-up: mark running jobs interrupted; return (interrupted ids, queued jobs)."""
        with self.engine.connect() as conn:
            running = [
                r.id for r in conn.execute(sa.select(jobs.c.id).where(jobs.c.state == "running"))
            ]
        done = [j for j in running if self.interrupt(j, reason)]
        return done, self.list_by_state(["queued"])

    # ------------------------------------------------------------------ reads
    def get(self, job_id: str) -> JobRecord | None:
        with self.engine.connect() as conn:
            row = conn.execute(sa.select(jobs).where(jobs.c.id == job_id)).first()
        return JobRecord.from_row(row) if row is not None else None

    def list_by_state(self, states: list[str]) -> list[JobRecord]:
        with self.engine.connect() as conn:
            rows = conn.execute(
                sa.select(jobs).where(jobs.c.state.in_(states)).order_by(jobs.c.created_at)
            ).all()
        return [JobRecord.from_row(r) for r in rows]

    def list(
        self,
        limit: int,
        offset: int,
        state: str | None = None,
        kind: str | None = None,
        owner: str | None = None,
    ) -> tuple[list[JobRecord], int]:
        """One page of jobs, newest first, and the total; ``owner``: only that user's."""
        cond = []
        if owner is not None:
            cond.append(jobs.c.owner == owner)
        if state is not None:
            cond.append(jobs.c.state == state)
        if kind is not None:
            cond.append(jobs.c.kind == kind)
        with self.engine.connect() as conn:
            total = conn.execute(sa.select(sa.func.count()).select_from(jobs).where(*cond)).scalar()
            rows = conn.execute(
                sa.select(jobs)
                .where(*cond)
                .order_by(jobs.c.created_at.desc(), jobs.c.id)
                .limit(limit)
                .offset(offset)
            ).all()
        return [JobRecord.from_row(r) for r in rows], int(total or 0)

    def count_active(self, owner: str | None = None) -> int:
        """Queued and running jobs (``owner``: only that user's)."""
        cond = [jobs.c.state.in_(["queued", "running"])]
        if owner is not None:
            cond.append(jobs.c.owner == owner)
        with self.engine.connect() as conn:
            return int(
                conn.execute(sa.select(sa.func.count()).select_from(jobs).where(*cond)).scalar()
                or 0
            )

    def get_result_text(self, job_id: str) -> str | None:
        with self.engine.connect() as conn:
            return conn.execute(
                sa.select(results.c.result).where(results.c.job_id == job_id)
            ).scalar()

    def get_result(self, job_id: str) -> dict | None:
        text = self.get_result_text(job_id)
        return None if text is None else json.loads(text)

    def events_after(self, job_id: str, seq: int, limit: int = 1000) -> list[EventRecord]:
        with self.engine.connect() as conn:
            rows = conn.execute(
                sa.select(events)
                .where(events.c.job_id == job_id, events.c.seq > seq)
                .order_by(events.c.seq)
                .limit(limit)
            ).all()
        return [
            EventRecord(
                r.job_id, int(r.seq), r.type, r.state, float(r.progress), r.message, as_utc(r.at)
            )
            for r in rows
        ]
