"""Job kind "sweep": the papers' speed-sweep protocol (dynamics.sweep.run_sweep).

Result schema: :class:`dynamics.sweep.SweepReport` itself (the CLI prints the same
``report.to_dict()``). Cost: cases = speeds × excitations; up to ``SYNC_MAX_CASES`` cases are
answered synchronously.

Per-case wall-time cap: the service binds ``case_max_seconds`` (SHIMMY_CASE_MAX_SECONDS) and
:func:`run` hands it to ``run_sweep(max_seconds=...)`` when ``run_sweep`` accepts that keyword
(``steady_state`` does); a case past the cap is a failed case with its reason.
"""

from __future__ import annotations

from typing import Any

from pydantic import TypeAdapter

from dynamics.sweep import MAX_CASES, SweepReport, run_sweep

from ..kind_registry import CancelCheck, JobKind, ProgressCallback, cancellable, register_kind
from ..schemas import (
    cases_cap,
    count_speeds,
    excitations_field,
    request_union,
    resolve,
    speeds_field,
    speeds_of,
)

__all__ = ["SweepRequest", "run", "cost", "check", "KIND", "SYNC_MAX_CASES"]

#: Default sync/async line: sweeps of at most this many cases answer 200 with the report
#: (about 0.05–0.3 s per case on one core); larger ones are queued as jobs (202).
SYNC_MAX_CASES = 32

SweepRequest: Any = request_union(
    "sweep",
    lambda m: {"excitations_deg": excitations_field(), "speeds_kmh": speeds_field()},
    "Speed sweep: steady kingpin amplitude per speed and initial excitation",
    validators={"cases_cap": cases_cap},
)
_ADAPTER: TypeAdapter = TypeAdapter(SweepRequest)


def run(
    request: dict,
    progress: ProgressCallback,
    cancel_check: CancelCheck,
    *,
    case_max_seconds: float = 0.0,
) -> dict:
    """Job function: validated request dict -> ``SweepReport.to_dict()``."""
    req = _ADAPTER.validate_python(request)
    model, ps, mu = resolve(req)
    kw: dict[str, Any] = {}
    if case_max_seconds > 0:
        kw["max_seconds"] = float(case_max_seconds)
    rep = run_sweep(
        model,
        ps,
        speeds_of(req.speeds_kmh),
        req.excitations_deg,
        mu=mu,
        progress=cancellable(progress, cancel_check),
        **kw,
    )
    return rep.to_dict()


def cost(req: Any) -> int:
    """Cases of a sweep request (speeds × excitations)."""
    return count_speeds(req.speeds_kmh) * len(req.excitations_deg)


def check(req: Any) -> None:
    resolve(req)


KIND = register_kind(
    JobKind(
        name="sweep",
        request_model=SweepRequest,
        run=run,
        run_options=("case_max_seconds",),
        result_schema=SweepReport,
        path="/v1/sweeps",
        operation_id="create_sweep",
        tag="sweeps",
        summary="Run a speed sweep (amplitude vs speed per initial excitation)",
        description=(
            "The papers' speed-sweep protocol: for every speed (km/h) and initial kingpin "
            "excitation (deg) the model runs to its steady state; the report gives the steady "
            "amplitude per wheel (deg), protocol coexistence intervals per axle (km/h) and the "
            f"max swing. Work cap: {MAX_CASES} cases (speeds × excitations) per request."
        ),
        cost=cost,
        sync_max_cost=SYNC_MAX_CASES,
        cost_unit="cases",
        check=check,
    )
)
