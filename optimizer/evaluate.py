"""Batched full-model evaluation of designs with the sweep protocol.

All designs × speeds × excitations of a batch go into ONE ensemble of the compiled simulator
(:func:`dynamics.simulate.steady_state`); the protocol metrics per design come from the sweep
helpers (:func:`dynamics.sweep.protocol_coexistence`, :func:`dynamics.sweep.intervals_from_mask`).
Each case is integrated independently, so a design's metrics do not depend on what else is in the
batch and, at :data:`VERIFY` fidelity, equal those of :func:`dynamics.sweep.run_sweep`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from dynamics.described import described
from dynamics.metrics import intervals_from_mask, protocol_coexistence
from dynamics.model import Model
from dynamics.params import ParamSet
from dynamics.simulate import steady_state
from dynamics.units import KMH

from .space import DesignSpace

__all__ = [
    "Fidelity",
    "SAMPLING",
    "REFINE",
    "VERIFY",
    "NonlinearMetrics",
    "Evaluator",
    "speed_grid",
]


@dataclass(frozen=True)
class Fidelity:
    """Speed grid step (km/h), excitations (deg) and integrator settings of an evaluation.

    dt (s), t_min/window/t_extend/t_max (s), rtol and atol_deg (convergence of the amplitude
    between windows) as in :func:`dynamics.simulate.steady_state`.
    """

    name: str = described("Fidelity name.", example="verify")
    speed_step_kmh: float = described("Speed grid step.", unit="km/h", example=0.5)
    excitations_deg: tuple[float, ...] = described(
        "Initial excitations.", unit="deg", example=[2, 10], default=(2.0, 10.0)
    )
    dt: float = described("Integrator step.", unit="s", example=0.001, default=1e-3)
    t_min: float = described("Minimum simulated time.", unit="s", example=30, default=30.0)
    window: float = described("Amplitude window.", unit="s", example=3, default=3.0)
    t_extend: float = described("Extension until converged.", unit="s", example=15, default=15.0)
    t_max: float = described("Simulated time cap.", unit="s", example=120, default=120.0)
    rtol: float = described(
        "Relative amplitude tolerance between windows (dimensionless).",
        example=0.0005,
        default=5e-4,
    )
    atol_deg: float = described(
        "Absolute amplitude tolerance.", unit="deg", example=0.001, default=1e-3
    )

    def with_(self, **kw) -> Fidelity:
        return replace(self, **kw)


#: Global sampling: 5 km/h grid, RK4 at 2 ms (stable: rocker modes |λ| dt ≈ 1.8 < 2.8;
#: amplitude error ~1e-4 deg), 12 s minimum horizon, extended until the amplitude agrees to 0.2 %
#: (enough to tell decay from shimmy and for the 5 % coexistence test). The 120 s cap is that of
#: the verification, so slow transients near a fold are judged alike at every fidelity.
SAMPLING = Fidelity(
    "sampling", 5.0, dt=2e-3, t_min=12.0, t_extend=6.0, t_max=120.0, rtol=2e-3, atol_deg=2e-3
)
#: Refinement (line search and polishing): the same physics on a 2.5 km/h grid.
REFINE = SAMPLING.with_(name="refine", speed_step_kmh=2.5)
#: Verification: exactly the sweep protocol of ``shimmy sweep`` (run_sweep defaults, 0.5 km/h).
VERIFY = Fidelity("verify", 0.5)


def speed_grid(lo_kmh: float, hi_kmh: float, step_kmh: float) -> np.ndarray:
    """Uniform grid lo..hi (km/h) with the given step, both ends included (last step shorter)."""
    n = int(math.floor((hi_kmh - lo_kmh) / step_kmh + 1e-9))
    v = lo_kmh + step_kmh * np.arange(n + 1)
    if hi_kmh - v[-1] > 1e-9:
        v = np.append(v, hi_kmh)
    return np.round(v, 10)


def _cell_widths(speeds: np.ndarray) -> np.ndarray:
    """Length (km/h) each grid speed stands for: half the gaps to its neighbours."""
    if speeds.size == 1:
        return np.array([0.0])
    gaps = np.diff(speeds)
    w = np.zeros(speeds.size)
    w[:-1] += 0.5 * gaps
    w[1:] += 0.5 * gaps
    return w


@dataclass
class NonlinearMetrics:
    """Protocol metrics of one design (edge units: deg, km/h).

    amplitude_deg: max steady amplitude over speeds, excitations and wheels. max_swing_deg:
    per axle. coexistence_kmh: protocol-coexistence intervals per axle; coexistence_length_kmh:
    measure of the speeds with coexistence on any axle (each grid speed counts for its cell).
    over_limit_length_kmh: measure of the speeds whose amplitude exceeds the limit.
    failed_length_kmh: measure of speeds with a failed (diverged) case. violation_kmh: measure
    of the union of those speeds, violating_speeds_kmh: the speeds themselves; the shimmy goals
    hold on this grid iff there is none (``shimmy_ok``). cases: simulated cases; unconverged:
    cases not converged within t_max. axle_amplitude_deg: axle -> [speed][excitation] steady
    amplitude (max over the axle's wheels, None where the case failed): the amplitude curves.
    """

    amplitude_deg: float
    max_swing_deg: dict[str, float]
    coexistence_kmh: dict[str, list[list[float]]]
    coexistence_length_kmh: float
    over_limit_length_kmh: float
    failed_length_kmh: float
    violation_kmh: float
    violating_speeds_kmh: list[float]
    speeds_kmh: list[float]
    fidelity: str
    cases: int
    unconverged: int
    failures: list[str] = field(default_factory=list)
    axle_amplitude_deg: dict[str, list[list[float | None]]] = field(default_factory=dict)

    @property
    def shimmy_ok(self) -> bool:
        return not self.violating_speeds_kmh


class Evaluator:
    """Evaluates designs of a :class:`DesignSpace` on one base parameter set (with adhesion).

    amplitude_limit_deg: the shimmy amplitude goal. Counts every simulated case in ``cases``.
    progress(n_cases) is called after each batch.
    """

    def __init__(
        self,
        model: Model,
        ps: ParamSet,
        space: DesignSpace,
        amplitude_limit_deg: float,
        nthreads: int | None = None,
        on_batch: Callable[[int], None] | None = None,
    ) -> None:
        self.model, self.ps, self.space = model, ps, space
        self.limit = float(amplitude_limit_deg)
        self.nthreads = nthreads
        self.on_batch = on_batch
        self.cases = 0
        self.designs = 0
        self.simulated_s = 0.0

    def evaluate(
        self, designs: np.ndarray, speeds_kmh: Sequence[float] | np.ndarray, fidelity: Fidelity
    ) -> list[NonlinearMetrics]:
        """Metrics of designs (n, m) SI on the given speeds (km/h), one ensemble."""
        designs = np.atleast_2d(np.asarray(designs, dtype=float))
        speeds = np.asarray(speeds_kmh, dtype=float)
        if designs.shape[0] == 0:
            return []
        model, excs = self.model, fidelity.excitations_deg
        ns, ne = speeds.size, len(excs)
        x0, p = [], []
        for d in designs:
            ps = self.space.apply(self.ps, d)
            xe = [model.excite(math.radians(a), ps) for a in excs]
            for v in speeds:
                pv = model.pvec(ps, v * KMH)
                for e in range(ne):
                    x0.append(xe[e])
                    p.append(pv)
        ss = steady_state(
            model,
            np.array(x0),
            np.array(p),
            dt=fidelity.dt,
            t_min=fidelity.t_min,
            window=fidelity.window,
            t_extend=fidelity.t_extend,
            t_max=fidelity.t_max,
            rtol=fidelity.rtol,
            atol=math.radians(fidelity.atol_deg),
            nthreads=self.nthreads,
        )
        n = designs.shape[0]
        self.cases += n * ns * ne
        self.designs += n
        self.simulated_s += float(np.sum(ss.t_end))
        if self.on_batch is not None:
            self.on_batch(n * ns * ne)
        amp_all = ss.amplitude if model.amplitude_measure == "max_abs" else ss.half_p2p
        amp = np.degrees(amp_all[:, : len(model.wheels)]).reshape(n, ns, ne, -1)
        failed = ss.failed.reshape(n, ns, ne)
        conv = ss.converged.reshape(n, ns, ne)
        msgs = np.array(ss.message, dtype=object).reshape(n, ns, ne)
        cell = _cell_widths(speeds)
        out = []
        for i in range(n):
            valid = ~failed[i]
            a = np.where(valid[:, :, None], amp[i], 0.0)
            coex: dict[str, list[list[float]]] = {}
            swing: dict[str, float] = {}
            curves: dict[str, list[list[float | None]]] = {}
            any_coex = np.zeros(ns, dtype=bool)
            for axle, wheels in model.axles.items():
                idx = [model.wheels.index(w) for w in wheels]
                flag = protocol_coexistence(a[:, :, idx], valid)
                coex[axle] = intervals_from_mask(list(speeds), flag)
                swing[axle] = float(a[:, :, idx].max())
                top = a[:, :, idx].max(axis=2)
                curves[axle] = [
                    [float(top[k, e]) if valid[k, e] else None for e in range(ne)]
                    for k in range(ns)
                ]
                any_coex |= flag
            over = a.max(axis=(1, 2)) > self.limit
            bad = ~valid.all(axis=1)
            viol = any_coex | over | bad
            fails = [
                f"{speeds[k]:g} km/h, {excs[e]:g} deg: {msgs[i, k, e]}"
                for k in range(ns)
                for e in range(ne)
                if failed[i, k, e]
            ]
            out.append(
                NonlinearMetrics(
                    amplitude_deg=float(a.max()),
                    max_swing_deg=swing,
                    coexistence_kmh=coex,
                    coexistence_length_kmh=float(cell[any_coex].sum()),
                    over_limit_length_kmh=float(cell[over].sum()),
                    failed_length_kmh=float(cell[bad].sum()),
                    violation_kmh=float(cell[viol].sum()),
                    violating_speeds_kmh=[float(v) for v in speeds[viol]],
                    speeds_kmh=[float(v) for v in speeds],
                    fidelity=fidelity.name,
                    cases=ns * ne,
                    unconverged=int(np.sum(~conv[i] & valid)),
                    failures=fails,
                    axle_amplitude_deg=curves,
                )
            )
        return out
