"""Job functions with known behaviour, registered by tests as fake kinds (module-level so that
worker processes can import them)."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

from app.service.kind_registry import cancellable
from dynamics.errors import ShimmyError


@dataclass
class FakeResult:
    """Result of the fake job functions."""

    steps: int
    echo: dict


def slow_job(request: dict, progress, cancel_check) -> dict:
    """``request["steps"]`` (default 20) steps of ``request["dt"]`` s each, with progress."""
    steps = int(request.get("steps", 20))
    dt = float(request.get("dt", 0.05))
    cb = cancellable(progress, cancel_check)
    for k in range(steps):
        time.sleep(dt)
        cb((k + 1) / steps)
    return {"steps": steps, "echo": request}


def stubborn_job(request: dict, progress, cancel_check) -> dict:
    """Ignores cancellation (sleeps ``request["seconds"]``): the executor has to stop it."""
    t_end = time.monotonic() + float(request.get("seconds", 60))
    while time.monotonic() < t_end:
        progress(0.5)
        time.sleep(0.05)
    return {"steps": 0, "echo": request}


def failing_job(request: dict, progress, cancel_check) -> dict:
    """A numerical failure: raises a ShimmyError with a reason."""
    progress(0.5)
    raise ShimmyError(request.get("reason", "Newton iteration did not converge"))


def options_job(request: dict, progress, cancel_check, *, case_max_seconds: float = 0.0) -> dict:
    """Echoes the run options the service bound (the per-case wall-time cap)."""
    progress(1.0)
    return {"steps": 0, "echo": {"case_max_seconds": case_max_seconds}}


def crashing_job(request: dict, progress, cancel_check) -> dict:
    """The worker process dies (as a segfault in native code would)."""
    progress(0.1)
    os._exit(3)


@dataclass
class FakeRecommendation:
    """Stand-in for optimizer.result.Recommendation in tests of the recommendation route."""

    mu: list[float]
    status: str
    recommended: dict[str, float]


def fake_recommend_job(request: dict, progress, cancel_check) -> dict:
    """One FakeRecommendation per mu case, with progress; honours cancellation."""
    cases = request["mu_cases"]
    cb = cancellable(progress, cancel_check)
    out = []
    for k, case in enumerate(cases):
        time.sleep(float(request.get("seed", 0)) / 1000.0)
        cb((k + 1) / len(cases))
        mu = [float(case)] if isinstance(case, (int, float)) else [float(c) for c in case]
        out.append({"mu": mu, "status": "ok", "recommended": {"caster_deg": 1.5}})
    return {"recommendations": out}


def fake_analysis_job(request: dict, progress, cancel_check) -> dict:
    """A stability report in three progress steps: the first speed as its only 'Hopf speed'."""
    cb = cancellable(progress, cancel_check)
    for k in range(3):
        cb((k + 1) / 3)
    speeds = request["speeds_kmh"]
    return {
        "model": request["model"],
        "hopf_speeds_kmh": [float(speeds[0])],
        "n_speeds": len(speeds),
    }
