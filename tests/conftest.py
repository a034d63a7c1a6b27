"""Shared fixtures. Numerics use the compiled simulator; SHIMMY_THREADS may limit threads."""

from __future__ import annotations

import pytest

from dynamics import get_model


@pytest.fixture(scope="session")
def dual():
    return get_model("dual_axle_9dof")
