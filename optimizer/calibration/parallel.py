"""The Sobol multistart on a chunk runner (a Dask cluster): one task per start.

Each task rebuilds the residual problem from picklable pieces (the model's registered name,
the parameter set, the data, the fit space, the settings) in the worker and runs one
least-squares fit from its start to convergence. Unlike the in-process multistart
(:func:`.solver.fit_multistart`), a start does not stop when it reaches the optimum of an
earlier one (the starts run at the same time), so every run is "converged", "evaluation_limit"
or "failed"; the best optimum and best_share are computed the same way.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from dynamics.params import ParamSet
from dynamics.registry import get_model
from dynamics.runners import ChunkRunner

from .data import CalibrationData
from .residuals import Problem
from .settings import CalibrationSettings
from .solver import Multistart, StartRun, run_start, start_points, summarise
from .space import FitSpace

__all__ = ["StartTask", "fit_multistart_on"]


@dataclass(frozen=True)
class StartTask:
    """One start of the multistart, as a runner task: θ start (k,) and the problem's pieces."""

    model: str
    ps: ParamSet
    data: CalibrationData
    space: FitSpace
    settings: CalibrationSettings
    theta0: np.ndarray


def _run_task(task: StartTask) -> StartRun:
    problem = Problem(get_model(task.model), task.ps, task.data, task.space, task.settings)
    return run_start(problem, task.theta0, task.settings)


def fit_multistart_on(
    runner: ChunkRunner,
    problem: Problem,
    settings: CalibrationSettings,
    progress: Callable[[float], None] | None = None,
    cancel: Callable[[], bool] | None = None,
) -> Multistart:
    """Every start of :func:`.solver.start_points` as one task of ``runner.map``."""
    tasks = [
        StartTask(problem.model.name, problem.ps, problem.data, problem.space, settings, th0)
        for th0 in start_points(problem, settings)
    ]
    runs = runner.map(_run_task, tasks, progress=progress, cancel=cancel)
    return summarise(list(runs), settings.best_share_rtol)
