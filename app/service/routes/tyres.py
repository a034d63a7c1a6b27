"""``POST /v1/tyres/reduction``: a tyre property file reduced at a model's load, without a job.

What ``shimmy tyre`` prints, as JSON: the reduced values, the model parameters they become, what
the model cannot represent, and the file's full MF force beside the reduced law (±10°) for the
form's curve. A request's ``tyre`` object is reduced the same way when a job runs.
"""

from __future__ import annotations

import math

import numpy as np
from fastapi import APIRouter
from pydantic import BaseModel, Field

from dynamics import ModelNotFoundError, ParameterError, get_model
from dynamics.tyres import (
    TirError,
    mf_lateral_force,
    model_load,
    parse_tir,
    reduce_tyre,
    tyre_parameters,
)
from dynamics.units import DEG

from ..deps import SubmitterDep
from ..handlers import FieldProblem, param_problem
from ..responses import E400, E401, E413, E422, E429, V1
from ..schemas.common import OUT, STRICT, unit_extra
from ..schemas.tyre import TyreFile

__all__ = ["router"]

router = APIRouter(prefix=V1, tags=["models"])

#: Slip angles of the returned curve (deg).
SLIP_DEG = np.linspace(-10.0, 10.0, 81)


class TyreReductionRequest(BaseModel):
    """A tyre file and the vehicle whose load it is reduced at."""

    model_config = STRICT
    model: str = Field(description="Model name (see GET /v1/models).", examples=["dual_axle_9dof"])
    preset: str | None = Field(default=None, description="Preset applied first, or null.")
    parameters: dict[str, float] = Field(
        default_factory=dict,
        description="Parameter overrides by edge name in edge units (they may move the load).",
    )
    tyre: TyreFile


class TyreCurve(BaseModel):
    """Lateral force against slip at the reduction's load, in the models' sign convention."""

    model_config = OUT
    slip_deg: list[float] = Field(
        description="Slip angles (deg).", json_schema_extra=unit_extra("deg")
    )
    file_n: list[float] = Field(
        description="The file's full MF force (N): shifts and PEY3.",
        json_schema_extra=unit_extra("N"),
    )
    reduced_n: list[float] = Field(
        description="The reduced law the model uses, μ = 1 (N).", json_schema_extra=unit_extra("N")
    )


class TyreReduction(BaseModel):
    """A tyre file reduced at a model's vertical load (pure lateral slip, zero camber)."""

    model_config = OUT
    model: str = Field(description="Model name.")
    source: str = Field(description="The file's name.")
    sha256: str = Field(description="SHA-256 (hex) of the file's text as UTF-8.")
    formulation: str = Field(description="MF 6.1, MF 6.2, MF 5.2, MF-Tyre 5.x or PAC2002.")
    fnomin_n: float = Field(
        description="The file's nominal load FNOMIN (N).", json_schema_extra=unit_extra("N")
    )
    fz_n: float = Field(
        description="The model's vertical load the file is reduced at (N).",
        json_schema_extra=unit_extra("N"),
    )
    C: float = Field(description="Shape factor C (dimensionless).")
    D_n: float = Field(description="Peak factor D = μy·Fz (N).", json_schema_extra=unit_extra("N"))
    E: float = Field(description="Curvature factor E (dimensionless).")
    B_per_rad: float = Field(description="Stiffness factor B (1/rad).")
    K_alpha_n_per_rad: float = Field(
        description="Cornering stiffness Kyα (N/rad).", json_schema_extra=unit_extra("N/rad")
    )
    sigma_m: float | None = Field(
        description="Relaxation length σ (m); null: not in the file.",
        json_schema_extra=unit_extra("m"),
    )
    trail_m: float | None = Field(
        description="Pneumatic trail Dt0 (m); null: not in the file.",
        json_schema_extra=unit_extra("m"),
    )
    parameters: dict[str, float] = Field(
        description="The model parameters the file sets, by edge name in edge units."
    )
    unrepresented: list[str] = Field(description="What the model cannot take, with its value.")
    warnings: list[str] = Field(description="Load outside FZMIN..FZMAX.")
    notes: list[str] = Field(description="What the reader skipped and the defaults it used.")
    curve: TyreCurve = Field(description="The file's force and the reduced law against slip.")


@router.post(
    "/tyres/reduction",
    name="reduce_tyre",
    response_model=TyreReduction,
    responses={400: E400, 401: E401, 413: E413, 422: E422, 429: E429},
    summary="Reduce a tyre property file (.tir) at a model's vertical load",
)
def reduce_tyre_route(body: TyreReductionRequest, user: SubmitterDep) -> TyreReduction:
    """C, D, E, B, Kyα, σ and Dt0 of the file at the model's load, the parameters they become
    (every other parameter keeps its value) and the force curve; 422 naming the file's line
    and key when the file is unusable."""
    try:
        model = get_model(body.model)
    except ModelNotFoundError:
        raise FieldProblem(["body", "model"], f"unknown model {body.model!r}", "model") from None
    try:
        ps = model.param_set(body.parameters, preset=body.preset)
        tir = parse_tir(body.tyre.text, body.tyre.name)
        red = reduce_tyre(tir, model_load(model.name, ps.values))
        params = tyre_parameters(model.name, ps, red)
        file_n = mf_lateral_force(tir, SLIP_DEG * DEG, red.fz)
        reduced_n = red.force(SLIP_DEG * DEG)
    except TirError as exc:
        raise FieldProblem(["body", "tyre"], str(exc), "tyre") from None
    except ParameterError as exc:
        raise param_problem(exc, set(TyreReductionRequest.model_fields)) from None
    if not (np.all(np.isfinite(file_n)) and np.all(np.isfinite(reduced_n))):
        raise FieldProblem(["body", "tyre"], "the file's force is not finite", "tyre")
    edge = {s.name: s for s in model.params}
    return TyreReduction(
        model=model.name,
        source=red.source,
        sha256=tir.sha256,
        formulation=red.formulation,
        fnomin_n=red.fnomin,
        fz_n=red.fz,
        C=red.C,
        D_n=red.D,
        E=red.E,
        B_per_rad=red.B,
        K_alpha_n_per_rad=red.K_alpha,
        sigma_m=red.sigma,
        trail_m=red.trail,
        parameters={edge[k].edge_name: edge[k].to_edge(v) for k, v in params.items()},
        unrepresented=[
            f"{u['name']} = {u['value']:.4g} {u['unit']} ({u['reason']})"
            for u in red.unrepresented
            if math.isfinite(u["value"])
        ],
        warnings=red.warnings,
        notes=red.notes,
        curve=TyreCurve(
            slip_deg=SLIP_DEG.tolist(), file_n=file_n.tolist(), reduced_n=reduced_n.tolist()
        ),
    )
