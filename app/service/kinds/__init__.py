"""Built-in job kinds. Each module registers its kind in :data:`app.service.kind_registry.REGISTRY`
when imported:

* :mod:`.sweep` — ``dynamics.sweep.run_sweep``,
* :mod:`.analysis` — ``dynamics.analysis.run_analysis``,
* :mod:`.recommendation` — ``optimizer.recommend``,
* :mod:`.map` — ``dynamics.maps.run_map`` (design-space maps, always a job),
* :mod:`.calibration` — ``optimizer.calibration.calibrate`` (parameter matching, always a job),
* :mod:`.fmu_export` — ``dynamics.fmu.export_fmu`` (FMI 2.0 FMU, always a job).
"""

from __future__ import annotations

import importlib

from ..kind_registry import REGISTRY, KindRegistry

__all__ = ["BUILTIN", "load"]

BUILTIN = (
    "app.service.kinds.sweep",
    "app.service.kinds.analysis",
    "app.service.kinds.recommendation",
    "app.service.kinds.map",
    "app.service.kinds.calibration",
    "app.service.kinds.fmu_export",
)


def load() -> KindRegistry:
    """Import the built-in kind modules (each registers itself if it can); the registry."""
    for name in BUILTIN:
        importlib.import_module(name)
    return REGISTRY
