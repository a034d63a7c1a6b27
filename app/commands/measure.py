"""``shimmy measure``: a measured log (MF4, TDMS, CSV) reduced to calibration rows.

Examples::

    shimmy measure examples/measurements/synthetic_M60.mf4 --list
    shimmy measure LOG.mf4 --speed VehSpd --channel theta1=KpAng_A1R --out rows.csv --plot log.png
    shimmy measure LOG.csv --unit KpAng_A1R=deg --json

The reduction lives in :mod:`optimizer.calibration.measurement`; this module parses the options
and prints. ``shimmy calibrate --log`` uses :func:`reduce_from_args` too.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from dynamics import get_model

__all__ = ["add_log_options", "cmd_measure", "measurement_data", "reduce_from_args", "register"]


def add_log_options(p: argparse.ArgumentParser) -> None:
    """The channel-map and reduction options shared by ``measure`` and ``calibrate --log``."""
    p.add_argument("--speed", metavar="CH", help="speed channel (default: guessed from names)")
    p.add_argument(
        "--channel",
        action="append",
        metavar="WHEEL=CH",
        help="angle channel of a wheel (names: shimmy models -v), repeatable",
    )
    p.add_argument(
        "--unit",
        action="append",
        metavar="NAME=UNIT",
        help="unit of a channel (or role) without one in the file: deg, rad, km/h, m/s, mph",
    )
    p.add_argument("--hold-min", type=float, metavar="S", help="minimum hold (s, default 10)")
    p.add_argument(
        "--speed-tol", type=float, metavar="KMH", help="hold speed tolerance (±km/h, default 1)"
    )


def reduce_from_args(args: argparse.Namespace, model, log_path: str):
    """(log, signals, channel map, reduction) of the log named on the command line."""
    from optimizer.calibration.measurement import ReductionSettings, parse_pairs, read_log
    from optimizer.calibration.measurement.channels import build_map, resolve
    from optimizer.calibration.measurement.reduce import reduce_signals

    log = read_log(log_path)
    cmap = build_map(
        log, model.wheels, model.axles, args.speed, parse_pairs(args.channel, "channel")
    )
    sig = resolve(log, cmap, parse_pairs(args.unit, "unit"))
    settings = ReductionSettings().with_(
        hold_min_s=args.hold_min, speed_tol_kmh=args.speed_tol, mu=args.mu
    )
    file = {"name": log.name, "format": log.format, "size": log.size, "sha256": log.sha256}
    file["channels"] = log.listing()
    return log, sig, cmap, reduce_signals(sig, cmap, file, settings)


def measurement_data(args: argparse.Namespace, model):
    """(calibration data, measurement section) of ``--log``: the reduced rows, checked like a
    CSV's, and the reduction's dict (file name, format, size, SHA-256, channels, hold table)."""
    from optimizer.calibration import parse_rows

    log, _, _, red = reduce_from_args(args, model, args.log)
    rows = [{k: v for k, v in r.items() if k != "hold" and v is not None} for r in red.rows]
    if not rows:
        from optimizer.calibration.measurement import NoHoldError

        raise NoHoldError("holds", f"{log.name}: no settled hold gave a calibration row")
    data = parse_rows(rows, model, source=log.name)
    return data, red


def _f(x, fmt: str = ".3f") -> str:
    return "—" if x is None else format(x, fmt)


def print_holds(red) -> None:
    """The hold table: start, end, speed ± sd, kick, amplitude ± σ per wheel, frequency ± σ,
    status and reason."""
    wheels = list(red.offset_deg)
    head = "  hold  start s   end s  speed km/h      kick°  " + "  ".join(
        f"{w + ' deg':>15}" for w in wheels
    )
    print(head + "   frequency Hz      status")
    for h in red.holds:
        amps = "  ".join(
            f"{_f(h.amplitude_deg.get(w)):>7}±{_f(h.sigma_deg.get(w), '.4f'):<7}" for w in wheels
        )
        fr = f"{_f(h.frequency_hz, '.4f')}±{_f(h.frequency_sigma_hz, '.4f')}"
        speed = f"{h.speed_kmh:>6.2f}±{h.speed_sd_kmh:<4.2f}"
        print(
            f"  {h.index:>4} {h.start_s:>8.1f} {h.end_s:>7.1f} {speed}"
            f" {h.excitation_deg:>7.3f}  {amps} {fr:>15}  {h.status}"
            + (f"  ({h.reason})" if h.reason and h.status != "decayed" else "")
        )


def _print_listing(log, guess: dict) -> None:
    print(f"{log.name}: {log.format.upper()}, {log.size} bytes, sha256 {log.sha256[:16]}…")
    cols = f"{'rate Hz':>9} {'duration s':>11} {'min':>10} {'max':>10}"
    print(f"  {'channel':<24} {'unit':<8} {cols}")
    for c in log.listing():
        print(
            f"  {c['name']:<24} {c['unit'] or '—':<8} {c['rate_hz']:>9.4g} "
            f"{c['duration_s']:>11.2f} {_f(c['min'], '.4g'):>10} {_f(c['max'], '.4g'):>10}"
        )
    if guess:
        opts = [f"--speed {c}" if r == "speed" else f"--channel {r}={c}" for r, c in guess.items()]
        print("  guessed map: " + " ".join(opts))


def cmd_measure(args: argparse.Namespace) -> int:
    from optimizer.calibration.measurement import guess_map, read_log

    model = get_model(args.model)
    if args.list:
        log = read_log(args.log)
        guess = guess_map(log, model.wheels, model.axles)
        if args.json:
            d = {
                "file": {"name": log.name, "format": log.format, "size": log.size},
                "sha256": log.sha256,
                "channels": log.listing(),
                "guessed_map": guess,
            }
            json.dump(d, sys.stdout, allow_nan=False)
            sys.stdout.write("\n")
        else:
            _print_listing(log, guess)
        return 0
    log, sig, cmap, red = reduce_from_args(args, model, args.log)
    if args.out:
        Path(args.out).write_text(red.rows_csv())
    if args.plot:
        from optimizer.calibration.measurement.plot import plot_reduction

        plot_reduction(sig, red, args.plot)
    if args.json:
        json.dump(red.to_dict(), sys.stdout, allow_nan=False)
        sys.stdout.write("\n")
        return 0
    print(f"{log.name}: {log.format.upper()}, {log.size} bytes, sha256 {log.sha256[:16]}…")
    mapped = " ".join(
        f"{r}={c}" + ("*" if r in cmap.guessed else "")
        for r, c in [("speed", cmap.speed), *cmap.wheels.items()]
    )
    print(f"  channels: {mapped}" + ("  (* guessed from the names)" if cmap.guessed else ""))
    print(
        "  offsets deg: "
        + ", ".join(f"{w} {o:+.4f}" for w, o in red.offset_deg.items())
        + f"; noise {max(red.noise_sigma_deg.values()):.4f} deg, floor "
        f"{red.noise_floor_deg:.3f} deg; {red.rate_hz:.4g} Hz"
    )
    print_holds(red)
    n = len(red.rows)
    print(f"  {n} rows" + (f" written to {args.out}" if args.out else " (--out FILE writes them)"))
    return 0


def register(subparsers, add_common) -> None:
    p = subparsers.add_parser("measure", help="reduce a measured log to calibration rows")
    add_common(p)
    p.add_argument("log", help="the log: MF4, TDMS or CSV (the format is read from the bytes)")
    add_log_options(p)
    p.add_argument("--list", action="store_true", help="list the channels and the guessed map")
    p.add_argument("--out", metavar="FILE", help="write the rows as calibration CSV")
    p.add_argument("--plot", metavar="FILE", help="write the trace figure (PNG or SVG)")
    p.set_defaults(func=cmd_measure)
