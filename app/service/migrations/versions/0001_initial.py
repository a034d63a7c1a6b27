"""The job store as shimmy created it before migrations existed: jobs, results, events.

Revision ID: 0001
Revises:
Create Date: 2025-01-01

A database made by ``metadata.create_all`` of that version (no ``alembic_version`` table) is
recognised by :func:`app.service.migrate.upgrade` and stamped with this revision first.
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

__all__ = ["revision", "down_revision", "upgrade", "downgrade"]

revision = "0001"
down_revision = None
branch_labels = None
depends_on = None

TZ = sa.DateTime(timezone=True)


def upgrade() -> None:
    op.create_table(
        "shimmy_jobs",
        sa.Column("id", sa.String(32), primary_key=True),
        sa.Column("kind", sa.String(64), nullable=False),
        sa.Column("state", sa.String(16), nullable=False),
        sa.Column("progress", sa.Float, nullable=False),
        sa.Column("request", sa.Text, nullable=False),
        sa.Column("created_at", TZ, nullable=False),
        sa.Column("started_at", TZ),
        sa.Column("finished_at", TZ),
        sa.Column("updated_at", TZ, nullable=False),
        sa.Column("cancel_requested", sa.Boolean, nullable=False),
        sa.Column("error_reason", sa.Text),
        sa.Column("error_type", sa.String(128)),
        sa.Column("resubmitted_from", sa.String(32)),
        sa.Column("resubmitted_as", sa.String(32)),
        sa.Column("event_seq", sa.Integer, nullable=False),
    )
    op.create_index("ix_shimmy_jobs_created_at", "shimmy_jobs", ["created_at"])
    op.create_index("ix_shimmy_jobs_state", "shimmy_jobs", ["state"])
    op.create_table(
        "shimmy_job_events",
        sa.Column("job_id", sa.String(32), sa.ForeignKey("shimmy_jobs.id"), primary_key=True),
        sa.Column("seq", sa.Integer, primary_key=True),
        sa.Column("type", sa.String(16), nullable=False),
        sa.Column("state", sa.String(16), nullable=False),
        sa.Column("progress", sa.Float, nullable=False),
        sa.Column("message", sa.Text),
        sa.Column("at", TZ, nullable=False),
    )
    op.create_table(
        "shimmy_job_results",
        sa.Column("job_id", sa.String(32), sa.ForeignKey("shimmy_jobs.id"), primary_key=True),
        sa.Column("result", sa.Text, nullable=False),
        sa.Column("created_at", TZ, nullable=False),
    )


def downgrade() -> None:
    op.drop_table("shimmy_job_results")
    op.drop_table("shimmy_job_events")
    op.drop_index("ix_shimmy_jobs_state", "shimmy_jobs")
    op.drop_index("ix_shimmy_jobs_created_at", "shimmy_jobs")
    op.drop_table("shimmy_jobs")
