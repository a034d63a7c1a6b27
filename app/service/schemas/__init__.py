"""Pydantic models of the HTTP edge, by what they describe.

* :mod:`.common`: model configs, component names, units as schema data (``x-unit``), errors;
* :mod:`.requests`: request bodies generated from the models' parameter specs;
* :mod:`.jobs`: job status, pages, events and the job result union;
* :mod:`.catalogue`: the model catalogue and the work limits (``GET /v1/models``);
* :mod:`.health`: liveness and readiness (``GET /healthz``).

Result models are the result dataclasses of the numerics (``SweepReport``); each field carries
its description, unit and example (:mod:`dynamics.described`), published by :mod:`.results`.
The public names of the submodules (but :mod:`.results`) are re-exported here.
"""

# Re-exports: the public names of the submodules (each module's __all__).
from . import catalogue, common, health, jobs, requests
from .catalogue import *  # noqa: F403
from .common import *  # noqa: F403
from .health import *  # noqa: F403
from .jobs import *  # noqa: F403
from .requests import *  # noqa: F403

__all__ = [*requests.__all__, *common.__all__, *jobs.__all__, *catalogue.__all__, *health.__all__]
