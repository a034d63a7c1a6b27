"""Pydantic models of the HTTP edge, by what they describe.

* :mod:`.common`: model configs, component names, units as schema data (``x-unit``), errors;
* :mod:`.requests`: request bodies generated from the models' parameter specs;
* :mod:`.jobs`: job status, pages, events and the job result union;
* :mod:`.catalogue`: the model catalogue and the work limits (``GET /v1/models``);
* :mod:`.health`: liveness and readiness (``GET /healthz``).

Result models are derived from the result dataclasses of the numerics (``SweepReport``); their
field descriptions and units are in :mod:`app.service.field_docs`. The public names of the
submodules are re-exported here.
"""

from .catalogue import Limits, ModelInfo, ModelList, ParameterInfo
from .common import (
    DEG_UNIT,
    KMH_UNIT,
    OUT,
    STRICT,
    X_UNIT,
    ErrorResponse,
    FieldError,
    ValidationErrorResponse,
    camel,
    edge_unit,
    unit_extra,
)
from .health import ExecutorInfo, Health, SyncInfo
from .jobs import JobError, JobEvent, JobLinks, JobPage, JobStateLit, JobStatus, job_result_type
from .requests import (
    EXCITATION_MAX_DEG,
    MAX_CASES,
    MAX_EXCITATIONS,
    MIN_STEP_KMH,
    SPEED_MAX_KMH,
    SpeedRange,
    cases_cap,
    common_fields,
    count_speeds,
    dump_request,
    excitations_field,
    mu_type,
    parameters_model,
    request_union,
    resolve,
    speeds_field,
    speeds_of,
)

__all__ = [
    "MAX_CASES",
    "SPEED_MAX_KMH",
    "EXCITATION_MAX_DEG",
    "MAX_EXCITATIONS",
    "MIN_STEP_KMH",
    "SpeedRange",
    "parameters_model",
    "request_union",
    "common_fields",
    "speeds_field",
    "excitations_field",
    "speeds_of",
    "count_speeds",
    "cases_cap",
    "mu_type",
    "resolve",
    "dump_request",
    "STRICT",
    "OUT",
    "X_UNIT",
    "KMH_UNIT",
    "DEG_UNIT",
    "camel",
    "edge_unit",
    "unit_extra",
    "ErrorResponse",
    "FieldError",
    "ValidationErrorResponse",
    "JobStateLit",
    "JobError",
    "JobLinks",
    "JobStatus",
    "JobPage",
    "JobEvent",
    "job_result_type",
    "ParameterInfo",
    "ModelInfo",
    "ModelList",
    "Limits",
    "ExecutorInfo",
    "SyncInfo",
    "Health",
]
