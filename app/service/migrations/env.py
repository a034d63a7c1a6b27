"""Alembic environment: migrations run on the connection that :mod:`app.service.migrate` hands
over (``config.attributes["connection"]``, already inside its transaction); for developers'
``alembic`` commands, on ``SHIMMY_ALEMBIC_URL``."""

from __future__ import annotations

import os

import sqlalchemy as sa
from alembic import context

from app.service.migrate import target_metadata

__all__: list[str] = []


def _run(connection: sa.Connection) -> None:
    context.configure(
        connection=connection,
        target_metadata=target_metadata(),
        render_as_batch=True,  # SQLite: ALTER TABLE through table copies where needed
        compare_type=True,
    )
    with context.begin_transaction():
        context.run_migrations()


conn = context.config.attributes.get("connection")
if conn is not None:
    _run(conn)
else:  # pragma: no cover - developers' alembic command line
    engine = sa.create_engine(os.environ.get("SHIMMY_ALEMBIC_URL", "sqlite:///data/shimmy.db"))
    with engine.begin() as c:
        _run(c)
