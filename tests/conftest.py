"""Shared fixtures and the test tiers.

Each directory is a tier with a marker of its own, so ``pytest -m dynamics`` or ``pytest
tests/dynamics`` runs the numerics alone: ``dynamics``, ``optimizer``, ``service`` (in-process
app), ``web`` (the form's server side), ``report`` (the design-review report) and ``system``
(subprocess servers, browser, PostgreSQL, clusters). Test doubles and the shared helpers
(polling, the in-process service) live in ``tests/support``. Numerics use the compiled simulator;
SHIMMY_THREADS may limit its threads.

Under CI (``CI=true``) a skipped test fails the run unless ``tests/skip_allowlist.txt`` allows
it and says why (:mod:`tests.support.skip_policy`).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from dynamics import get_model

pytest_plugins = ["tests.support.skip_policy"]

TIERS = ("dynamics", "optimizer", "service", "web", "report", "system")
_ROOT = Path(__file__).resolve().parent


def pytest_collection_modifyitems(config, items):
    for item in items:
        rel = Path(str(item.path)).resolve().relative_to(_ROOT)
        if rel.parts and rel.parts[0] in TIERS:
            item.add_marker(getattr(pytest.mark, rel.parts[0]))
    if hasattr(config, "workerinput"):  # pytest-xdist worker: slow modules first
        _slow_modules_first(items)


def _slow_modules_first(items) -> None:
    """Stable reorder: modules with a ``slow`` test start first, each module kept whole and in
    order. With ``--dist loadscope --no-loadscope-reorder`` (./scripts/test) the longest work
    then starts at once instead of ending the run on one busy process."""
    slow = {item.path for item in items if item.get_closest_marker("slow")}
    items.sort(key=lambda item: item.path not in slow)


@pytest.fixture(scope="session")
def dual():
    return get_model("dual_axle_9dof")
