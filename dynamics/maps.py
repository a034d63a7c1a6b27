"""Design-space maps: max amplitude, excitation-dependence and coexistence over two axes.

Axes are a parameter (edge name and unit, e.g. ``caster_deg``, ``k_t1``), ``mu`` (all wheels) or
``speed_kmh``. Every grid point runs the sweep protocol's excitations at the given speed(s); the
cases are split into chunks that any :mod:`dynamics.runners` chunk runner runs. Results are arrays,
stored compactly (compressed ``.npz``), with a small JSON summary.
"""

from __future__ import annotations

import io
import json
import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from .described import described
from .errors import ParameterError
from .metrics import COEX_ABS_DEG, COEX_REL
from .model import Model
from .params import ParamSet
from .runners import ChunkRunner, InlineRunner, chunk_size, make_chunks, merge, run_chunk
from .sweep import MAX_CASES
from .units import KMH

__all__ = ["MapAxis", "MapSummary", "MapReport", "run_map", "plot_map"]


@dataclass
class MapAxis:
    """One axis of a map: ``name`` is a parameter edge name, ``mu`` or ``speed_kmh``."""

    name: str = described(
        "Axis name: parameter edge name, 'mu' or 'speed_kmh'.", example="caster_deg"
    )
    values: list[float] = described("Grid values in the axis' edge unit.", example=[0.5, 1.0, 1.5])

    def __post_init__(self) -> None:
        self.values = [float(v) for v in self.values]


@dataclass
class MapSummary:
    """Summary of a map: largest amplitude per axle (deg) and the fraction of grid points with
    coexisting attractors; case counts; wall time (s)."""

    model: str = described("Model mapped.", example="dual_axle_9dof")
    x: MapAxis = described(
        "x axis with its values.", example={"name": "caster_deg", "values": [0.5, 1.0]}
    )
    y: MapAxis = described("y axis with its values.", example={"name": "mu", "values": [0.4, 0.8]})
    axles: list[str] = described(
        "Axles of the arrays' first dimension.", example=["axle1", "axle2"]
    )
    speeds_kmh: list[float] = described(
        "Fixed speed(s) of every point (empty when an axis is the speed).",
        unit="km/h",
        example=[65.0],
    )
    excitations_deg: list[float] = described(
        "Initial excitations of every point.", unit="deg", example=[2.0, 10.0]
    )
    max_amplitude_deg: dict[str, float] = described(
        "Axle -> largest amplitude over the map.", unit="deg", example={"axle2": 8.7}
    )
    coexistence_fraction: dict[str, float] = described(
        "Axle -> fraction of grid points with coexisting attractors (0-1).", example={"axle2": 0.05}
    )
    failed_cases: int = described("Cases that failed numerically (count).", example=0)
    unconverged_cases: int = described(
        "Cases not converged within the time cap (count).", example=1
    )
    cases: int = described("Cases simulated (count).", example=80)
    wall_seconds: float = described("Wall-clock time.", unit="s", example=2.8)


@dataclass
class MapReport:
    """Arrays of shape (n_axles, len(y), len(x)), degrees. coexistence: the excitations end on
    different attractors (protocol rule) at some speed of the point."""

    model: str
    x: MapAxis
    y: MapAxis
    axles: list[str]
    speeds_kmh: list[float]
    excitations_deg: list[float]
    max_amplitude_deg: np.ndarray
    amplitude_difference_deg: np.ndarray
    coexistence: np.ndarray
    failed_cases: int
    unconverged_cases: int
    cases: int
    wall_seconds: float

    def summary(self) -> dict:
        """Small JSON-able description (no arrays): a :class:`MapSummary` as a dict."""
        return asdict(
            MapSummary(
                model=self.model,
                x=self.x,
                y=self.y,
                axles=self.axles,
                speeds_kmh=self.speeds_kmh,
                excitations_deg=self.excitations_deg,
                max_amplitude_deg={
                    a: float(self.max_amplitude_deg[i].max()) for i, a in enumerate(self.axles)
                },
                coexistence_fraction={
                    a: float(self.coexistence[i].mean()) for i, a in enumerate(self.axles)
                },
                failed_cases=self.failed_cases,
                unconverged_cases=self.unconverged_cases,
                cases=self.cases,
                wall_seconds=self.wall_seconds,
            )
        )

    def to_npz(self) -> bytes:
        """Compressed arrays plus the summary as JSON inside the archive."""
        buf = io.BytesIO()
        np.savez_compressed(
            buf,
            max_amplitude_deg=self.max_amplitude_deg.astype(np.float32),
            amplitude_difference_deg=self.amplitude_difference_deg.astype(np.float32),
            coexistence=self.coexistence,
            x=np.asarray(self.x.values),
            y=np.asarray(self.y.values),
            summary=np.frombuffer(json.dumps(self.summary()).encode(), dtype=np.uint8),
        )
        return buf.getvalue()


def _apply_axis(
    model: Model, ps: ParamSet, axis: MapAxis, value: float
) -> tuple[ParamSet, float | None]:
    if axis.name == "speed_kmh":
        return ps, value
    if axis.name == "mu":
        return model.with_adhesion(ps, value), None
    return ps.copy(**{axis.name: value}), None


def run_map(
    model: Model,
    ps: ParamSet,
    x: MapAxis,
    y: MapAxis,
    speeds_kmh: Sequence[float] = (),
    excitations_deg: Sequence[float] = (2.0, 10.0),
    runner: ChunkRunner | None = None,
    progress=None,
    cancel=None,
    chunk_cases: int | None = None,
    **options,
) -> MapReport:
    """Compute a map over x × y (see module doc). ``speeds_kmh`` is required unless an axis is
    the speed; options go to :func:`dynamics.simulate.steady_state` (dt, t_min, t_max, ...)."""
    t0 = time.perf_counter()
    if x.name == y.name:
        raise ParameterError("y", "the two axes must differ")
    speed_axis = "speed_kmh" in (x.name, y.name)
    speeds = [] if speed_axis else [float(v) for v in speeds_kmh]
    if not speed_axis and not speeds:
        raise ParameterError("speeds_kmh", "give a speed (or make speed_kmh an axis)")
    for ax in (x, y):
        if not ax.values:
            raise ParameterError(ax.name, "empty axis")
    excs = [float(a) for a in excitations_deg]
    n_speed = 1 if speed_axis else len(speeds)
    n = len(x.values) * len(y.values) * n_speed * len(excs)
    if n > MAX_CASES * 5:
        raise ParameterError("x", f"{n} cases exceed the cap of {MAX_CASES * 5}")
    x0, p = [], []
    for yv in y.values:
        psy, vy = _apply_axis(model, ps, y, yv)
        for xv in x.values:
            psx, vx = _apply_axis(model, psy, x, xv)
            sp = [vx if vx is not None else vy] if speed_axis else speeds
            for v in sp:
                pv = model.pvec(psx, v * KMH)
                for a in excs:
                    x0.append(model.excite(math.radians(a), psx))
                    p.append(pv)
    x0a, pa = np.array(x0), np.array(p)
    runner = runner or InlineRunner()
    workers = getattr(runner, "workers", 2)
    size = chunk_cases or chunk_size(n, workers)
    chunks = make_chunks(model.name, x0a, pa, size, **options)
    res = merge(runner.map(run_chunk, chunks, progress=progress, cancel=cancel))
    amp_all = res.amplitude if model.amplitude_measure == "max_abs" else res.half_p2p
    shape = (len(y.values), len(x.values), n_speed, len(excs))
    amp = np.degrees(amp_all[:, : len(model.wheels)]).reshape(shape + (len(model.wheels),))
    valid = (~res.failed).reshape(shape)
    amp = np.where(valid[..., None], amp, 0.0)
    axles = list(model.axles)
    maxa = np.zeros((len(axles),) + shape[:2])
    diff = np.zeros_like(maxa)
    coex = np.zeros(maxa.shape, dtype=bool)
    for i, axle in enumerate(axles):
        idx = [model.wheels.index(w) for w in model.axles[axle]]
        a = amp[..., idx]  # (ny, nx, ns, ne, nw)
        maxa[i] = a.max(axis=(2, 3, 4))
        d = a.max(axis=3) - a.min(axis=3)  # (ny, nx, ns, nw)
        diff[i] = d.max(axis=(2, 3))
        big = a.max(axis=3)
        flag = np.any(d > np.maximum(COEX_ABS_DEG, COEX_REL * big), axis=3)
        coex[i] = np.any(flag & valid.all(axis=3), axis=2)
    return MapReport(
        model=model.name,
        x=x,
        y=y,
        axles=axles,
        speeds_kmh=speeds,
        excitations_deg=excs,
        max_amplitude_deg=maxa,
        amplitude_difference_deg=diff,
        coexistence=coex,
        failed_cases=int(res.failed.sum()),
        unconverged_cases=int((~res.converged).sum()),
        cases=n,
        wall_seconds=time.perf_counter() - t0,
    )


def plot_map(report: MapReport, path) -> None:
    """Heat maps per axle: max amplitude; grid points with coexisting attractors marked ×."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    na = len(report.axles)
    fig, axes = plt.subplots(1, na, figsize=(5.2 * na, 4.2), squeeze=False)
    xs, ys = np.asarray(report.x.values), np.asarray(report.y.values)
    for i, axle in enumerate(report.axles):
        ax = axes[0, i]
        im = ax.pcolormesh(xs, ys, report.max_amplitude_deg[i], shading="nearest", cmap="viridis")
        fig.colorbar(im, ax=ax, label="max amplitude (deg)")
        yy, xx = np.nonzero(report.coexistence[i])
        if yy.size:
            ax.scatter(xs[xx], ys[yy], marker="x", color="red", s=40, label="coexisting attractors")
            ax.legend(fontsize=8, loc="lower right")
        ax.set_xlabel(_label(report.x.name))
        ax.set_ylabel(_label(report.y.name))
        ax.set_title(f"{axle}: max amplitude over excitations", fontsize=10)
    sp = f" at {', '.join(f'{v:g}' for v in report.speeds_kmh)} km/h" if report.speeds_kmh else ""
    fig.suptitle(f"{report.model}{sp}", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _label(name: str) -> str:
    units = {"speed_kmh": "speed (km/h)", "mu": "adhesion μ (-)", "caster_deg": "caster γ (deg)"}
    return units.get(name, name)
