"""Units: SI inside (m/s, rad), km/h and degrees only at the edges.

The one place that holds the edge units and their factors. A value at the edge carries its unit in
its name (``speed_kmh``, ``caster_deg``); ``value_si = value_edge * factor``.
"""

from __future__ import annotations

import math

__all__ = ["KMH", "DEG", "EDGE_UNITS", "OUTPUT_EDGE_UNITS", "edge_output"]

#: km/h -> m/s factor: v_ms = v_kmh * KMH.
KMH = 1.0 / 3.6
#: deg -> rad factor: a_rad = a_deg * DEG.
DEG = math.pi / 180.0

#: Edge unit of a parameter -> (SI unit, factor to SI).
EDGE_UNITS: dict[str, tuple[str, float]] = {"deg": ("rad", DEG)}

#: SI unit of a recorded output -> (edge unit, factor from SI to the edge unit).
OUTPUT_EDGE_UNITS: dict[str, tuple[str, float]] = {
    "rad": ("deg", 180.0 / math.pi),
    "rad/s": ("deg/s", 180.0 / math.pi),
}


def edge_output(unit: str) -> tuple[str, float]:
    """Edge unit and factor for an output's SI unit (rad -> deg, rad/s -> deg/s, else as is)."""
    return OUTPUT_EDGE_UNITS.get(unit, (unit, 1.0))
