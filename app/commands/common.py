"""What the subcommands share: their common options (model, preset, adhesion, overrides, JSON,
progress), the parsers of ``--set`` and ``--mu``, and the progress bar."""

from __future__ import annotations

import argparse
import sys
import threading

from dynamics import ParameterError
from dynamics.registry import DEFAULT_MODEL

__all__ = ["add_common_options", "parse_overrides", "parse_mu", "Progress"]


def add_common_options(p: argparse.ArgumentParser) -> None:
    """Add the options every computing subcommand takes."""
    p.add_argument("--model", default=DEFAULT_MODEL, help="model name (see: shimmy models)")
    p.add_argument(
        "--preset", help="named parameter set of the model (see: shimmy models -v), before --set"
    )
    p.add_argument("--mu", help="road adhesion: one value for all wheels or one per wheel")
    p.add_argument(
        "--set",
        action="append",
        metavar="NAME=VALUE",
        help="override a parameter (edge name and unit, e.g. caster_deg=2)",
    )
    p.add_argument("--tyre", metavar="FILE.tir", help="tyre property file (see: shimmy tyre)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--progress",
        dest="progress",
        action="store_true",
        default=None,
        help="always show the progress bar on stderr",
    )
    g.add_argument("--no-progress", dest="progress", action="store_false")


def parse_overrides(items: list[str] | None) -> dict[str, float]:
    """``--set NAME=VALUE`` items as {edge name: value} (edge units)."""
    out: dict[str, float] = {}
    for item in items or []:
        if "=" not in item:
            raise ParameterError(item, "use NAME=VALUE (e.g. caster_deg=2.0)")
        name, value = item.split("=", 1)
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ParameterError(name.strip(), f"not a number: {value!r}") from None
    return out


def parse_mu(text: str | None) -> list[float] | None:
    """``--mu`` as a list of adhesion coefficients (one, or one per wheel); None if absent."""
    if text is None:
        return None
    try:
        return [float(t) for t in text.split(",")]
    except ValueError:
        raise ParameterError("mu", f"not a number list: {text!r}") from None


class Progress:
    """tqdm bar on stderr (auto-disabled when stderr is not a terminal): the phase (what is
    being done), percent, elapsed and estimated time left; redrawn every second by a
    background thread so the elapsed time never stops while a long step runs."""

    def __init__(self, desc: str, enabled: bool | None = None, refresh_s: float = 1.0) -> None:
        from tqdm import tqdm

        disable = None if enabled is None else not enabled
        fmt = "{desc}: {percentage:3.0f}%|{bar}| [{elapsed} elapsed, {remaining} left]"
        self._bar = tqdm(total=100, desc=desc, file=sys.stderr, disable=disable, bar_format=fmt)
        self._desc = desc
        self._last = 0.0
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread = None
        if not self._bar.disable:
            self._thread = threading.Thread(target=self._tick, args=(refresh_s,), daemon=True)
            self._thread.start()

    def _tick(self, every: float) -> None:
        while not self._stop.wait(every):
            with self._lock:
                self._bar.refresh()

    def __call__(self, fraction: float, phase: str | None = None) -> None:
        pct = max(0.0, min(100.0, 100.0 * fraction))
        with self._lock:
            if phase:
                self._bar.set_description_str(f"{self._desc}: {phase}", refresh=False)
            self._bar.update(pct - self._last)
            self._last = pct

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        self._bar.close()
