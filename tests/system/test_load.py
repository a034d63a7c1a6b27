"""Short version of bench/load.py: 5 concurrent clients for 10 s on loopback against a real
``shimmy serve`` (started and stopped by the benchmark): 0 errors, 0 lost jobs.

The full run: ``python bench/load.py`` (20 clients, 60 s). The summary is printed as one line
(``load: ...``) at the end of this module.
"""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "bench" / "load.py"


def _load():
    spec = importlib.util.spec_from_file_location("shimmy_bench_load", BENCH)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def test_short_load_has_no_errors_and_loses_no_job(request):
    load = _load()
    out = load.run_load(duration=10.0, clients=5, workers=1, seed=1, drain=60.0)
    tr = request.config.pluginmanager.get_plugin("terminalreporter")
    capman = request.config.pluginmanager.get_plugin("capturemanager")
    keys = (
        "requests",
        "errors",
        "sync_p50_ms",
        "sync_p95_ms",
        "jobs_submitted",
        "jobs_completed",
        "jobs_lost",
        "jobs_unfinished",
        "throttled_by_op",
    )
    line = "load: " + json.dumps({k: out[k] for k in keys})
    if tr is not None and capman is not None:
        with capman.global_and_fixture_disabled():
            tr.write_line("")
            tr.write_line(line)
    assert out["errors"] == 0, out["error_samples"]
    assert out["hung_clients"] == 0
    assert out["jobs_lost"] == 0 and out["jobs_unfinished"] == 0, out
    assert out["jobs_submitted"] > 0 and out["jobs_completed"] == out["jobs_submitted"]
    assert out["jobs_on_server"] == out["jobs_submitted"]  # nothing lost, nothing invented
    assert out["requests"] > 50 and out["sync_p95_ms"] is not None
    assert out["latency"]["sync"]["n"] > 10 and out["server_healthy_after"]


if __name__ == "__main__":  # pragma: no cover
    pytest.main([__file__, "-q"])
