"""Schema revisions of the job store, oldest first (``0001_initial`` is the schema that
shimmy created with ``metadata.create_all`` before migrations existed)."""

__all__: list[str] = []
