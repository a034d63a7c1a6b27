"""Reduce a measured log to calibration rows: steady-speed holds, kick, settled amplitude per
wheel, frequency, decay (a censored observation), with the reasons.

Steps (edge units: km/h, deg, s):

1. **Holds**: stretches where the speed (0.1 s block means) stays within ±``speed_tol_kmh``
   of the stretch's median for at least ``hold_min_s`` (:func:`find_holds`); the last
   ``edge_s`` is dropped (the speed leaving the band).
2. **Offset** of each angle channel: the median of the means of the quiet seconds of the log
   (1 s blocks whose scatter is within 1.5 × the sensor noise); without them, the mean DC term
   of the holds' window fits. Sensor noise σ: MAD of third differences (:func:`.cycle.noise_sigma`).
3. **Kick**: ``excitation_deg`` is the smallest over the wheels of the peak |θ| in the hold's
   first ``kick_s`` (every wheel starts at the kick; some overshoot it).
4. **Windows**: the sweep protocol's (:func:`dynamics.simulate.steady_state`): the last
   window of the hold and the one before it, each ``window_s`` long.
5. **Settled amplitude** per wheel and window: max|θ| of a harmonic fit of the cycle
   (:func:`.cycle.fit_cycle`; no noise bias), σ from the cycle-to-cycle scatter and the fit.
6. **Decay**: every wheel's last-window amplitude below the noise floor
   (``floor_sigmas`` × the sensor noise): a censored ``decay_kmh`` row (value the hold's
   speed, σ the speed tolerance; :mod:`optimizer.calibration.rows.decay`).
7. **Settled**: the two windows agree within the protocol's rule, |A_k − A_{k−1}| ≤
   atol + rtol·A_k, widened by 3 σ of the difference (noise can't be told from drift below
   that); otherwise the hold is "not settled" and gives no rows, with the reason.
8. **Frequency**: the Welch peak over the last two windows (:func:`.cycle.welch_peak`), refined
   by least squares of a 3-harmonic fit over them (the Welch peak of 2 s segments is off by up
   to 1e-3 Hz on the model's cycles, the refined one by 1e-4), ± the Welch σ; the sample rate
   must be at least 10 × it.
9. Windows at more than 200 Hz are fitted on block means of ≤ 200 Hz (the box's gain per
   harmonic is part of the fit's design, :func:`.cycle.fit_cycle`).
"""

from __future__ import annotations

import csv
import inspect
import io
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from dynamics.simulate import steady_state

from .channels import ChannelMap, Signals, build_map, resolve
from .cycle import choose_harmonics, fit_cycle, noise_sigma, refine_frequency, welch_peak
from .errors import HoldTooShortError, NoHoldError, SampleRateError
from .readers import Log

__all__ = [
    "HoldResult",
    "Reduction",
    "ReductionSettings",
    "find_holds",
    "reduce_log",
    "reduce_signals",
]

_PROTOCOL = inspect.signature(steady_state).parameters


@dataclass(frozen=True)
class ReductionSettings:
    """Settings of the reduction (edge units). The window and the settling rule default to
    the sweep protocol's (``window``, ``atol``, ``rtol`` of :func:`steady_state`)."""

    speed_tol_kmh: float = 1.0
    hold_min_s: float = 10.0
    kick_s: float = 1.0
    edge_s: float = 0.5
    window_s: float = float(_PROTOCOL["window"].default)
    atol_deg: float = math.degrees(_PROTOCOL["atol"].default)
    rtol: float = float(_PROTOCOL["rtol"].default)
    floor_sigmas: float = 5.0
    rate_factor: float = 10.0
    mu: str | None = None

    def with_(self, **kw) -> ReductionSettings:
        return replace(self, **{k: v for k, v in kw.items() if v is not None})


@dataclass
class HoldResult:
    """One hold: start / end (s), speed mean ± sd (km/h), kick (deg), per wheel the settled
    amplitude ± σ (deg) of the last window and the one before (``previous_deg``), frequency ±
    σ (Hz), ``status`` shimmy / decayed / not settled, ``settled``, ``reason``, windows
    [[a, b], [c, d]] (s) and the harmonics of the fit."""

    index: int
    start_s: float
    end_s: float
    speed_kmh: float
    speed_sd_kmh: float
    excitation_deg: float
    status: str
    settled: bool
    reason: str
    amplitude_deg: dict[str, float | None] = field(default_factory=dict)
    sigma_deg: dict[str, float | None] = field(default_factory=dict)
    previous_deg: dict[str, float | None] = field(default_factory=dict)
    frequency_hz: float | None = None
    frequency_sigma_hz: float | None = None
    windows_s: list[list[float]] = field(default_factory=list)
    harmonics: int = 0


@dataclass
class Reduction:
    """The reduction of one log: the file (name, format, size, SHA-256), the channel map, the
    sensor noise σ, offsets and noise floor per wheel (deg), the holds and the calibration
    rows (the calibration CSV's columns), notes."""

    file: dict
    channel_map: dict
    rate_hz: float
    noise_sigma_deg: dict[str, float]
    offset_deg: dict[str, float]
    noise_floor_deg: float
    speed_noise_kmh: float
    holds: list[HoldResult]
    rows: list[dict]
    notes: list[str]
    settings: dict

    def to_dict(self) -> dict:
        return asdict(self)

    def rows_csv(self) -> str:
        """The rows as calibration CSV text, with a comment header naming the file."""
        cols = ["quantity", "speed_kmh", "mu", "excitation_deg", "wheel", "value", "sigma"]
        buf = io.StringIO()
        buf.write(f"# reduced from {self.file['name']} (sha256 {self.file['sha256']})\n")
        for n in self.notes:
            buf.write(f"# {n}\n")
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(cols)
        for r in self.rows:
            w.writerow(["" if r.get(c) is None else r[c] for c in cols])
        return buf.getvalue()


def find_holds(
    t: np.ndarray, speed: np.ndarray, tol: float, min_s: float
) -> tuple[list[tuple[int, int]], tuple[float, float]]:
    """Holds as (i0, i1) sample ranges (i1 exclusive), and the longest steady stretch shorter
    than ``min_s`` as (duration s, start s). Pass 1: runs of 0.1 s blocks where a sliding
    window of ``min_s`` stays within a range of 2·tol; pass 2: in each run, the longest stretch
    of blocks within ±tol of the run's median."""
    from collections import deque

    dt = float(np.median(np.diff(t)))
    nb = max(1, int(round(0.1 / dt)))
    m = speed.size // nb
    blocks = speed[: m * nb].reshape(m, nb).mean(axis=1)
    need = max(1, int(math.ceil(min_s / (nb * dt) - 1e-9)))
    runs: list[tuple[int, int]] = []
    qmax: deque[int] = deque()
    qmin: deque[int] = deque()
    i, run_start, longest = 0, -1, (0, 0)
    for j in range(m):
        while qmax and blocks[qmax[-1]] <= blocks[j]:
            qmax.pop()
        qmax.append(j)
        while qmin and blocks[qmin[-1]] >= blocks[j]:
            qmin.pop()
        qmin.append(j)
        while blocks[qmax[0]] - blocks[qmin[0]] > 2 * tol:
            i += 1
            while qmax[0] < i:
                qmax.popleft()
            while qmin[0] < i:
                qmin.popleft()
        if j + 1 - i >= need:
            run_start = i if run_start < 0 else run_start
        else:
            if run_start >= 0:
                runs.append((run_start, j))
                run_start = -1
            if j + 1 - i > longest[0]:
                longest = (j + 1 - i, i)
    if run_start >= 0:
        runs.append((run_start, m))
    holds = []
    for a, b in runs:
        ok = np.abs(blocks[a:b] - np.median(blocks[a:b])) <= tol
        d = np.diff(np.concatenate([[0], ok.astype(np.int8), [0]]))
        st, en = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
        k = int(np.argmax(en - st))
        if en[k] - st[k] >= need:
            holds.append(((a + st[k]) * nb, (a + en[k]) * nb))
        elif en[k] - st[k] > longest[0]:
            longest = (int(en[k] - st[k]), a + int(st[k]))
    short = (longest[0] * nb * dt, float(t[min(longest[1] * nb, t.size - 1)]))
    return holds, short


def _histogram(speed: np.ndarray) -> str:
    hi = max(10.0, float(np.nanmax(speed)))
    edges = np.arange(0.0, hi + 10.0, 10.0)
    counts, _ = np.histogram(speed, edges)
    share = counts / max(1, speed.size)
    return ", ".join(
        f"{edges[k]:g}–{edges[k + 1]:g} km/h {100 * share[k]:.0f} %"
        for k in range(counts.size)
        if counts[k]
    )


def _quiet_offset(x: np.ndarray, rate: float, sigma: float) -> tuple[float | None, int]:
    nb = max(8, int(round(rate)))
    m = x.size // nb
    if m == 0 or sigma <= 0:
        return None, 0
    blocks = x[: m * nb].reshape(m, nb)
    quiet = blocks.std(axis=1) < 1.5 * sigma
    if np.count_nonzero(quiet) < 2:
        return None, 0
    return float(np.median(blocks[quiet].mean(axis=1))), int(np.count_nonzero(quiet))


def reduce_log(
    log: Log,
    wheels: Sequence[str],
    axles: Mapping[str, Sequence[str]],
    speed: str | None = None,
    channels: Mapping[str, str] | None = None,
    units: Mapping[str, str] | None = None,
    settings: ReductionSettings = ReductionSettings(),
    progress: Callable[[float, str], None] | None = None,
) -> Reduction:
    """Map the channels, put them in edge units and reduce (module docstring)."""
    cmap = build_map(log, wheels, axles, speed, channels)
    sig = resolve(log, cmap, units)
    file = {"name": log.name, "format": log.format, "size": log.size, "sha256": log.sha256}
    file["channels"] = log.listing()
    return reduce_signals(sig, cmap, file, settings, progress)


def reduce_signals(
    sig: Signals,
    cmap: ChannelMap,
    file: dict,
    settings: ReductionSettings = ReductionSettings(),
    progress: Callable[[float, str], None] | None = None,
) -> Reduction:
    """The reduction of signals already in edge units (module docstring)."""
    s = settings
    t, v = sig.t, sig.speed_kmh
    rate = sig.rate_hz
    wheels = list(sig.angles_deg)
    spans, short = find_holds(t, v, s.speed_tol_kmh, s.hold_min_s)
    if not spans:
        if short[0] >= 2.0:
            raise HoldTooShortError(
                "holds",
                f"no hold of at least {s.hold_min_s:g} s within ±{s.speed_tol_kmh:g} km/h: the "
                f"longest steady stretch is {short[0]:.1f} s (from t = {short[1]:.1f} s); "
                "hold each speed longer, or lower the minimum hold",
            )
        raise NoHoldError(
            "holds",
            f"no steady hold found (±{s.speed_tol_kmh:g} km/h for {s.hold_min_s:g} s); "
            f"speed histogram: {_histogram(v)}",
        )
    sig_n = {w: noise_sigma(sig.angles_deg[w]) for w in wheels}
    sig_v = noise_sigma(v)
    notes = []
    offsets: dict[str, float] = {}
    pending = []
    for w in wheels:
        off, nq = _quiet_offset(sig.angles_deg[w], rate, sig_n[w])
        if off is None:
            pending.append(w)
        else:
            offsets[w] = off
    if offsets:
        notes.append("offsets from the quiet seconds of the log (straight running)")
    floor = s.floor_sigmas * max(sig_n.values())
    holds: list[HoldResult] = []
    dc: dict[str, list[float]] = {w: [] for w in wheels}
    results = []
    for k, (i0, i1) in enumerate(spans):
        if progress is not None:
            progress(k / len(spans), f"hold {k + 1} of {len(spans)}")
        results.append(_reduce_hold(k, t, v, sig, i0, i1, offsets, floor, rate, s, sig_n))
        for w, d in results[-1][1].items():
            dc[w].append(d)
    if pending:  # no quiet seconds: the holds' DC terms
        for w in pending:
            offsets[w] = float(np.mean(dc[w])) if dc[w] else 0.0
        notes.append(f"no quiet seconds for {', '.join(pending)}: offset from the holds' fits")
        results = [
            _reduce_hold(k, t, v, sig, i0, i1, offsets, floor, rate, s, sig_n)
            for k, (i0, i1) in enumerate(spans)
        ]
    holds = [r[0] for r in results]
    freqs = [h.frequency_hz for h in holds if h.status == "shimmy" and h.frequency_hz]
    if freqs and rate < s.rate_factor * max(freqs):
        raise SampleRateError(
            "log",
            f"sample rate {rate:.4g} Hz is below {s.rate_factor:g} × the shimmy frequency "
            f"{max(freqs):.3g} Hz: log at {s.rate_factor * max(freqs):.3g} Hz or more",
        )
    rows = _rows(holds, floor, s)
    notes.append(
        f"sensor noise {max(sig_n.values()):.4f} deg, noise floor {floor:.4f} deg "
        f"({s.floor_sigmas:g} sigma); speed noise {sig_v:.3f} km/h"
    )
    return Reduction(
        file=file,
        channel_map=cmap.to_dict(),
        rate_hz=rate,
        noise_sigma_deg=sig_n,
        offset_deg=offsets,
        noise_floor_deg=floor,
        speed_noise_kmh=sig_v,
        holds=holds,
        rows=rows,
        notes=notes,
        settings=asdict(s),
    )


def _reduce_hold(k, t, v, sig: Signals, i0, i1, offsets, floor, rate, s, sig_n):
    """(HoldResult, {wheel: DC of the last window}) of the samples [i0, i1)."""
    wheels = list(sig.angles_deg)
    i1 = max(i0 + 1, i1 - int(round(s.edge_s * rate)))
    tt = t[i0:i1]
    vv = v[i0:i1]
    x = {w: sig.angles_deg[w][i0:i1] - offsets.get(w, 0.0) for w in wheels}
    nk = max(1, int(round(s.kick_s * rate)))
    kick = min(float(np.max(np.abs(x[w][:nk]))) for w in wheels)
    hold = HoldResult(
        k + 1,
        float(tt[0]),
        float(tt[-1]),
        float(vv.mean()),
        float(vv.std()),
        kick,
        "not settled",
        False,
        "",
    )
    nw = int(round(s.window_s * rate))
    if tt.size - nk < 2 * nw:
        hold.reason = (
            f"hold of {tt[-1] - tt[0]:.1f} s is shorter than the kick and two "
            f"{s.window_s:g} s windows"
        )
        return hold, {}
    last = slice(tt.size - nw, tt.size)
    prev = slice(tt.size - 2 * nw, tt.size - nw)
    hold.windows_s = [
        [float(tt[prev.start]), float(tt[prev.stop - 1])],
        [float(tt[last.start]), float(tt[last.stop - 1])],
    ]
    rms_last = {w: float(np.std(x[w][last])) for w in wheels}
    if all(rms_last[w] * math.sqrt(2.0) < floor for w in wheels):
        return _decayed(hold, wheels, floor), {w: float(np.mean(x[w][last])) for w in wheels}
    # the fits on block means of at most ~200 Hz (a shimmy cycle needs no more; the box's gain
    # per harmonic is in the fit's design)
    q = max(1, int(rate // 200.0))
    box = q / rate if q > 1 else 0.0

    def dec(a: np.ndarray) -> np.ndarray:
        m = a.size // q
        return a[: m * q].reshape(m, q).mean(axis=1) if q > 1 else a

    t_last, t_prev = dec(tt[last]), dec(tt[prev])
    x_last = {w: dec(x[w][last]) for w in wheels}
    x_prev = {w: dec(x[w][prev]) for w in wheels}
    X2d = np.column_stack([np.concatenate([x_prev[w], x_last[w]]) for w in wheels])
    f0, f_sig = welch_peak(X2d, rate / q)
    f = refine_frequency(np.concatenate([t_prev, t_last]), X2d, f0, box=box)
    X_last = np.column_stack([x_last[w] for w in wheels])
    K = choose_harmonics(t_last - t_last[0], X_last, f, rate / q, box)
    hold.harmonics = K
    hold.frequency_hz, hold.frequency_sigma_hz = f, f_sig
    dcs = {}
    disagree = []
    for w in wheels:
        a = fit_cycle(t_last, x_last[w], f, K, box)
        b = fit_cycle(t_prev, x_prev[w], f, K, box)
        hold.amplitude_deg[w], hold.sigma_deg[w], hold.previous_deg[w] = (
            a.amplitude,
            a.sigma,
            b.amplitude,
        )
        dcs[w] = a.dc
        tol = s.atol_deg + s.rtol * a.amplitude + 3.0 * math.hypot(a.sigma, b.sigma)
        if abs(a.amplitude - b.amplitude) > tol:
            disagree.append(f"{w} {b.amplitude:.3f} -> {a.amplitude:.3f} deg")
    if all(hold.amplitude_deg[w] < floor for w in wheels):
        return _decayed(hold, wheels, floor), dcs
    if disagree:
        hold.reason = "not settled: the last two windows disagree (" + "; ".join(disagree) + ")"
        return hold, dcs
    hold.status, hold.settled = "shimmy", True
    return hold, dcs


def _decayed(hold: HoldResult, wheels: list[str], floor: float) -> HoldResult:
    hold.status, hold.settled = "decayed", True
    hold.reason = f"the swing ended below the noise floor {floor:.3f} deg (straight running)"
    hold.frequency_hz = hold.frequency_sigma_hz = None
    for w in wheels:
        hold.amplitude_deg[w], hold.sigma_deg[w], hold.previous_deg[w] = 0.0, None, None
    return hold


def _rows(holds: list[HoldResult], floor: float, s: ReductionSettings) -> list[dict]:
    """Calibration rows of the settled holds (the calibration CSV's columns)."""
    out = []
    for h in holds:
        base = {
            "speed_kmh": round(h.speed_kmh, 3),
            "mu": s.mu,
            "excitation_deg": round(h.excitation_deg, 4),
        }
        if h.status == "shimmy":
            for w, a in h.amplitude_deg.items():
                out.append(
                    {
                        "quantity": "amplitude_deg",
                        **base,
                        "wheel": w,
                        "value": round(float(a), 5),
                        "sigma": float(f"{h.sigma_deg[w]:.3g}"),
                        "hold": h.index,
                    }
                )
            if h.frequency_hz:
                out.append(
                    {
                        "quantity": "frequency_hz",
                        **base,
                        "wheel": None,
                        "value": round(h.frequency_hz, 5),
                        "sigma": float(f"{h.frequency_sigma_hz:.3g}"),
                        "hold": h.index,
                    }
                )
        elif h.status == "decayed":
            out.append(
                {
                    "quantity": "decay_kmh",
                    "speed_kmh": None,
                    "mu": s.mu,
                    "excitation_deg": base["excitation_deg"],
                    "wheel": None,
                    "value": base["speed_kmh"],
                    "sigma": s.speed_tol_kmh,
                    "hold": h.index,
                }
            )
    return out
