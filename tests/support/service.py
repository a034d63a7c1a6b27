"""The service in-process for tests: fake job kinds, kind registries and a TestClient.

The fake kinds run the job functions of :mod:`tests.support.jobs` (known behaviour, no numerics),
so the job machinery can be tested without waiting for a computation.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from fastapi.testclient import TestClient
from pydantic import BaseModel, ConfigDict, Field

from app.service import Settings, create_app
from app.service import kinds as builtin_kinds
from app.service.executors import Executor, ThreadExecutor
from app.service.kind_registry import JobKind, KindRegistry
from app.service.kinds import recommendation as rec_kind
from app.service.kinds import sweep as sweep_kind
from tests.support.jobs import (
    FakeRecommendation,
    FakeResult,
    crashing_job,
    failing_job,
    fake_recommend_job,
    slow_job,
    stubborn_job,
)

__all__ = [
    "FakeRequest",
    "builtin",
    "client",
    "fake_kind",
    "fake_kinds",
    "fake_recommendation",
    "registry",
]


class FakeRequest(BaseModel):
    """Request of the fake kinds: steps × dt seconds of work."""

    model_config = ConfigDict(extra="forbid", strict=True)
    steps: int = Field(20, ge=1, le=10_000, description="Work steps (count). Example: 20.")
    dt: float = Field(0.02, ge=0.0, le=1.0, description="Seconds per step (s). Example: 0.02.")
    seconds: float = Field(30.0, ge=0.0, le=120.0, description="Run time (s). Example: 30.")
    reason: str = Field("Newton iteration did not converge", description="Failure text.")


def fake_kind(
    name: str,
    fn: Callable,
    path: str | None = None,
    *,
    sync: bool = False,
) -> JobKind:
    """A kind ``name`` running ``fn`` on a :class:`FakeRequest` at ``path`` (default
    ``/v1/test-<name>``); always a job, or always answered synchronously when ``sync``."""
    return JobKind(
        name=name,
        request_model=FakeRequest,
        run=fn,
        result_schema=FakeResult,
        path=path or f"/v1/test-{name}",
        operation_id=f"create_{name}",
        tag="jobs",
        summary=f"test kind {name}",
        cost=(lambda r: 1) if sync else None,
        sync_max_cost=1 if sync else 0,
    )


def fake_recommendation() -> JobKind:
    """The recommendation route running :func:`tests.support.jobs.fake_recommend_job`."""
    return rec_kind.make_kind(fake_recommend_job, FakeRecommendation)


def registry(*kinds: JobKind, sweep: bool = True) -> KindRegistry:
    """A registry of the real sweep kind (unless ``sweep`` is False) and ``kinds``."""
    return KindRegistry([sweep_kind.KIND, *kinds] if sweep else list(kinds))


def fake_kinds(*extra: JobKind) -> KindRegistry:
    """The test service: the real sweep, a fake recommendation, the fake kinds slow, fail,
    stubborn and crash, and ``extra``."""
    return registry(
        fake_recommendation(),
        fake_kind("slow", slow_job),
        fake_kind("fail", failing_job),
        fake_kind("stubborn", stubborn_job),
        fake_kind("crash", crashing_job),
        *extra,
    )


def builtin() -> KindRegistry:
    """The app's own kinds (what ``shimmy serve`` offers)."""
    return builtin_kinds.load()


@contextmanager
def client(
    tmp_path: Path,
    kinds: KindRegistry | None = None,
    executor: Executor | None = None,
    open_without_users: bool = True,
    **settings,
) -> Iterator[TestClient]:
    """A TestClient of the app with its data in ``tmp_path/data``, ``kinds`` (default
    :func:`fake_kinds`), ``executor`` (default a ThreadExecutor), ``open_without_users``
    (False: locked until a user exists) and ``settings`` (Settings fields)."""
    s = Settings(data_dir=tmp_path / "data", **settings)
    app = create_app(
        s,
        executor=executor or ThreadExecutor(),
        kinds=kinds if kinds is not None else fake_kinds(),
        open_without_users=open_without_users,
    )
    with TestClient(app) as c:
        yield c
