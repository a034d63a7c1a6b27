"""Job kind "analysis": the stability report (dynamics.analysis.run_analysis).

Wraps ``run_analysis(model, ps, speeds_kmh, mu=None, fold_params=(), progress=None) ->
AnalysisReport`` (a dataclass with ``to_dict()``, the result schema). Cost: continuations
(1 + one per fold curve); reports without fold curves answer synchronously.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import Field, TypeAdapter, field_validator

from dynamics.analysis import AnalysisReport, run_analysis

from ..kind_registry import CancelCheck, JobKind, ProgressCallback, cancellable, register_kind
from ..schemas import (
    count_speeds,
    name_choice,
    param_names,
    request_union,
    resolve,
    speeds_field,
    speeds_of,
)

__all__ = ["AnalysisRequest", "run", "cost", "check", "make_kind", "SYNC_MAX_CONTINUATIONS"]

#: Default sync/async line for analyses, in continuations: the report itself is one (about
#: 2–3 s on one core for the dual-axle model), each fold_params entry adds one. Reports without
#: fold curves answer synchronously; SHIMMY_SYNC_LIMITS=analysis=N overrides per deployment.
SYNC_MAX_CONTINUATIONS = 1
MAX_SPEEDS = 2000
MAX_FOLD_PARAMS = 3


def _fields(model) -> dict[str, Any]:
    names = param_names(model, mu="road adhesion μ of every wheel (dimensionless)")
    return {
        "speeds_kmh": speeds_field(
            f"the analysis: the report covers [min, max]; the list also sets the grid of the "
            f"equilibrium curves (2 to {MAX_SPEEDS} speeds)"
        ),
        "fold_params": (
            Annotated[list[name_choice(names)], Field(max_length=MAX_FOLD_PARAMS)],  # type: ignore[misc]
            Field(
                default=[],
                description=(
                    "Parameters (edge names, or 'mu') whose two-parameter fold curves (speed, "
                    f"parameter) to add, at most {MAX_FOLD_PARAMS}; each adds a continuation."
                ),
                examples=[["caster_deg"]],
            ),
        ),
    }


def _speed_count(cls, v: Any) -> Any:
    n = count_speeds(v)
    if not 2 <= n <= MAX_SPEEDS:
        raise ValueError(f"give 2 to {MAX_SPEEDS} speeds, got {n}")
    return v


AnalysisRequest: Any = request_union(
    "analysis",
    _fields,
    "Stability analysis: Hopf points, limit-cycle branches, folds, coexistence, trigger",
    validators={"speed_count": field_validator("speeds_kmh")(_speed_count)},
)
_ADAPTER: TypeAdapter = TypeAdapter(AnalysisRequest)


def run(request: dict, progress: ProgressCallback, cancel_check: CancelCheck) -> dict:
    """Job function: validated request dict -> ``AnalysisReport.to_dict()``."""
    req = _ADAPTER.validate_python(request)
    model, ps, mu = resolve(req)
    kw: dict[str, Any] = {"mu": mu, "progress": cancellable(progress, cancel_check)}
    if req.fold_params:
        kw["fold_params"] = list(req.fold_params)
    rep = run_analysis(model, ps, speeds_of(req.speeds_kmh), **kw)
    return rep.to_dict()


def cost(req: Any) -> int:
    """Continuations: 1 for the report + 1 per fold curve."""
    return 1 + len(req.fold_params)


def check(req: Any) -> None:
    resolve(req)


def make_kind(run=run, result_schema: Any = AnalysisReport) -> JobKind:
    """The analysis kind (tests pass a fake run function and result schema)."""
    return JobKind(
        name="analysis",
        request_model=AnalysisRequest,
        run=run,
        result_schema=result_schema,
        path="/v1/analyses",
        operation_id="create_analysis",
        tag="analyses",
        summary="Stability report: Hopf points, cycle branches, folds, coexistence, trigger",
        description=(
            "Bifurcation analysis of the model over a speed range (km/h): Hopf points, "
            "limit-cycle branches and their folds, intervals where several attractors coexist "
            "and the trigger threshold (deg) of the large cycle."
        ),
        cost=cost,
        sync_max_cost=SYNC_MAX_CONTINUATIONS,
        cost_unit="continuation (1 + one per fold_params entry)",
        check=check,
    )


KIND = register_kind(make_kind())
