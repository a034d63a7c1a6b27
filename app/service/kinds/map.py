"""Job kind "map": a design-space map (dynamics.maps.run_map), always a job.

The map's chunks of ensemble cases run on :func:`dynamics.runners.get_runner`: in the job's
worker process by default, or on a Dask cluster when ``DASK_SCHEDULER_ADDRESS`` is set (nothing
else changes). The result is compact: a small summary plus the arrays as a compressed ``.npz``
archive, base64-encoded (``numpy.load(io.BytesIO(base64.b64decode(npz_base64)))``).
"""

from __future__ import annotations

import base64
import math
from dataclasses import asdict, dataclass
from typing import Annotated, Any

from pydantic import BaseModel, Field, TypeAdapter, create_model, field_validator

from app.ranges import parse_range
from dynamics.described import described
from dynamics.maps import MapSummary
from dynamics.runners import RunnerInfo
from dynamics.sweep import MAX_CASES, SPEED_MAX_KMH

from ..kind_registry import CancelCheck, JobKind, ProgressCallback, cancellable, register_kind
from ..schemas import (
    KMH_UNIT,
    STRICT,
    camel,
    excitations_field,
    name_choice,
    param_names,
    request_union,
    resolve,
    speeds_of,
    unit_extra,
)

__all__ = ["MapRequest", "MapResult", "run", "cost", "KIND"]

#: Work cap of one map request (cases = x × y × speeds × excitations).
MAX_MAP_CASES = 5 * MAX_CASES
MAX_AXIS_POINTS = 200


@dataclass
class MapResult:
    """Map job result: the summary and the arrays (max_amplitude_deg, amplitude_difference_deg,
    coexistence; shape (axles, len(y), len(x))) as a base64 compressed .npz archive, and where
    the chunks ran."""

    summary: MapSummary = described("Small summary of the map.")
    npz_base64: str = described(
        "Compressed .npz archive (max_amplitude_deg, amplitude_difference_deg, coexistence; "
        "shape (axles, len(y), len(x)); x, y), base64.",
        example="UEsDBBQAAAAIA...",
    )
    runner: RunnerInfo | None = described(
        "Where the chunks ran (Dask cluster or the job's worker process) and, when a configured "
        "cluster was not used, why.",
        default=None,
    )


class _AxisBase(BaseModel):
    """One map axis: an inclusive grid lo, lo+step, ..., <= hi in the name's edge unit."""

    model_config = STRICT
    lo: float = Field(allow_inf_nan=False, description="First value, edge unit.", examples=[0.5])
    hi: float = Field(allow_inf_nan=False, description="Last value (inclusive).", examples=[4.0])
    step: float = Field(gt=0, allow_inf_nan=False, description="Grid step.", examples=[0.5])

    def values(self) -> list[float]:
        return parse_range(f"{self.lo}:{self.hi}:{self.step}", self.name)  # type: ignore[attr-defined]


def _axis_model(model) -> type[BaseModel]:
    """Per-model axis schema (its own name, so generated clients get one class per model)."""
    names = param_names(
        model, mu="road adhesion μ of every wheel (dimensionless)", speed_kmh="speed (km/h)"
    )
    name_field = (
        name_choice(names),
        Field(
            description=(  # type: ignore[valid-type]
                "Parameter edge name (unit as in GET /v1/models), 'mu' (all wheels) or "
                "'speed_kmh' (km/h)."
            ),
            examples=["caster_deg"],
        ),
    )
    return create_model(f"{camel(model.name)}MapAxis", __base__=_AxisBase, name=name_field)


def _fields(model) -> dict[str, Any]:
    axis = _axis_model(model)
    return {
        "x": (axis, Field(description="x axis of the map.", examples=["caster_deg 0.5:4:0.5"])),
        "y": (axis, Field(description="y axis of the map.", examples=["mu 0.4:0.8:0.1"])),
        "speeds_kmh": (
            Annotated[
                list[Annotated[float, Field(ge=0, le=SPEED_MAX_KMH, allow_inf_nan=False)]],
                Field(max_length=50),
            ],
            Field(
                default=[],
                description=("Speed(s) of every grid point when no axis is the speed."),
                examples=[[65.0]],
                json_schema_extra=unit_extra(KMH_UNIT),
            ),
        ),
        "excitations_deg": excitations_field(),
    }


MapRequest: Any = request_union(
    "map",
    _fields,
    "Design-space map: max amplitude, excitation dependence and coexistence over two axes",
    validators={"axis_points": field_validator("x", "y")(lambda cls, v: _axis_points(v))},
)
_ADAPTER: TypeAdapter = TypeAdapter(MapRequest)


def _axis_points(v: Any) -> Any:
    if v.hi < v.lo:
        raise ValueError("hi must be >= lo")
    span = (v.hi - v.lo) / v.step
    n = int(span + 1e-9) + 1 if math.isfinite(span) and span < MAX_AXIS_POINTS else math.inf
    if n > MAX_AXIS_POINTS:
        raise ValueError(f"more than {MAX_AXIS_POINTS} points on one axis")
    return v


def cost(req: Any) -> int:
    """Cases of a map request: x × y × speeds × excitations."""
    nx, ny = len(req.x.values()), len(req.y.values())
    speed_axis = "speed_kmh" in (req.x.name, req.y.name)
    return nx * ny * (1 if speed_axis else max(1, len(req.speeds_kmh))) * len(req.excitations_deg)


def check(req: Any) -> None:
    """Reject what the schema cannot express: same axes, missing speed, work cap."""
    from dynamics import ParameterError

    resolve(req)
    if req.x.name == req.y.name:
        raise ParameterError("y.name", "the two axes must differ")
    if "speed_kmh" not in (req.x.name, req.y.name) and not req.speeds_kmh:
        raise ParameterError("speeds_kmh", "give a speed (or make speed_kmh an axis)")
    if cost(req) > MAX_MAP_CASES:
        raise ParameterError("x", f"{cost(req)} cases exceed the cap of {MAX_MAP_CASES}")


def run(request: dict, progress: ProgressCallback, cancel_check: CancelCheck) -> dict:
    """Job function: validated request dict -> MapResult as a dict."""
    from dynamics.maps import MapAxis, run_map
    from dynamics.runners import describe, get_runner

    req = _ADAPTER.validate_python(request)
    check(req)
    model, ps, mu = resolve(req)
    ps = model.with_adhesion(ps, mu)
    # Dask when DASK_SCHEDULER_ADDRESS names a healthy cluster; otherwise (none configured, or
    # unreachable, without workers, other code) in the job's worker process, where the C
    # kernel's threads use the cores: the result says which and why (failover policy)
    runner = get_runner("inline", fallback=True)
    try:
        x, y = MapAxis(req.x.name, req.x.values()), MapAxis(req.y.name, req.y.values())
        rep = run_map(
            model,
            ps,
            x,
            y,
            speeds_of(req.speeds_kmh),
            req.excitations_deg,
            runner=runner,
            progress=cancellable(progress, cancel_check),
            cancel=cancel_check,
        )
    finally:
        runner.close()
    return {
        "summary": rep.summary(),
        "npz_base64": base64.b64encode(rep.to_npz()).decode(),
        "runner": asdict(describe(runner)),
    }


KIND = register_kind(
    JobKind(
        name="map",
        request_model=MapRequest,
        run=run,
        result_schema=MapResult,
        path="/v1/maps",
        operation_id="create_map",
        tag="maps",
        summary="Design-space map of amplitude and coexistence (always a job)",
        description=(
            "A parameter map (e.g. caster × μ at a speed, or caster × speed) of the max kingpin "
            "amplitude (deg), the amplitude difference between excitations (deg) and coexisting "
            "attractors, per axle. Chunks go to a Dask cluster when DASK_SCHEDULER_ADDRESS names "
            "a healthy one, else they run in the job's worker process (the result's runner says "
            "which). "
            f"Work cap: {MAX_MAP_CASES} cases. Result: a summary and a compressed .npz archive."
        ),
        cost=None,
        sync_max_cost=0,
        cost_unit="cases",
        check=check,
    )
)
