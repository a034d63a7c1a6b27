"""Wall time per stage of a recommendation, with progress reported at each stage's end."""

from __future__ import annotations

import time
from collections.abc import Callable

__all__ = ["StageClock"]


class StageClock:
    """``lap(name, fraction[, phase])`` adds the seconds since the previous lap to
    ``seconds[name]`` and reports ``fraction`` (0..1) to ``progress``, with the text of the
    phase that starts now when given (``progress(fraction, phase)``)."""

    def __init__(self, progress: Callable[..., None]) -> None:
        self.seconds: dict[str, float] = {}
        self._progress = progress
        self._t = time.perf_counter()

    def lap(self, name: str, fraction: float, phase: str | None = None) -> None:
        now = time.perf_counter()
        self.seconds[name] = self.seconds.get(name, 0.0) + now - self._t
        self._t = now
        if phase is None:
            self._progress(fraction)
        else:
            self._progress(fraction, phase)
