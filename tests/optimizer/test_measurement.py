"""Measured logs: readers (MF4, TDMS, CSV), units and channel map, the reduction of holds, and
every bad input's clear error.

The example log (``examples/measurements``) was made by the model itself at M = 60 N·m with noise
and offsets; ``truth.json`` holds the sweep protocol's settled amplitudes of each hold, an
independent computation (the compiled protocol run) from the reduction's harmonic fits.
"""

from __future__ import annotations

import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from optimizer.calibration.measurement import (
    ChannelNotFoundError,
    HoldTooShortError,
    LogCorruptError,
    LogFormatError,
    MeasurementError,
    NaNRunError,
    NoHoldError,
    SampleRateError,
    TimeBaseError,
    UnitError,
    build_map,
    detect_format,
    guess_map,
    read_log,
    read_log_bytes,
    reduce_log,
)
from optimizer.calibration.measurement.channels import ChannelMap, Signals
from optimizer.calibration.measurement.cycle import fit_cycle, welch_peak
from optimizer.calibration.measurement.readers import parse_header
from optimizer.calibration.measurement.reduce import ReductionSettings, reduce_signals

ROOT = Path(__file__).resolve().parents[2]
EX = ROOT / "examples" / "measurements"
TRUTH = json.loads((EX / "truth.json").read_text())
WHEELS = ("theta1", "theta2", "theta3", "theta4")
AXLES = {"axle1": ("theta1", "theta2"), "axle2": ("theta3", "theta4")}


def _csv_text(t, cols: dict[str, tuple[str | None, np.ndarray]], time_head="time [s]") -> str:
    head = [time_head] + [n if u is None else f"{n} [{u}]" for n, (u, _) in cols.items()]
    buf = io.StringIO()
    buf.write(",".join(head) + "\n")
    np.savetxt(buf, np.column_stack([t] + [v for _, v in cols.values()]), fmt="%.5f", delimiter=",")
    return buf.getvalue()


def _example_columns():
    log = read_log(EX / "synthetic_M60.mf4")
    t = log.channels["VehSpd"].t
    return t, {n: (c.unit, c.values) for n, c in log.channels.items()}


@pytest.fixture(scope="module")
def tdms_path(tmp_path_factory):
    from nptdms import ChannelObject, TdmsWriter

    t, cols = _example_columns()
    path = tmp_path_factory.mktemp("tdms") / "synthetic_M60.tdms"
    with TdmsWriter(str(path)) as w:
        w.write_segment(
            [
                ChannelObject(
                    "log", n, v, properties={"unit_string": u, "wf_increment": float(t[1] - t[0])}
                )
                for n, (u, v) in cols.items()
            ]
        )
    return path


def _reduce(path):
    return reduce_log(read_log(path), WHEELS, AXLES)


@pytest.fixture(scope="module")
def reductions(tdms_path):
    return {
        "mf4": _reduce(EX / "synthetic_M60.mf4"),
        "csv": _reduce(EX / "synthetic_M60.csv"),
        "tdms": _reduce(tdms_path),
    }


# --- the acceptance on the example log ----------------------------------------------------


@pytest.mark.parametrize("fmt", ["mf4", "csv", "tdms"])
def test_reduced_amplitudes_match_the_model(reductions, fmt):
    """Every hold found, decays told from shimmy, settled amplitudes within 2 % or 0.05° of
    the protocol's, and the noise bias (mean error over holds and wheels) at most 0.01°."""
    red = reductions[fmt]
    assert red.file["format"] == fmt
    truth = TRUTH["holds"]
    assert len(red.holds) == len(truth) >= 8
    errors = []
    for h, tr in zip(red.holds, truth):
        assert abs(h.start_s - tr["start_s"]) < 1.0 and abs(h.speed_kmh - tr["speed_kmh"]) < 0.1
        assert abs(h.excitation_deg - tr["excitation_deg"]) < 0.1
        assert h.status == ("decayed" if tr["decayed"] else "shimmy"), (h.index, h.reason)
        if tr["decayed"]:
            continue
        for w in WHEELS:
            a, ref = h.amplitude_deg[w], tr["settled_deg"][w]
            assert abs(a - ref) <= max(0.02 * ref, 0.05), (h.index, w, a, ref)
            errors.append(a - ref)
    assert len(errors) >= 20
    assert abs(float(np.mean(errors))) <= 0.01
    assert max(abs(e) for e in errors) < 0.02


def test_raw_max_would_be_biased(reductions):
    """The estimator matters: the raw max |θ| over the noisy last window overstates the
    protocol's amplitude by several noise σ (0.02°), the fit does not."""
    log = read_log(EX / "synthetic_M60.mf4")
    red = reductions["mf4"]
    names = dict(zip(WHEELS, ("KpAng_A1R", "KpAng_A1L", "KpAng_A2R", "KpAng_A2L")))
    raw = []
    for h, tr in zip(red.holds, TRUTH["holds"]):
        if h.status != "shimmy":
            continue
        a, b = h.windows_s[1]
        for w in WHEELS:
            ch = log.channels[names[w]]
            m = (ch.t >= a) & (ch.t <= b)
            raw.append(np.max(np.abs(ch.values[m] - red.offset_deg[w])) - tr["settled_deg"][w])
    assert np.mean(raw) > 0.03


def test_offsets_noise_and_floor(reductions):
    red = reductions["mf4"]
    names = dict(zip(WHEELS, TRUTH["offsets_deg"].values()))
    for w in WHEELS:
        assert abs(red.offset_deg[w] - names[w]) < 0.002
        assert abs(red.noise_sigma_deg[w] - TRUTH["noise_deg"]) < 0.002
    assert red.noise_floor_deg == pytest.approx(5 * max(red.noise_sigma_deg.values()))
    assert abs(red.speed_noise_kmh - TRUTH["noise_kmh"]) < 0.02


def test_rows_are_calibration_rows(reductions, dual):
    """The rows parse as calibration CSV; decays are censored decay_kmh rows; a shimmy hold
    gives one amplitude row per wheel and one frequency row."""
    from optimizer.calibration import parse_csv

    red = reductions["csv"]
    data = parse_csv(red.rows_csv(), dual)
    q = [r.quantity for r in data.rows]
    n_shimmy = sum(h.status == "shimmy" for h in red.holds)
    n_decay = sum(h.status == "decayed" for h in red.holds)
    assert q.count("amplitude_deg") == 4 * n_shimmy
    assert q.count("frequency_hz") == n_shimmy
    assert q.count("decay_kmh") == n_decay == 4
    for r in data.rows:
        if r.quantity == "decay_kmh":
            assert r.sigma == 1.0 and r.excitation_deg is not None


# --- the cycle fit and the frequency on closed forms ---------------------------------------


def test_harmonic_fit_is_unbiased_on_a_known_cycle():
    """y = a sin φ + b sin 3φ (a flat-topped cycle): max |y| on a fine phase grid is the truth.
    Over 40 noise draws (σ 0.02°) the mean error is within 0.002° and σ is honest."""
    a, b, f, fs = 3.0, 0.25, 1.7, 200.0
    t = np.arange(0, 3.0, 1 / fs)
    y = a * np.sin(2 * math.pi * f * t) + b * np.sin(6 * math.pi * f * t)
    ph = np.linspace(0, 2 * math.pi, 100001)
    true = float(np.max(np.abs(a * np.sin(ph) + b * np.sin(3 * ph))))
    rng = np.random.default_rng(3)
    est, sig = [], []
    for _ in range(40):
        fit = fit_cycle(t, y + rng.normal(0, 0.02, t.size), f, 11)
        est.append(fit.amplitude)
        sig.append(fit.sigma)
    err = np.array(est) - true
    assert abs(err.mean()) < 0.002
    assert 0.5 < np.std(err) / np.mean(sig) < 2.0


def test_welch_peak_finds_the_frequency():
    fs = 200.0
    t = np.arange(0, 6.0, 1 / fs)
    x = np.sin(2 * math.pi * 1.734 * t) + np.random.default_rng(0).normal(0, 0.02, t.size)
    f, s = welch_peak(x[:, None], fs)
    assert abs(f - 1.734) < max(3 * s, 0.003) and 0 < s < 0.01


def _signals(t, speed, angle, rate):
    return Signals(t, speed, {"theta1": angle}, rate, {})


def test_growing_swing_is_not_settled():
    """A swing still growing at the end of the hold (closed form) is 'not settled', with
    the two windows' amplitudes in the reason, and gives no row."""
    fs = 200.0
    t = np.arange(0, 20.0, 1 / fs)
    amp = 1.0 + 0.05 * t
    y = amp * np.sin(2 * math.pi * 1.5 * t)
    y[: int(fs)] = 0.0
    y = y + np.random.default_rng(1).normal(0, 0.02, t.size)
    pad = np.zeros(int(5 * fs))
    tt = np.arange(t.size + 2 * pad.size) / fs
    sp = np.concatenate([np.full(pad.size, 20.0), np.full(t.size, 40.0), np.full(pad.size, 60.0)])
    sig = _signals(tt, sp, np.concatenate([pad, y, pad]), fs)
    red = reduce_signals(sig, ChannelMap("v", {"theta1": "a"}), {"name": "x"})
    (h,) = red.holds
    assert h.status == "not settled" and not h.settled
    assert "last two windows disagree" in h.reason
    assert red.rows == []


# --- units and the channel map -------------------------------------------------------------


def test_header_units():
    assert parse_header("VehSpd [km/h]") == ("VehSpd", "km/h")
    assert parse_header("theta1_deg") == ("theta1", "deg")
    assert parse_header("speed (m/s)") == ("speed", "m/s")
    assert parse_header("KpAng_A1R") == ("KpAng_A1R", None)
    assert parse_header("v_mph") == ("v", "mph")


def test_default_map_from_names():
    log = read_log(EX / "synthetic_M60.csv")
    guess = guess_map(log, WHEELS, AXLES)
    assert guess == {
        "speed": "VehSpd",
        "theta1": "KpAng_A1R",
        "theta2": "KpAng_A1L",
        "theta3": "KpAng_A2R",
        "theta4": "KpAng_A2L",
    }
    cmap = build_map(log, WHEELS, AXLES, channels={"theta1": "KpAng_A1L", "theta2": "KpAng_A1R"})
    assert cmap.wheels["theta1"] == "KpAng_A1L" and "theta1" not in cmap.guessed


def test_units_are_converted(reductions):
    """The same log in m/s and rad (and one channel without a unit, given by --unit) reduces to
    the same amplitudes and speeds."""
    t, cols = _example_columns()
    conv = {"VehSpd": ("m/s", cols["VehSpd"][1] / 3.6)}
    for n in ("KpAng_A1R", "KpAng_A1L", "KpAng_A2R"):
        conv[n] = ("rad", np.radians(cols[n][1]))
    conv["KpAng_A2L"] = (None, cols["KpAng_A2L"][1])
    log = read_log_bytes(_csv_text(t, conv).encode(), "si.csv")
    with pytest.raises(UnitError, match="--unit KpAng_A2L=deg"):
        reduce_log(log, WHEELS, AXLES)
    red = reduce_log(log, WHEELS, AXLES, units={"KpAng_A2L": "deg"})
    ref = reductions["mf4"]
    for h, r in zip(red.holds, ref.holds):
        assert h.speed_kmh == pytest.approx(r.speed_kmh, abs=0.01)
        for w in WHEELS:
            assert h.amplitude_deg[w] == pytest.approx(r.amplitude_deg[w], abs=2e-3)
    mph = read_log_bytes(
        _csv_text(t, {**cols, "VehSpd": ("mph", cols["VehSpd"][1] / 1.609344)}).encode(), "x"
    )
    h0 = reduce_log(mph, WHEELS, AXLES).holds[0]
    assert h0.speed_kmh == pytest.approx(ref.holds[0].speed_kmh, abs=0.01)


# --- bad input: each a clear error ---------------------------------------------------------


def test_not_a_log():
    with pytest.raises(LogFormatError, match="not an MF4, TDMS or CSV"):
        read_log_bytes(b"\x89PNG\r\n\x1a\n" + bytes(200), "x.mf4")
    assert detect_format(b"MDF     4.10") == "mf4"
    assert detect_format(b"TDSm\x00") == "tdms"


def test_truncated_mf4():
    data = (EX / "synthetic_M60.mf4").read_bytes()
    with pytest.raises(LogCorruptError, match="truncated or corrupt MF4"):
        read_log_bytes(data[:5000], "cut.mf4")


def test_channel_not_in_file():
    log = read_log(EX / "synthetic_M60.csv")
    with pytest.raises(ChannelNotFoundError, match="did you mean 'KpAng_A1R'"):
        reduce_log(log, WHEELS, AXLES, channels={"theta1": "KpAng_A1"})
    with pytest.raises(ChannelNotFoundError, match="unknown wheel"):
        reduce_log(log, WHEELS, AXLES, channels={"theta9": "KpAng_A1R"})


def test_angle_in_unknown_units():
    t, cols = _example_columns()
    cols["KpAng_A1R"] = ("V", cols["KpAng_A1R"][1])
    log = read_log_bytes(_csv_text(t, cols).encode(), "volts.csv")
    with pytest.raises(UnitError, match="'KpAng_A1R' is in 'V', not an angle unit"):
        reduce_log(log, WHEELS, AXLES)


def test_time_not_monotonic():
    text = "time [s],v [km/h],theta1 [deg]\n0,1,0\n0.01,1,0\n0.005,1,0\n"
    with pytest.raises(TimeBaseError, match="not monotonic at sample 2"):
        read_log_bytes(text.encode(), "t.csv")


def test_nan_run():
    t, cols = _example_columns()
    v = cols["KpAng_A2L"][1].copy()
    v[20000:20150] = np.nan
    cols["KpAng_A2L"] = ("deg", v)
    log = read_log_bytes(_csv_text(t, cols).encode().replace(b"nan", b""), "gap.csv")
    with pytest.raises(NaNRunError, match=r"150 missing .* from t = 100\.000 s"):
        reduce_log(log, WHEELS, AXLES)


def test_sample_rate_too_low():
    t, cols = _example_columns()
    k = 14  # 200 Hz / 14 = 14.3 Hz, below 10 x the ~1.5-2 Hz shimmy
    log = read_log_bytes(
        _csv_text(t[::k], {n: (u, v[::k]) for n, (u, v) in cols.items()}).encode(), "slow.csv"
    )
    with pytest.raises(SampleRateError, match="below 10 × the shimmy frequency"):
        reduce_log(log, WHEELS, AXLES)


def test_no_hold_and_hold_too_short():
    fs = 100.0
    t = np.arange(0, 60, 1 / fs)
    ramp = {"v": ("km/h", 10 + 1.5 * t), "theta1": ("deg", np.zeros_like(t))}
    log = read_log_bytes(_csv_text(t, ramp).encode(), "ramp.csv")
    with pytest.raises(NoHoldError, match=r"speed histogram: .*10–20 km/h"):
        reduce_log(log, WHEELS, AXLES)
    steps = {"v": ("km/h", 10 + 10 * np.floor(t / 6)), "theta1": ("deg", np.zeros_like(t))}
    log = read_log_bytes(_csv_text(t, steps).encode(), "steps.csv")
    with pytest.raises(HoldTooShortError, match=r"longest steady stretch is 6\.0 s"):
        reduce_log(log, WHEELS, AXLES)
    red = reduce_log(log, WHEELS, AXLES, settings=ReductionSettings(hold_min_s=5.0))
    assert len(red.holds) == 10


# --- fuzzing: only the clear error is allowed ----------------------------------------------


_GOOD = "# logger export\ntime [s];v [km/h];theta1 [deg]\n0;10;0.1\n0.01;10;0.2\n0.02;10;0.1\n"


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.text(alphabet=st.characters(codec="utf-8"), max_size=300))
def test_fuzz_csv_text(text):
    try:
        read_log_bytes(text.encode(), "fuzz.csv")
    except MeasurementError:
        pass


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, len(_GOOD) - 1), st.text(max_size=6), st.integers(0, 3))
def test_fuzz_csv_mutations(pos, insert, cut):
    text = _GOOD[:pos] + insert + _GOOD[pos + cut :]
    try:
        log = read_log_bytes(text.encode(), "fuzz.csv")
    except MeasurementError:
        return
    for ch in log.channels.values():
        assert ch.t.size == ch.values.size and np.all(np.diff(ch.t) > 0)


def test_mf4_corpus_truncated_and_bit_flipped():
    """Truncations at 30 lengths and 40 seeded bit flips of the example MF4: each either reads
    (a flip in the samples) or raises the clear error; nothing else escapes."""
    data = (EX / "synthetic_M60.mf4").read_bytes()
    rng = np.random.default_rng(7)
    corpus = [data[: int(n)] for n in np.linspace(0, len(data) - 1, 30)]
    for _ in range(40):
        b = bytearray(data)
        pos = int(rng.integers(0, min(len(b), 4096)))  # the blocks' headers and links
        b[pos] ^= 1 << int(rng.integers(0, 8))
        corpus.append(bytes(b))
    outcomes = {"read": 0, "error": 0}
    for blob in corpus:
        try:
            read_log_bytes(blob, "corrupt.mf4")
            outcomes["read"] += 1
        except MeasurementError as exc:
            assert str(exc)
            outcomes["error"] += 1
    assert outcomes["error"] >= 29


def test_the_three_forms_give_the_same_rows(reductions):
    """MF4 (float32), CSV (4 decimals) and TDMS carry the same log: their rows agree to a tenth
    of each row's σ, so the fit on one (test_measurement_fit) stands for the others."""
    ref = reductions["mf4"].rows
    for fmt in ("csv", "tdms"):
        rows = reductions[fmt].rows
        assert [(r["quantity"], r["wheel"]) for r in rows] == [
            (r["quantity"], r["wheel"]) for r in ref
        ]
        for a, b in zip(rows, ref):
            assert abs(a["value"] - b["value"]) <= 0.1 * b["sigma"], (fmt, a, b)
