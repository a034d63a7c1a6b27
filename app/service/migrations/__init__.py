"""Alembic migrations of the job store (SQLite and PostgreSQL).

``versions/`` holds one file per schema revision; :mod:`app.service.migrate` runs them at
start-up (:func:`app.service.preflight.check_store`) and for ``shimmy db upgrade``. A new
revision: ``alembic -c app/service/migrations/alembic.ini revision -m "what and why"`` (with
``SHIMMY_ALEMBIC_URL`` pointing at a database at head for ``--autogenerate``), then review it.
"""

__all__: list[str] = []
