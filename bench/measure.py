"""Benchmark of the log reduction: a 30-minute log at 1 kHz with 6 channels (goal: reduced in
≤ 5 s with ≤ 1 GB RSS on 2 cores).

The log (closed form, not the model, so the benchmark measures the reduction alone): 45 holds of
36 s between 4 s ramps, speeds 10–90 km/h, half of them a settled cycle (1.5–2.3 Hz, a third
harmonic), half decayed; a speed channel, four kingpin angles and one unused channel; 0.02° and
0.1 km/h noise, offsets. It is written as MF4 to a temporary file; figures: the read (MF4 via
asammdf), the reduction (holds, offsets, fits, rows), peak RSS of the process (MB) and the load
average (wall times on a shared machine are upper figures; the CPU times of the process beside
them). Last line: JSON. Run: ``python bench/measure.py``.
"""

from __future__ import annotations

import json
import math
import os
import resource
import tempfile
import time
from pathlib import Path

import numpy as np

from optimizer.calibration.measurement import read_log, reduce_log

WHEELS = ("theta1", "theta2", "theta3", "theta4")
AXLES = {"axle1": ("theta1", "theta2"), "axle2": ("theta3", "theta4")}
RATE = 1000.0
HOLD_S, RAMP_S, HOLDS = 36.0, 4.0, 45


def make_log(seed: int = 0) -> tuple[np.ndarray, dict[str, tuple[str, np.ndarray]]]:
    rng = np.random.default_rng(seed)
    n_hold, n_ramp = int(HOLD_S * RATE), int(RAMP_S * RATE)
    speeds = 10.0 + 80.0 * rng.random(HOLDS)
    v_parts, a_parts = [], []
    prev = speeds[0]
    for k, v in enumerate(speeds):
        v_parts.append(np.linspace(prev, v, n_ramp, endpoint=False))
        a_parts.append(np.zeros((n_ramp, 4)))
        t = np.arange(n_hold) / RATE
        if k % 2 == 0:
            f = 1.5 + 0.01 * v
            amp = np.array([2.0, 1.9, 6.0, 5.8]) * (1.0 - np.exp(-t / 2.0))[:, None]
            ph = 2 * math.pi * f * t
            cyc = np.sin(ph) + 0.08 * np.sin(3 * ph)
            a_parts.append(amp * cyc[:, None])
        else:
            decay = 10.0 * np.exp(-t / 1.5) * np.sin(2 * math.pi * 1.7 * t)
            a_parts.append(np.repeat(decay[:, None], 4, axis=1))
        v_parts.append(np.full(n_hold, v))
        prev = v
    v = np.concatenate(v_parts)
    a = np.concatenate(a_parts)
    t = np.arange(v.size) / RATE
    cols = {"VehSpd": ("km/h", v + rng.normal(0, 0.1, v.size))}
    names = ("KpAng_A1R", "KpAng_A1L", "KpAng_A2R", "KpAng_A2L")
    for j, n in enumerate(names):
        cols[n] = ("deg", a[:, j] + 0.3 * (j - 1.5) + rng.normal(0, 0.02, v.size))
    cols["AccLat"] = ("m/s^2", rng.normal(0, 0.5, v.size))
    return t, cols


def write_mf4(t, cols, path: Path) -> None:
    from asammdf import MDF, Signal

    mdf = MDF(version="4.10")
    mdf.append([Signal(x.astype(np.float32), t, name=n, unit=u) for n, (u, x) in cols.items()])
    mdf.save(str(path), overwrite=True)
    mdf.close()


def main() -> None:
    t, cols = make_log()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench_30min.mf4"
        write_mf4(t, cols, path)
        size = path.stat().st_size
        del cols
        t0, c0 = time.perf_counter(), time.process_time()
        log = read_log(path)
        t1, c1 = time.perf_counter(), time.process_time()
        red = reduce_log(log, WHEELS, AXLES)
        t2, c2 = time.perf_counter(), time.process_time()
    shimmy = sum(h.status == "shimmy" for h in red.holds)
    decayed = sum(h.status == "decayed" for h in red.holds)
    out = {
        "duration_s": float(t[-1]),
        "rate_hz": RATE,
        "channels": len(log.channels),
        "samples": int(t.size),
        "file_mb": round(size / 1e6, 1),
        "holds": len(red.holds),
        "shimmy": shimmy,
        "decayed": decayed,
        "rows": len(red.rows),
        "read_s": round(t1 - t0, 2),
        "reduce_s": round(t2 - t1, 2),
        "read_and_reduce_s": round(t2 - t0, 2),
        "read_cpu_s": round(c1 - c0, 2),
        "reduce_cpu_s": round(c2 - c1, 2),
        "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        "loadavg": [round(x, 2) for x in os.getloadavg()],
        "goal": "reduce <= 5 s, RSS <= 1024 MB",
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
