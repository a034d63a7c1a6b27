"""Brute-force audit of a design over the uncertain box × the operating speed range.

Scrambled-Sobol samples (``scipy.stats.qmc``, fixed seed) over the box × speeds, plus the box
corners on a speed grid, each simulated by the compiled ensemble at the sweep protocol's
excitations (2° and 10° by default). A sample shows **shimmy** when some excitation ends on a
cycle above the amplitude limit, and **coexistence** when the excitations end on different
attractors (the protocol rule of :func:`dynamics.metrics.protocol_coexistence`). The cases go in
chunks through a chunk runner (:func:`dynamics.runners.get_runner`: Dask when
``DASK_SCHEDULER_ADDRESS`` is set, else a local process pool), as maps do.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.stats import qmc

from dynamics.described import described
from dynamics.metrics import protocol_coexistence
from dynamics.model import Model
from dynamics.params import ParamSet
from dynamics.runners import ChunkRunner, chunk_size, get_runner, make_chunks, merge, run_chunk
from dynamics.units import KMH

from .design_report import JsonResult
from .uncertainty import UncertainBox

__all__ = ["AuditResult", "run_audit", "audit_points", "AUDIT_SAMPLES", "CORNER_STEP_KMH"]

#: Sobol samples of an audit (a power of two, >= 2,000).
AUDIT_SAMPLES = 2048
#: Speed step (km/h) of the box corners' speed grid.
CORNER_STEP_KMH = 5.0
#: Flagged points kept in the result (scaled coordinates, for plots).
MAX_FLAGGED = 400


@dataclass
class AuditResult(JsonResult):
    """Audit counts of one design (edge units).

    design: the design audited; samples: Sobol samples; corner_points: box corners × corner
    speeds; cases: simulations (points × excitations); shimmy / coexistence: points with shimmy
    (an excitation ends above amplitude_limit_deg) / with excitations ending on different
    attractors; worst_amplitude_deg and worst_at ({uncertain label: value, speed_kmh}); failed /
    unconverged: cases the simulator could not finish / that did not settle; flagged_scaled:
    up to MAX_FLAGGED flagged points [s_1..s_n, speed_kmh, shimmy, coexistence]; runner: the
    chunk runner's class; wall_seconds.
    """

    design: dict[str, float] = described(
        "The design audited by edge name (each in its edge unit).", example={"caster_deg": 1.2}
    )
    samples: int = described("Sobol samples over box × speeds (count).", example=2048)
    corner_points: int = described("Box corners × corner speeds (count).", example=80)
    cases: int = described("Simulations: points × excitations (count).", example=4256)
    excitations_deg: list[float] = described(
        "Initial excitations of each point.", unit="deg", example=[2, 10]
    )
    amplitude_limit_deg: float = described("Shimmy limit.", unit="deg", example=1)
    shimmy: int = described("Points where an excitation ends above the limit (count).", example=0)
    coexistence: int = described(
        "Points where the excitations end on different attractors (count)."
    )
    worst_amplitude_deg: float | None = described(
        "Largest settled amplitude found.", unit="deg", example=0
    )
    worst_at: dict[str, float] = described(
        "Where: uncertain labels (edge units) and speed_kmh.", example={"mu": 0.8, "speed_kmh": 40}
    )
    failed: int = described("Cases the simulator could not finish (count).", example=0)
    unconverged: int = described("Cases that did not settle (count).", example=0)
    seed: int = described("Sobol seed.", example=0)
    runner: str = described("Chunk runner that ran the cases.", example="ProcessPoolRunner")
    wall_seconds: float = described("Wall time.", unit="s", example=95)
    flagged_scaled: list[list[float | bool]] = described(
        "Up to 400 (MAX_FLAGGED) flagged points [s_1..s_n (box-scaled), speed_kmh, shimmy, "
        "coexistence] (the last two true/false).",
        example=[[0.98, -0.96, 29.7, True, True]],
        default_factory=list,
    )


def audit_points(
    box: UncertainBox,
    speeds_kmh: tuple[float, float],
    n_samples: int = AUDIT_SAMPLES,
    seed: int = 0,
    corner_step_kmh: float = CORNER_STEP_KMH,
) -> tuple[np.ndarray, np.ndarray, int]:
    """(alpha (N, n) SI, speeds (N,) km/h, number of Sobol samples): the Sobol samples over
    box × speeds first, then every box corner at each speed of the corner grid."""
    lo_v, hi_v = speeds_kmh
    u = qmc.Sobol(d=box.dim + 1, scramble=True, seed=seed).random(n_samples)
    alpha = box.lo + u[:, : box.dim] * (box.hi - box.lo)
    v = lo_v + u[:, box.dim] * (hi_v - lo_v)
    k = max(2, int(math.ceil((hi_v - lo_v) / corner_step_kmh - 1e-9)) + 1)
    grid = np.linspace(lo_v, hi_v, k)
    corners = box.corners()
    ca = np.repeat(corners, k, axis=0)
    cv = np.tile(grid, len(corners))
    return np.vstack([alpha, ca]), np.concatenate([v, cv]), n_samples


def run_audit(
    model: Model,
    ps: ParamSet,
    box: UncertainBox,
    speeds_kmh: tuple[float, float],
    design: dict[str, float],
    amplitude_limit_deg: float = 1.0,
    excitations_deg: Sequence[float] = (2.0, 10.0),
    n_samples: int = AUDIT_SAMPLES,
    seed: int = 0,
    runner: ChunkRunner | None = None,
    progress: Callable[[float], None] | None = None,
    cancel: Callable[[], bool] | None = None,
    **sim_options,
) -> AuditResult:
    """Audit the design in ps (design: its edge values, for the report) over box × speeds_kmh;
    sim_options go to :func:`dynamics.simulate.steady_state`. runner: default
    :func:`~dynamics.runners.get_runner` (closed here if made here)."""
    t0 = time.perf_counter()
    alpha, v, ns = audit_points(box, speeds_kmh, n_samples, seed)
    excs = [float(a) for a in excitations_deg]
    x0, p = [], []
    for a, vk in zip(alpha, v):
        ps_k = box.apply(ps, a)
        pv = model.pvec(ps_k, vk * KMH)
        for e in excs:
            x0.append(model.excite(math.radians(e), ps_k))
            p.append(pv)
    x0a, pa = np.array(x0), np.array(p)
    own = runner is None
    runner = runner or get_runner()
    try:
        workers = getattr(runner, "workers", 2)
        chunks = make_chunks(model.name, x0a, pa, chunk_size(len(x0a), workers), **sim_options)
        res = merge(runner.map(run_chunk, chunks, progress=progress, cancel=cancel))
    finally:
        if own:
            runner.close()
    amp_all = res.amplitude if model.amplitude_measure == "max_abs" else res.half_p2p
    nw, ne = len(model.wheels), len(excs)
    amp = np.degrees(amp_all[:, :nw]).reshape(len(v), ne, nw)
    valid = (~res.failed).reshape(len(v), ne)
    amp = np.where(valid[..., None], amp, 0.0)
    shimmy = np.any(amp > amplitude_limit_deg, axis=(1, 2))
    coex = protocol_coexistence(amp, valid)
    worst = np.max(amp, axis=(1, 2))
    k = int(np.argmax(worst))
    flagged = np.nonzero(shimmy | coex)[0][:MAX_FLAGGED]
    s = box.to_scaled(alpha)
    return AuditResult(
        design=dict(design),
        samples=ns,
        corner_points=len(v) - ns,
        cases=len(x0a),
        excitations_deg=excs,
        amplitude_limit_deg=float(amplitude_limit_deg),
        shimmy=int(shimmy.sum()),
        coexistence=int(coex.sum()),
        worst_amplitude_deg=float(worst[k]),
        worst_at={**box.edge(alpha[k]), "speed_kmh": float(v[k])},
        failed=int(res.failed.sum()),
        unconverged=int((~res.converged).sum()),
        seed=int(seed),
        runner=type(runner).__name__,
        wall_seconds=time.perf_counter() - t0,
        flagged_scaled=[
            [*map(float, s[i]), float(v[i]), bool(shimmy[i]), bool(coex[i])] for i in flagged
        ],
    )
