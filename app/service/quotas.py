"""Per-caller limits on submissions, both answered 429 with ``Retry-After``:

* :class:`SubmissionRate`: a token bucket per API key (``rate_per_min`` submissions a minute on
  average, bursts of up to ``burst``); every POST that submits work counts (synchronous
  computations and jobs of every kind, resubmissions), whether or not it is then accepted.
  The local user of single-user mode (no key) is not rate limited;
* :class:`TooManyJobs`: raised by the job manager when a user already has ``max_user_jobs``
  jobs queued or running (the server-wide ``max_pending_jobs`` answers 503).

State is per server process (one service instance per database).
"""

from __future__ import annotations

import math
import threading
import time

__all__ = ["RateLimited", "TooManyJobs", "SubmissionRate"]


class RateLimited(Exception):  # noqa: N818
    """429: the caller's submission rate is exhausted; retry after ``retry_after`` s."""

    def __init__(self, message: str, retry_after: int) -> None:
        super().__init__(message)
        self.retry_after = retry_after


class TooManyJobs(RateLimited):
    """429: the user has as many queued and running jobs as allowed."""


class SubmissionRate:
    """Token buckets, one per key: ``rate_per_min`` (0: no limit) refill, ``burst`` capacity.
    ``clock``: seconds (monotonic), replaceable in tests."""

    def __init__(self, rate_per_min: float, burst: int, clock=time.monotonic) -> None:
        self.rate = float(rate_per_min) / 60.0
        self.burst = max(1, int(burst))
        self.clock = clock
        self._buckets: dict[str, tuple[float, float]] = {}  # key -> (tokens, at)
        self._lock = threading.Lock()

    def take(self, bucket: str | None) -> None:
        """Spend one submission of ``bucket`` (None: unlimited), or raise
        :class:`RateLimited`."""
        if self.rate <= 0 or bucket is None:
            return
        now = self.clock()
        with self._lock:
            tokens, at = self._buckets.get(bucket, (float(self.burst), now))
            tokens = min(float(self.burst), tokens + (now - at) * self.rate)
            if tokens < 1.0:
                self._buckets[bucket] = (tokens, now)
                wait = max(1, math.ceil((1.0 - tokens) / self.rate))
                raise RateLimited(
                    f"too many submissions with this API key: at most {self.rate * 60:g} a "
                    f"minute (bursts of {self.burst}; SHIMMY_RATE_LIMIT_PER_MIN, "
                    f"SHIMMY_RATE_LIMIT_BURST); retry in {wait} s",
                    wait,
                )
            self._buckets[bucket] = (tokens - 1.0, now)
            if len(self._buckets) > 100_000:  # bounded: drop the buckets full again (idle)
                full = [
                    k
                    for k, (t, a) in self._buckets.items()
                    if t + (now - a) * self.rate >= self.burst
                ]
                for k in full:
                    self._buckets.pop(k, None)
