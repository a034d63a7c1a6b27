"""Parsing of ranges a user types, in edge units: "lo:hi:step", "lo:hi" or "a,b,c"."""

from __future__ import annotations

import math

from dynamics.errors import ParameterError

__all__ = ["parse_range"]


def parse_range(text: str, name: str = "speeds") -> list[float]:
    """Parse "lo:hi:step" (inclusive), "lo:hi" (step 1) or "a,b,c" into a list of floats.

    Raises :class:`~dynamics.errors.ParameterError` naming ``name`` when the text is not a range.
    """
    try:
        if ":" in text:
            parts = [float(t) for t in text.split(":")]
            if len(parts) == 2:
                parts.append(1.0)
            lo, hi, step = parts
            if step <= 0 or hi < lo:
                raise ValueError
            n = int(math.floor((hi - lo) / step + 1e-9)) + 1
            vals = [round(lo + k * step, 10) for k in range(n)]
        else:
            vals = [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise ParameterError(name, f"cannot parse {text!r}: use lo:hi:step or a,b,c") from None
    if not vals or not all(math.isfinite(v) for v in vals):
        raise ParameterError(name, f"no finite values in {text!r}")
    return vals
