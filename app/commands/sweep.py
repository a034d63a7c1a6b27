"""``shimmy sweep``: amplitude versus speed for a list of initial excitations, as a table, JSON
or a bifurcation-diagram figure."""

from __future__ import annotations

import argparse
import json
import sys

from app.ranges import parse_range
from dynamics import get_model

from .common import Progress, parse_mu, parse_overrides
from .tyre_option import tyre_param_set

__all__ = ["register", "cmd_sweep"]


def cmd_sweep(args: argparse.Namespace) -> int:
    from dynamics.sweep import run_sweep

    model = get_model(args.model)
    ps = tyre_param_set(model, args, parse_overrides(args.set))
    speeds = parse_range(args.speeds, "speeds")
    excs = parse_range(args.excitations, "excitations")
    bar = Progress("sweep", None if args.progress is None else args.progress)
    try:
        rep = run_sweep(model, ps, speeds, excs, mu=parse_mu(args.mu), progress=bar)
    finally:
        bar.close()
    if args.plot:
        from dynamics.plots import plot_sweep

        plot_sweep(rep, args.plot)
    if args.json:
        json.dump(rep.to_dict(), sys.stdout)
        sys.stdout.write("\n")
    else:
        _print_sweep(rep)
    return 0


def _print_sweep(rep) -> None:
    wheels = list(rep.amplitude_deg)
    head = "speed km/h " + " ".join(
        f"{w}@{a:g}°".rjust(12) for w in wheels for a in rep.excitations_deg
    )
    print(f"model {rep.model}, mu {rep.mu}, amplitude measure {rep.amplitude_measure} (deg)")
    print(head)
    for i, v in enumerate(rep.speeds_kmh):
        cells = []
        for w in wheels:
            for e in range(len(rep.excitations_deg)):
                a = rep.amplitude_deg[w][i][e]
                flag = "" if rep.converged[i][e] else "*"
                cells.append(("failed" if a is None else f"{a:.3f}{flag}").rjust(12))
        print(f"{v:10.2f} " + " ".join(cells))
    for axle, ivs in rep.protocol_coexistence_kmh.items():
        txt = ", ".join(f"{lo:g}-{hi:g}" for lo, hi in ivs) or "none"
        print(f"{axle}: protocol coexistence {txt} km/h; max swing {rep.max_swing_deg[axle]:.3f}°")
    if any(not c for row in rep.converged for c in row):
        print("* not converged within the time cap")
    for f in rep.failures:
        print(f"failed: {f.speed_kmh:g} km/h, {f.excitation_deg:g}°: {f.reason}")


def register(sub, add_common) -> None:
    s = sub.add_parser("sweep", help="amplitude vs speed for a list of initial excitations")
    add_common(s)
    s.add_argument("--speeds", default="5:100:0.5", help="km/h: lo:hi:step or a,b,c")
    s.add_argument("--excitations", default="2,10", help="initial kingpin excitations (deg)")
    s.add_argument("--plot", help="write the bifurcation diagram to FILE.png or FILE.svg")
    s.set_defaults(func=cmd_sweep)
