"""Users with a role, their API keys (hashed), and the owner of each job.

Revision ID: 0002
Revises: 0001
Create Date: 2025-01-02

Jobs created before this revision have no owner (NULL): with users defined only admins see
them; in single-user mode everybody (the one local user) does.
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

__all__ = ["revision", "down_revision", "upgrade", "downgrade"]

revision = "0002"
down_revision = "0001"
branch_labels = None
depends_on = None

TZ = sa.DateTime(timezone=True)


def upgrade() -> None:
    op.create_table(
        "shimmy_users",
        sa.Column("name", sa.String(64), primary_key=True),
        sa.Column("role", sa.String(16), nullable=False),
        sa.Column("created_at", TZ, nullable=False),
        sa.Column("revoked_at", TZ),
    )
    op.create_table(
        "shimmy_api_keys",
        sa.Column("id", sa.String(16), primary_key=True),
        sa.Column("user_name", sa.String(64), sa.ForeignKey("shimmy_users.name"), nullable=False),
        sa.Column("hash", sa.Text, nullable=False),
        sa.Column("created_at", TZ, nullable=False),
        sa.Column("revoked_at", TZ),
    )
    op.create_index("ix_shimmy_api_keys_user_name", "shimmy_api_keys", ["user_name"])
    op.add_column("shimmy_jobs", sa.Column("owner", sa.String(64)))
    op.create_index("ix_shimmy_jobs_owner", "shimmy_jobs", ["owner"])


def downgrade() -> None:
    op.drop_index("ix_shimmy_jobs_owner", "shimmy_jobs")
    op.drop_column("shimmy_jobs", "owner")  # SQLite >= 3.35 drops a column in place
    op.drop_index("ix_shimmy_api_keys_user_name", "shimmy_api_keys")
    op.drop_table("shimmy_api_keys")
    op.drop_table("shimmy_users")
