"""``shimmy map``: a design-space map (e.g. caster × μ at a speed) on any chunk runner."""

from __future__ import annotations

import argparse
import json
import sys

from app.ranges import parse_range
from dynamics import ParameterError, get_model

from .common import Progress, parse_mu, parse_overrides
from .tyre_option import tyre_param_set


def _axis(text: str, flag: str):
    from dynamics.maps import MapAxis

    if "=" not in text:
        raise ParameterError(flag, "use NAME=lo:hi:step (NAME: a parameter, mu or speed_kmh)")
    name, rng = text.split("=", 1)
    return MapAxis(name.strip(), parse_range(rng, name.strip()))


def cmd_map(args: argparse.Namespace) -> int:
    from dynamics.maps import plot_map, run_map
    from dynamics.runners import get_runner

    model = get_model(args.model)
    ps = tyre_param_set(model, args, parse_overrides(args.set))
    ps = model.with_adhesion(ps, parse_mu(args.mu))
    x, y = _axis(args.x, "x"), _axis(args.y, "y")
    for ax in (x, y):
        if ax.name not in ("mu", "speed_kmh"):
            ps.resolve(ax.name)  # unknown names fail here, naming the axis parameter
    speeds = parse_range(args.speed, "speed") if args.speed else []
    excs = parse_range(args.excitations, "excitations")
    runner = get_runner(args.executor, args.scheduler)
    bar = Progress("map", args.progress)
    try:
        rep = run_map(model, ps, x, y, speeds, excs, runner=runner, progress=bar)
    finally:
        bar.close()
        runner.close()
    if args.out:
        with open(args.out, "wb") as fh:
            fh.write(rep.to_npz())
    if args.plot:
        plot_map(rep, args.plot)
    if args.json:
        json.dump(rep.summary(), sys.stdout)
        sys.stdout.write("\n")
    else:
        s = rep.summary()
        print(
            f"{s['cases']} cases in {s['wall_seconds']:.1f} s; failed {s['failed_cases']}, "
            f"not converged {s['unconverged_cases']}"
        )
        for a in rep.axles:
            frac = 100 * s["coexistence_fraction"][a]
            amp = s["max_amplitude_deg"][a]
            print(f"{a}: max amplitude {amp:.3f} deg, coexistence on {frac:.0f} % of the map")
    return 0


def register(sub, add_common) -> None:
    p = sub.add_parser("map", help="design-space map of amplitude and coexistence")
    add_common(p)
    p.add_argument("--x", required=True, help="x axis NAME=lo:hi:step, e.g. caster_deg=0.5:4:0.25")
    p.add_argument("--y", required=True, help="y axis, e.g. mu=0.4:0.8:0.05 or speed_kmh=5:100:5")
    p.add_argument("--speed", help="speed(s) in km/h when no axis is the speed")
    p.add_argument("--excitations", default="2,10", help="initial excitations (deg)")
    p.add_argument(
        "--executor",
        default="local",
        choices=["local", "inline"],
        help="local process pool (default) or in-process",
    )
    p.add_argument("--scheduler", help="Dask scheduler address (else DASK_SCHEDULER_ADDRESS)")
    p.add_argument("--out", help="write the arrays to FILE.npz (compressed)")
    p.add_argument("--plot", help="write the heat map to FILE.png or .svg")
    p.set_defaults(func=cmd_map)
