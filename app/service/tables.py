"""The job store's SQL schema: one :class:`sqlalchemy.MetaData` holding every table.

Jobs (``shimmy_jobs``), their results and event log (``shimmy_job_results``,
``shimmy_job_events``), users and their API keys (``shimmy_users``, ``shimmy_api_keys``). This is
the schema at the newest migration (:mod:`app.service.migrate`); a change here needs a new
revision in ``app/service/migrations/versions``.
"""

from __future__ import annotations

from datetime import UTC, datetime

import sqlalchemy as sa

__all__ = ["metadata", "jobs", "results", "events", "users", "api_keys", "as_utc"]

metadata = sa.MetaData()
TZ = sa.DateTime(timezone=True)

jobs = sa.Table(
    "shimmy_jobs",
    metadata,
    sa.Column("id", sa.String(32), primary_key=True),
    sa.Column("kind", sa.String(64), nullable=False),
    sa.Column("state", sa.String(16), nullable=False, index=True),
    sa.Column("progress", sa.Float, nullable=False, default=0.0),
    sa.Column("request", sa.Text, nullable=False),
    sa.Column("created_at", TZ, nullable=False, index=True),
    sa.Column("started_at", TZ),
    sa.Column("finished_at", TZ),
    sa.Column("updated_at", TZ, nullable=False),
    sa.Column("cancel_requested", sa.Boolean, nullable=False, default=False),
    sa.Column("error_reason", sa.Text),
    sa.Column("error_type", sa.String(128)),
    sa.Column("resubmitted_from", sa.String(32)),
    sa.Column("resubmitted_as", sa.String(32)),
    sa.Column("event_seq", sa.Integer, nullable=False, default=0),
    sa.Column("owner", sa.String(64), index=True),
)

results = sa.Table(
    "shimmy_job_results",
    metadata,
    sa.Column("job_id", sa.String(32), sa.ForeignKey("shimmy_jobs.id"), primary_key=True),
    sa.Column("result", sa.Text, nullable=False),
    sa.Column("created_at", TZ, nullable=False),
)

events = sa.Table(
    "shimmy_job_events",
    metadata,
    sa.Column("job_id", sa.String(32), sa.ForeignKey("shimmy_jobs.id"), primary_key=True),
    sa.Column("seq", sa.Integer, primary_key=True),
    sa.Column("type", sa.String(16), nullable=False),
    sa.Column("state", sa.String(16), nullable=False),
    sa.Column("progress", sa.Float, nullable=False),
    sa.Column("message", sa.Text),
    sa.Column("at", TZ, nullable=False),
)

users = sa.Table(
    "shimmy_users",
    metadata,
    sa.Column("name", sa.String(64), primary_key=True),
    sa.Column("role", sa.String(16), nullable=False),
    sa.Column("created_at", TZ, nullable=False),
    sa.Column("revoked_at", TZ),
)

api_keys = sa.Table(
    "shimmy_api_keys",
    metadata,
    sa.Column("id", sa.String(16), primary_key=True),
    sa.Column(
        "user_name", sa.String(64), sa.ForeignKey("shimmy_users.name"), nullable=False, index=True
    ),
    sa.Column("hash", sa.Text, nullable=False),
    sa.Column("created_at", TZ, nullable=False),
    sa.Column("revoked_at", TZ),
)


def as_utc(t: datetime | None) -> datetime | None:
    """A timestamp read from a table as an aware datetime: SQLite returns the stored UTC
    instant without its zone, PostgreSQL with it."""
    if t is None:
        return None
    return t if t.tzinfo is not None else t.replace(tzinfo=UTC)
