"""Property-based API testing with schemathesis against the in-process app (ASGI).

Bounded and reproducible: fixed Hypothesis seed, a few dozen examples per operation. Jobs go to
an executor that fails them at once (the numerics are not what is tested here; no CPU is spent
on random grids); sweeps of at most 2 cases run synchronously for real.
"""

from __future__ import annotations

import tempfile

import pytest

schemathesis = pytest.importorskip("schemathesis")
from hypothesis import HealthCheck, seed, settings  # noqa: E402

from app.service import Settings, create_app  # noqa: E402
from app.service.executors import Executor, JobSink, Task  # noqa: E402


class FailFastExecutor(Executor):
    """Fails every job on submission (injected like an httpx transport)."""

    name = "fail-fast"

    def start(self, sink: JobSink) -> None:
        self.sink = sink

    def submit(self, task: Task) -> None:
        self.sink.job_started(task.job_id)
        self.sink.job_failed(task.job_id, "not run in this test", "TestExecutor")

    def cancel(self, job_id: str) -> None:
        self.sink.job_cancelled(job_id)

    def shutdown(self) -> list[str]:
        return []


_DATA = tempfile.mkdtemp(prefix="shimmy-schemathesis-")
app = create_app(
    Settings(data_dir=_DATA, sync_limits={"sweep": 2, "analysis": 0}, max_pending_jobs=10**6),
    executor=FailFastExecutor(),
)
schema = schemathesis.openapi.from_asgi("/openapi.json", app)


@schema.parametrize()
@seed(20241214)
@settings(max_examples=15, deadline=None, derandomize=False,
          suppress_health_check=list(HealthCheck))  # fmt: skip
def test_api_conforms_to_its_schema(case):
    # positive_data_acceptance is left out: cross-field rules that JSON Schema cannot state
    # (speed grid hi >= lo, speeds × excitations <= cap, mu case lengths) rightly answer 422
    # for some schema-valid bodies. Every other default check applies (no 5xx, documented
    # status codes, headers and content types, response bodies valid against their schemas,
    # schema-invalid data rejected).
    case.call_and_validate(excluded_checks=[schemathesis.checks.positive_data_acceptance])
