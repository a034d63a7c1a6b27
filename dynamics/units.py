"""Units: SI inside (m/s, rad), km/h and degrees only at the edges.

The one place that holds the edge units and their factors. A value at the edge carries its unit in
its name (``speed_kmh``, ``caster_deg``); ``value_si = value_edge * factor``.
"""

from __future__ import annotations

import math

__all__ = [
    "KMH",
    "DEG",
    "EDGE_UNITS",
    "OUTPUT_EDGE_UNITS",
    "AMPLITUDE_RESOLUTION_DEG",
    "edge_output",
    "fmt_intervals",
    "fmt_amplitude",
    "fmt_edge",
]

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


#: Kingpin amplitudes below this (deg) are numerically zero: the sweep protocol's absolute
#: convergence tolerance (``atol_deg`` of :func:`dynamics.simulate.steady_state`).
AMPLITUDE_RESOLUTION_DEG = 1e-3


def edge_output(unit: str) -> tuple[str, float]:
    """Edge unit and factor for an output's SI unit (rad -> deg, rad/s -> deg/s, else as is)."""
    return OUTPUT_EDGE_UNITS.get(unit, (unit, 1.0))


def fmt_intervals(intervals, unit: str = "km/h", digits: int = 4) -> str:
    """Intervals [[lo, hi], ...] as text for people: "14.51–54.22 km/h, 60–70 km/h" ("none"
    when empty)."""
    parts = [f"{float(a):.{digits}g}–{float(b):.{digits}g} {unit}" for a, b in intervals or []]
    return ", ".join(parts) or "none"


def fmt_amplitude(deg: float | None, resolution: float = AMPLITUDE_RESOLUTION_DEG) -> str:
    """A kingpin amplitude (deg) as text: "0" below the resolution, else 3 significant digits."""
    if deg is None or not math.isfinite(deg):
        return "n/a"
    return "0" if abs(deg) < resolution else f"{deg:.3g}"


def fmt_edge(name: str, value_si: float, unit: str, factor: float, digits: int = 4) -> str:
    """``name = value unit`` in edge terms from an SI value: factor is edge-to-SI
    (``value_edge = value_si / factor``); a dimensionless unit ("-" or "") prints none."""
    u = "" if unit in ("", "-") else f" {unit}"
    return f"{name} = {value_si / factor:.{digits}g}{u}"
