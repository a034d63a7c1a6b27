"""Property-based API testing with schemathesis against the in-process app (ASGI).

Bounded and reproducible: fixed Hypothesis seed, a few dozen examples per operation. Jobs go to
an executor that fails them at once (the numerics are not what is tested here; no CPU is spent
on random grids); sweeps of at most 2 cases run synchronously for real.

Every operation of the schema, every built-in check but positive_data_acceptance. The number of
cases run is counted per operation, recorded as the test property ``schemathesis_cases`` (in
JUnit XML) and printed at the end of the module as one line: ``schemathesis: N cases ...``.

With authentication on: the app has a user, and every case carries that user's API key (a
schemathesis auth provider, so the ``ignored_auth`` check also replays protected operations
without a key and with a wrong one and requires 401). The submission rate limit is off here.
"""

from __future__ import annotations

import tempfile
from collections import Counter

import pytest

schemathesis = pytest.importorskip("schemathesis")
from fastapi.routing import iter_route_contexts  # noqa: E402
from hypothesis import HealthCheck, seed, settings  # noqa: E402

from app.service import Settings, create_app  # noqa: E402
from app.service.executors import Executor, JobSink, Task  # noqa: E402
from app.service.users import Users  # noqa: E402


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
    Settings(
        data_dir=_DATA,
        sync_limits={"sweep": 2, "analysis": 0},
        max_pending_jobs=10**6,
        max_user_jobs=0,
        rate_limit_per_min=0,
    ),
    executor=FailFastExecutor(),
)
KEY = Users(app.state.service.store.engine).add("fuzzer")
schema = schemathesis.openapi.from_asgi("/openapi.json", app)


@schema.auth()
class ApiKey:
    """Every case sends the fuzzer's key (``Authorization: Bearer KEY``)."""

    def get(self, case, ctx):
        return KEY

    def set(self, case, data, ctx):
        case.headers = {**(case.headers or {}), "Authorization": f"Bearer {data}"}


SEED = 20241214
CASES: Counter[str] = Counter()
CHECKS = [
    c
    for c in schemathesis.checks.CHECKS.get_all()
    if not isinstance(c, type) and c is not schemathesis.checks.positive_data_acceptance
]


def test_authentication_is_on():
    """The fuzzed app requires keys: without one a job route answers 401."""
    assert app.state.service.auth.mode() == "keys"
    assert "ignored_auth" in {c.__name__ for c in CHECKS}


@pytest.fixture(scope="module", autouse=True)
def report_cases(request):
    """Print the number of cases run (one line, also without -s) at the end of the module."""
    yield
    total = sum(CASES.values())
    per_op = ", ".join(f"{op}={n}" for op, n in sorted(CASES.items()))
    line = (
        f"schemathesis: {total} cases over {len(CASES)} operations, seed {SEED}, "
        f"{len(CHECKS)} checks: {per_op}"
    )
    tr = request.config.pluginmanager.get_plugin("terminalreporter")
    capman = request.config.pluginmanager.get_plugin("capturemanager")
    if tr is not None and capman is not None:
        with capman.global_and_fixture_disabled():
            tr.write_line("")
            tr.write_line(line)
    else:  # pragma: no cover
        print(line)


def test_schema_covers_every_route():
    """The fuzzed schema has every API operation of the app (nothing hidden from fuzzing)."""
    ops = {o.ok().label for o in schema.get_all_operations()}
    routes = {  # included routers' routes too (FastAPI keeps them behind the router)
        f"{m} {r.path}"
        for r in iter_route_contexts(app.routes)
        if getattr(r, "include_in_schema", False)
        for m in r.methods
        if m != "HEAD"
    }
    assert len(routes) >= 13 and routes <= ops, routes - ops


@schema.parametrize()
@seed(SEED)
@settings(
    max_examples=15, deadline=None, derandomize=False, suppress_health_check=list(HealthCheck)
)
def test_api_conforms_to_its_schema(case, record_property):
    # positive_data_acceptance is left out: cross-field rules that JSON Schema cannot state
    # (speed grid hi >= lo, speeds × excitations <= cap, mu case lengths) rightly answer 422
    # for some schema-valid bodies. Every other default check applies (no 5xx, documented
    # status codes, headers and content types, response bodies valid against their schemas,
    # schema-invalid data rejected).
    CASES[case.operation.label] += 1
    record_property("schemathesis_cases", CASES[case.operation.label])
    case.call_and_validate(checks=CHECKS)
