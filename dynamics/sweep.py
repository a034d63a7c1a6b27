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
from dataclasses import asdict, dataclass

import numpy as np

from .described import described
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

    speed_kmh: float = described("Speed of the failed case.", unit="km/h", example=95.0)
    excitation_deg: float = described(
        "Initial excitation of the failed case.", unit="deg", example=10.0
    )
    reason: str = described("Why it failed.", example="diverged: non-finite state at t = 12.00 s")


@dataclass
class OutputAmplitude:
    """Amplitudes of a non-wheel recorded signal: values[i][j] per speed and excitation."""

    unit: str = described("Edge unit of the signal (deg, deg/s, m/s, m/s^2, ...).", example="deg/s")
    values: list[list[float | None]] = described(
        "[speed index][excitation index] amplitude in that unit, null where the case failed.",
        example=[[0.1, 0.4]],
    )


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

    model: str = described("Model that was run.", example="dual_axle_9dof")
    mu: list[float] = described(
        "Road adhesion used, one value per adhesion parameter of the model (dimensionless).",
        example=[0.8, 0.8, 0.8, 0.8],
    )
    speeds_kmh: list[float] = described("The speed grid.", unit="km/h", example=[20.0, 40.0, 60.0])
    excitations_deg: list[float] = described(
        "The initial kingpin excitations.", unit="deg", example=[2.0, 10.0]
    )
    amplitude_measure: str = described(
        "How amplitudes are measured: 'max_abs' (max |θ| over the final 3 s window) or "
        "'half_p2p' (half peak-to-peak).",
        example="max_abs",
    )
    amplitude_deg: dict[str, list[list[float | None]]] = described(
        "Wheel -> [speed index][excitation index] steady kingpin amplitude; null where the case "
        "failed (see failures).",
        unit="deg",
        example={"theta1": [[0.0, 0.0], [1.9, 4.2]]},
    )
    converged: list[list[bool]] = described(
        "[speed index][excitation index]: the last two windows agreed (bool).",
        example=[[True, True], [True, False]],
    )
    status: list[list[str]] = described(
        "[speed index][excitation index] case status: 'converged', 'not converged after T s' or "
        "'diverged: ...'.",
        example=[["converged", "converged"]],
    )
    protocol_coexistence_kmh: dict[str, list[list[float]]] = described(
        "Axle -> speed intervals [lo, hi] where the excitations end on different attractors "
        "(coexisting limit cycles).",
        unit="km/h",
        example={"axle1": [[45.0, 62.5]]},
    )
    max_swing_deg: dict[str, float] = described(
        "Axle -> largest amplitude of its wheels over the sweep.",
        unit="deg",
        example={"axle1": 4.2, "axle2": 3.9},
    )
    output_amplitudes: dict[str, OutputAmplitude] = described(
        "Other recorded signal -> its edge unit and amplitudes per [speed index][excitation "
        "index] (deg, deg/s, m/s², ...).",
        example={"a_y": {"unit": "m/s^2", "values": [[0.1, 0.4]]}},
        default_factory=dict,
    )
    failures: list[CaseFailure] = described(
        "Cases without an amplitude, with speed (km/h), excitation (deg) and reason.",
        default_factory=list,
    )
    parameters: dict[str, float] = described(
        "All parameter values used, by edge name in edge units (caster_deg in deg, SI otherwise).",
        example={"caster_deg": 2.5, "k_t1": 560000.0},
        default_factory=dict,
    )
    simulated_s: list[list[float]] = described(
        "[speed index][excitation index] simulated time; longer where convergence was slow.",
        unit="s",
        example=[[30.0, 45.0]],
        default_factory=list,
    )
    cases: int = described(
        "Number of cases simulated (speeds × excitations, count).", example=6, default=0
    )
    wall_seconds: float = described(
        "Wall-clock time of the sweep.", unit="s", example=0.42, default=0.0
    )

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
    progress: Callable[..., None] | None = None,
    nthreads: int | None = None,
    chunk_cases: int | None = None,
    max_seconds: float = 0.0,
    early_stop: bool = True,
) -> SweepReport:
    """Run the sweep protocol; see :class:`SweepReport` for the result. max_seconds: wall-time
    cap per case and simulated stage (0: none); a case over it fails with its reason.
    progress(fraction, phase) is called after each chunk of cases, phase saying how many are
    done. early_stop: a case that has decayed onto straight running stops there (see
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
    what = f"simulating {n} cases ({len(speeds)} speeds × {len(excs)} excitations)"
    if progress is not None:
        progress(0.0, f"{what}: 0 done")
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
            progress(min(1.0, (k + chunk) / n), f"{what}: {min(n, k + chunk)} done")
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
