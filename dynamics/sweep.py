"""The papers' speed-sweep protocol: steady amplitude vs speed for a list of initial excitations.

``run_sweep`` builds one ensemble of cases (speeds × excitations × adhesion), runs it in chunks
through the compiled simulator and derives the protocol metrics: protocol coexistence intervals
per axle (speeds where the excitations end on different attractors) and the max swing per axle.
:class:`SweepReport` is the one schema of a sweep result: the CLI prints it, the service returns
it (its pydantic model is derived from this dataclass).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field

import numpy as np

from .errors import ParameterError
from .metrics import intervals_from_mask, protocol_coexistence
from .model import Model
from .params import ParamSet
from .simulate import DT, case_grid, lane_quantum, steady_state
from .units import KMH, edge_output

__all__ = [
    "SweepReport",
    "CaseFailure",
    "OutputAmplitude",
    "run_sweep",
]

#: Work cap of one sweep call (cases), protects a worker from an absurd grid.
MAX_CASES = 20000
#: Valid speeds (km/h) and initial excitations (deg) of a sweep.
SPEED_MAX_KMH = 400.0
EXCITATION_MAX_DEG = 45.0


@dataclass
class CaseFailure:
    """A case that did not give an amplitude: where and why."""

    speed_kmh: float
    excitation_deg: float
    reason: str


@dataclass
class OutputAmplitude:
    """Amplitudes of a non-wheel recorded signal: values[i][j] per speed and excitation."""

    unit: str
    values: list[list[float | None]]


@dataclass
class SweepReport:
    """Result of a speed sweep (edge units: km/h, degrees).

    amplitude_deg[wheel][i][j]: steady amplitude of ``wheel`` at speeds_kmh[i] for
    excitations_deg[j], in the measure ``amplitude_measure`` ("max_abs": max|θ| over the final
    window; "half_p2p": half peak-to-peak); None where the case failed (see ``failures``).
    converged[i][j]: the last two windows agreed. protocol_coexistence_kmh[axle]: list of
    [lo, hi] speed intervals (km/h) where excitations end on different attractors.
    max_swing_deg[axle]: largest amplitude of the axle's wheels over the sweep.
    output_amplitudes[name]: other recorded signals (vehicle-level), with their unit.
    simulated_s[i][j]: simulated time of the case (s), longer where convergence was slow,
    shorter where the case decayed onto straight running and stopped early.
    """

    model: str
    mu: list[float]
    speeds_kmh: list[float]
    excitations_deg: list[float]
    amplitude_measure: str
    amplitude_deg: dict[str, list[list[float | None]]]
    converged: list[list[bool]]
    status: list[list[str]]
    protocol_coexistence_kmh: dict[str, list[list[float]]]
    max_swing_deg: dict[str, float]
    output_amplitudes: dict[str, OutputAmplitude] = field(default_factory=dict)
    failures: list[CaseFailure] = field(default_factory=list)
    parameters: dict[str, float] = field(default_factory=dict)
    simulated_s: list[list[float]] = field(default_factory=list)
    cases: int = 0
    wall_seconds: float = 0.0

    def to_dict(self) -> dict:
        return asdict(self)


def run_sweep(
    model: Model,
    ps: ParamSet,
    speeds_kmh: Sequence[float],
    excitations_deg: Sequence[float] = (2.0, 10.0),
    mu: float | Sequence[float] | None = None,
    dt: float = DT,
    t_min: float = 30.0,
    t_max: float = 120.0,
    progress: Callable[[float], None] | None = None,
    nthreads: int | None = None,
    chunk_cases: int | None = None,
    max_seconds: float = 0.0,
    early_stop: bool = True,
) -> SweepReport:
    """Run the sweep protocol; see :class:`SweepReport` for the result. max_seconds: wall-time
    cap per case and simulated stage (0: none); a case over it fails with its reason.
    early_stop: a case that has decayed onto straight running stops there (see
    :func:`dynamics.simulate.steady_state`; simulated_s then says where)."""
    t0 = time.perf_counter()
    speeds = [float(v) for v in speeds_kmh]
    excs = [float(a) for a in excitations_deg]
    if not speeds:
        raise ParameterError("speeds_kmh", "empty speed list")
    if not excs:
        raise ParameterError("excitations_deg", "empty excitation list")
    for v in speeds:
        if not (math.isfinite(v) and 0.0 <= v <= SPEED_MAX_KMH):
            raise ParameterError("speeds_kmh", f"{v} km/h outside [0, {SPEED_MAX_KMH:g}] km/h")
    for a in excs:
        if not (math.isfinite(a) and 0.0 < abs(a) <= EXCITATION_MAX_DEG):
            raise ParameterError(
                "excitations_deg", f"{a} deg outside (0, {EXCITATION_MAX_DEG:g}] deg"
            )
    n = len(speeds) * len(excs)
    if n > MAX_CASES:
        raise ParameterError("speeds_kmh", f"{n} cases exceed the cap of {MAX_CASES}")
    ps = model.with_adhesion(ps, mu)
    grid = case_grid(model, [ps], [v * KMH for v in speeds], [math.radians(a) for a in excs])
    x0, p = grid.x0, grid.p

    q = lane_quantum(nthreads)  # chunks of whole lane blocks per thread
    chunk = chunk_cases or q * max(1, int(math.ceil(n / 20 / q)))
    parts = []
    for k in range(0, n, chunk):
        parts.append(
            steady_state(
                model,
                x0[k : k + chunk],
                p[k : k + chunk],
                dt=dt,
                t_min=t_min,
                t_max=t_max,
                nthreads=nthreads,
                max_seconds=max_seconds,
                early_stop=early_stop,
            )
        )
        if progress is not None:
            progress(min(1.0, (k + chunk) / n))
    amp = np.concatenate(
        [s.amplitude if model.amplitude_measure == "max_abs" else s.half_p2p for s in parts]
    )
    conv = np.concatenate([s.converged for s in parts])
    failed = np.concatenate([s.failed for s in parts])
    msgs = [m for s in parts for m in s.message]
    t_end = np.concatenate([s.t_end for s in parts])
    shape = (len(speeds), len(excs))
    amp = amp.reshape(shape + (model.ny,))
    valid = ~failed.reshape(shape)

    amp_deg: dict[str, list[list[float | None]]] = {}
    nw = len(model.wheels)
    for j, w in enumerate(model.wheels):
        a = np.degrees(amp[:, :, j])
        amp_deg[w] = [
            [float(a[i, e]) if valid[i, e] else None for e in range(shape[1])]
            for i in range(shape[0])
        ]
    outputs: dict[str, OutputAmplitude] = {}
    for j, name in enumerate(model.output_names[nw:], start=nw):
        unit, fac = edge_output(model.output_units.get(name, "-"))
        a = amp[:, :, j] * fac
        outputs[name] = {
            "unit": unit,
            "values": [
                [float(a[i, e]) if valid[i, e] else None for e in range(shape[1])]
                for i in range(shape[0])
            ],
        }
    coex: dict[str, list[list[float]]] = {}
    swing: dict[str, float] = {}
    for axle, wheels in model.axles.items():
        idx = [model.wheels.index(w) for w in wheels]
        a = np.degrees(amp[:, :, idx])
        coex[axle] = intervals_from_mask(speeds, protocol_coexistence(a, valid))
        swing[axle] = float(np.max(np.where(valid[:, :, None], a, 0.0)))
    failures = [
        CaseFailure(speeds[i], excs[e], msgs[i * shape[1] + e])
        for i in range(shape[0])
        for e in range(shape[1])
        if not valid[i, e]
    ]
    return SweepReport(
        model=model.name,
        mu=[ps.values[k] for k in model.adhesion_params],
        speeds_kmh=speeds,
        excitations_deg=excs,
        amplitude_measure=model.amplitude_measure,
        amplitude_deg=amp_deg,
        converged=conv.reshape(shape).tolist(),
        status=[[msgs[i * shape[1] + e] for e in range(shape[1])] for i in range(shape[0])],
        protocol_coexistence_kmh=coex,
        max_swing_deg=swing,
        output_amplitudes=outputs,
        failures=failures,
        parameters=ps.edge_dict(),
        simulated_s=t_end.reshape(shape).tolist(),
        cases=n,
        wall_seconds=time.perf_counter() - t0,
    )
