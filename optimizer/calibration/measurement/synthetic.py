"""Synthetic test-track logs made by the project's own model, with the truth they were made from.

Each hold is one run of the model (:func:`dynamics.simulate.trajectory`, RK4 at 1 ms, recorded at
``rate_hz``) at a constant speed from the protocol's initial state (every wheel at the kick
angle), so its settled amplitudes are the sweep protocol's. Between holds the speed ramps at
``ramp_kmh_s`` and the angles are the previous hold's last samples faded to zero over
``fade_s / 2`` (not the model: the driver straightens the vehicle). On top: white sensor noise
(``noise_deg``, ``noise_kmh``) and a constant offset per angle channel. Holds at the same speed
in a row are separated by a dip of ``dip_kmh``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dynamics.model import Model
from dynamics.params import ParamSet
from dynamics.simulate import DT, case_grid, steady_state, trajectory
from dynamics.units import KMH

__all__ = [
    "DEFAULT_HOLDS",
    "LOG_CHANNELS",
    "HoldSpec",
    "SyntheticLog",
    "make_log",
    "write_csv",
    "write_mf4",
    "write_tdms",
]


@dataclass(frozen=True)
class HoldSpec:
    """One hold of a synthetic log: speed (km/h), kick (deg), duration (s; 0: until the
    protocol's settling time plus two windows, at least 36 s for shimmy and 24 s for decay)."""

    speed_kmh: float
    excitation_deg: float
    duration_s: float = 0.0


#: The example's holds at M = 60 N·m, μ 0.8: below the onset (decay), in the lower coexistence
#: band (2° decays, 10° shimmies), in the single-cycle band, in the upper band, above fade-out,
#: and a short hold that ends before settling.
DEFAULT_HOLDS = (
    HoldSpec(10.0, 10.0),
    HoldSpec(20.0, 2.0),
    HoldSpec(20.0, 10.0),
    HoldSpec(30.0, 2.0, 12.0),
    HoldSpec(35.0, 2.0),
    HoldSpec(40.0, 10.0),
    HoldSpec(45.0, 2.0),
    HoldSpec(60.0, 2.0),
    HoldSpec(60.0, 10.0),
    HoldSpec(80.0, 10.0),
)
#: The logger's channel names: time, speed, then one kingpin angle per wheel of the dual-axle
#: model (axle-1 right, left, axle-2 right, left).
LOG_CHANNELS = ("VehSpd", "KpAng_A1R", "KpAng_A1L", "KpAng_A2R", "KpAng_A2L")


@dataclass
class SyntheticLog:
    """A synthetic log (t s, speed km/h, angles deg per wheel, with noise and offsets) and its
    truth: per hold start/end (s), speed, kick and the protocol's settled amplitude per wheel
    (deg, 0 for decay) and whether the protocol converged within the hold."""

    t: np.ndarray
    speed_kmh: np.ndarray
    angles_deg: dict[str, np.ndarray]
    offsets_deg: dict[str, float]
    parameters: dict[str, float]
    mu: float
    truth: list[dict] = field(default_factory=list)

    def columns(self) -> dict[str, tuple[str, np.ndarray]]:
        """{channel name: (unit, values)} with the logger's names (:data:`LOG_CHANNELS`)."""
        out = {LOG_CHANNELS[0]: ("km/h", self.speed_kmh)}
        for name, w in zip(LOG_CHANNELS[1:], self.angles_deg):
            out[name] = ("deg", self.angles_deg[w])
        return out


def make_log(
    model: Model,
    ps: ParamSet,
    holds: Sequence[HoldSpec] = DEFAULT_HOLDS,
    mu: float = 0.8,
    rate_hz: float = 200.0,
    noise_deg: float = 0.02,
    noise_kmh: float = 0.1,
    offsets_deg: Sequence[float] = (0.35, -0.2, 0.15, -0.3),
    ramp_kmh_s: float = 5.0,
    fade_s: float = 2.0,
    dip_kmh: float = 5.0,
    lead_s: float = 5.0,
    seed: int = 0,
) -> SyntheticLog:
    """Simulate the holds and assemble the log (module docstring)."""
    every = int(round(1.0 / (rate_hz * DT)))
    if abs(every * DT * rate_hz - 1.0) > 1e-9:
        raise ValueError(f"rate_hz must divide 1/{DT:g} s")
    ps = model.with_adhesion(ps, mu)
    wheels = list(model.wheels)
    idx = [model.state_index(w) for w in wheels]
    grid = case_grid(
        model, [ps], [h.speed_kmh * KMH for h in holds], [0.0], mu_sets=(None,)
    )  # p rows only; x0 per hold below
    x0 = np.array([model.excite(math.radians(h.excitation_deg), ps) for h in holds])
    ss = steady_state(model, x0, grid.p, early_stop=False)
    dt_s = 1.0 / rate_hz
    pieces_t: list[np.ndarray] = []
    pieces_v: list[np.ndarray] = []
    pieces_a: list[np.ndarray] = []
    truth = []
    clock = 0.0

    def add(v: np.ndarray, a: np.ndarray) -> None:
        nonlocal clock
        n = v.size
        pieces_t.append(clock + dt_s * np.arange(n))
        pieces_v.append(v)
        pieces_a.append(a)
        clock += dt_s * n

    def ramp(v0: float, v1: float, a_end: np.ndarray | None) -> None:
        """Speed from v0 to v1; the angles continue the hold's last cycle, faded to zero by
        the middle of the ramp (at least ``fade_s`` long)."""
        dur = max(abs(v1 - v0) / ramp_kmh_s, fade_s if a_end is not None else 0.0)
        n = max(1, int(round(dur / dt_s)))
        tt = dt_s * np.arange(n)
        v = v0 + (v1 - v0) * tt / dur
        a = np.zeros((n, len(wheels)))
        if a_end is not None:
            reps = int(math.ceil(n / a_end.shape[0]))
            fade = np.clip(1.0 - 2.0 * tt / dur, 0.0, 1.0)
            a = np.tile(a_end, (reps, 1))[:n] * fade[:, None]
        add(v, a)

    first = holds[0].speed_kmh
    add(np.full(int(lead_s * rate_hz), first - dip_kmh), np.zeros((int(lead_s * rate_hz), 4)))
    ramp(first - dip_kmh, first, None)
    prev_speed, last_cycle = first, None
    for k, h in enumerate(holds):
        if k:
            if abs(h.speed_kmh - prev_speed) < 2.0:
                ramp(prev_speed, prev_speed - dip_kmh, last_cycle)
                ramp(prev_speed - dip_kmh, h.speed_kmh, None)
            else:
                ramp(prev_speed, h.speed_kmh, last_cycle)
        amp = np.degrees(ss.amplitude[k, : len(wheels)])
        decayed = bool(np.all(amp < 1e-3))
        dur = h.duration_s or max(24.0 if decayed else 36.0, float(ss.t_end[k]) + 6.0)
        tt, X, msg = trajectory(model, x0[k], grid.p[k], dur, record_every=every)
        ang = np.degrees(X[:, idx])
        start = clock
        add(np.full(ang.shape[0], h.speed_kmh), ang)
        last_cycle = ang[-int(rate_hz) :]
        truth.append(
            {
                "start_s": start,
                "end_s": clock,
                "speed_kmh": h.speed_kmh,
                "excitation_deg": h.excitation_deg,
                "settled_deg": {w: float(amp[j]) for j, w in enumerate(wheels)},
                "decayed": decayed,
                "protocol_seconds": float(ss.t_end[k]),
                "protocol_converged": bool(ss.converged[k] and dur >= ss.t_end[k]),
                "run": msg,
            }
        )
        prev_speed = h.speed_kmh
    ramp(prev_speed, prev_speed + dip_kmh, last_cycle)
    add(np.full(int(lead_s * rate_hz), prev_speed + dip_kmh), np.zeros((int(lead_s * rate_hz), 4)))
    rng = np.random.default_rng(seed)
    t = np.concatenate(pieces_t)
    v = np.concatenate(pieces_v) + rng.normal(0.0, noise_kmh, t.size)
    a = np.concatenate(pieces_a)
    angles = {
        w: a[:, j] + offsets_deg[j] + rng.normal(0.0, noise_deg, t.size)
        for j, w in enumerate(wheels)
    }
    return SyntheticLog(
        t,
        v,
        angles,
        {w: float(offsets_deg[j]) for j, w in enumerate(wheels)},
        ps.edge_dict(),
        mu,
        truth,
    )


def write_csv(log: SyntheticLog, path: str | Path, header: Sequence[str] = ()) -> None:
    """The log as the logger's CSV export: ``time [s]`` then ``name [unit]`` columns."""
    cols = log.columns()
    names = ["time [s]"] + [f"{n} [{u}]" for n, (u, _) in cols.items()]
    data = np.column_stack([log.t] + [v for _, v in cols.values()])
    fmt = ["%.3f"] + ["%.3f"] + ["%.4f"] * (len(cols) - 1)
    with open(path, "w", encoding="utf-8") as f:
        for line in header:
            f.write(f"# {line}\n")
        f.write(",".join(names) + "\n")
        np.savetxt(f, data, fmt=fmt, delimiter=",")


def write_mf4(log: SyntheticLog, path: str | Path, comment: str = "") -> None:
    """The log as ASAM MDF 4.10 (one channel group, float32 channels, deflate-compressed)."""
    from asammdf import MDF, Signal

    mdf = MDF(version="4.10")
    sigs = [
        Signal(v.astype(np.float32), log.t, name=n, unit=u) for n, (u, v) in log.columns().items()
    ]
    mdf.append(sigs, comment=comment or "synthetic shimmy log")
    mdf.save(str(path), overwrite=True, compression=2)
    mdf.close()


def write_tdms(log: SyntheticLog, path: str | Path) -> None:
    """The log as NI TDMS (one group, waveform channels: wf_increment, unit_string)."""
    from nptdms import ChannelObject, TdmsWriter

    dt = float(log.t[1] - log.t[0])
    with TdmsWriter(str(path)) as w:
        w.write_segment(
            [
                ChannelObject(
                    "log",
                    n,
                    v.astype(np.float32),
                    properties={"unit_string": u, "wf_increment": dt, "wf_start_offset": 0.0},
                )
                for n, (u, v) in log.columns().items()
            ]
        )
