"""Protocol metrics: where excitations end on different attractors, as speed intervals.

Used by the sweep protocol, the stability report's equilibrium curve and the optimizer.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["COEX_ABS_DEG", "COEX_REL", "intervals_from_mask", "protocol_coexistence"]

#: Two excitations end on different attractors when amplitudes differ by more than
#: max(COEX_ABS_DEG, COEX_REL * larger amplitude).
COEX_ABS_DEG = 0.05
COEX_REL = 0.05


def intervals_from_mask(speeds: Sequence[float], mask: Sequence[bool]) -> list[list[float]]:
    """Contiguous runs of True over a speed grid → [[first, last], ...] (grid values)."""
    out: list[list[float]] = []
    start = None
    for i, m in enumerate(mask):
        if m and start is None:
            start = i
        if (not m or i == len(mask) - 1) and start is not None:
            end = i if m else i - 1
            out.append([float(speeds[start]), float(speeds[end])])
            start = None
    return out


def protocol_coexistence(amp_deg: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Per speed: do the excitations end on different attractors?

    amp_deg: (n_speeds, n_exc, n_wheels) amplitudes (deg) of one axle; valid: same shape[:2].
    Returns (n_speeds,) bool: some pair of valid excitations differs in some wheel by more than
    max(COEX_ABS_DEG, COEX_REL × larger).
    """
    ns, ne, _ = amp_deg.shape
    flag = np.zeros(ns, dtype=bool)
    for a in range(ne):
        for b in range(a + 1, ne):
            both = valid[:, a] & valid[:, b]
            big = np.maximum(amp_deg[:, a], amp_deg[:, b])
            diff = np.abs(amp_deg[:, a] - amp_deg[:, b])
            flag |= both & np.any(diff > np.maximum(COEX_ABS_DEG, COEX_REL * big), axis=1)
    return flag
