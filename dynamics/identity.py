"""Code identity of a process: which shimmy and which model equations it runs.

A Dask worker on another node may have been installed from another revision. Its numbers would
then come from other equations, silently. :func:`identity` names what a process runs (the
installed project version and, per model, a fingerprint of the generated C source that defines
its equations); :func:`identity_mismatch` compares a worker's identity with the client's.
"""

from __future__ import annotations

from collections.abc import Iterable
from functools import cache
from importlib.metadata import PackageNotFoundError, version

from .errors import ModelNotFoundError

__all__ = ["project_version", "identity", "identity_mismatch"]


@cache
def project_version() -> str:
    """Version of the installed ``shimmy`` distribution ("unknown" when it is not installed)."""
    try:
        return version("shimmy")
    except PackageNotFoundError:
        return "unknown"


def identity(models: Iterable[str] = ()) -> dict:
    """``{"version": str, "models": {name: fingerprint}}`` for this process; the fingerprint is
    :func:`dynamics.csim.source_hash` ("missing" for a model this process does not know)."""
    from .csim import source_hash
    from .registry import get_model

    prints = {}
    for name in sorted(set(models)):
        try:
            prints[name] = source_hash(get_model(name))
        except ModelNotFoundError:
            prints[name] = "missing"
    return {"version": project_version(), "models": prints}


def identity_mismatch(client: dict, worker: dict) -> str | None:
    """How a worker's :func:`identity` differs from the client's, in words (None: same code)."""
    wmodels = worker.get("models", {})
    diffs = [
        f"{name} equations {wmodels.get(name, 'missing')} vs {fp}"
        for name, fp in client["models"].items()
        if wmodels.get(name) != fp
    ]
    if worker.get("version") == client["version"] and not diffs:
        return None
    detail = f" ({'; '.join(diffs)})" if diffs else ""
    return (
        f"runs shimmy {worker.get('version', 'unknown')}, this client shimmy "
        f"{client['version']}{detail}: install the same revision on every node"
    )
