"""``shimmy trajectory``: one run at a speed and excitation; kingpin angles vs time, and the
vehicle path (Y, ψ integrated) for models that have one (the whole-vehicle model)."""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from dynamics import KMH, ParameterError, get_model

from .common import parse_mu, parse_overrides
from .tyre_option import tyre_param_set


def cmd_trajectory(args: argparse.Namespace) -> int:
    from dynamics.simulate import trajectory
    from dynamics.vehicle_path import plot_serpentine, serpentine_path

    model = get_model(args.model)
    ps = tyre_param_set(model, args, parse_overrides(args.set))
    ps = model.with_adhesion(ps, parse_mu(args.mu))
    if not (0 <= args.speed <= 400):
        raise ParameterError("speed", f"{args.speed} km/h outside [0, 400] km/h")
    if not (0 < args.t_end <= 600):
        raise ParameterError("t_end", f"{args.t_end} s outside (0, 600] s")
    v = args.speed * KMH
    x0 = model.excite(math.radians(args.excitation), ps)
    every = max(1, int(round(args.sample / 1e-3)))
    t, X, msg = trajectory(model, x0, model.pvec(ps, v), args.t_end, record_every=every)
    out = {
        "model": model.name,
        "speed_kmh": args.speed,
        "excitation_deg": args.excitation,
        "status": msg,
        "t_s": t.tolist(),
    }
    for w in model.wheels:
        out[f"{w}_deg"] = np.degrees(X[:, model.state_index(w)]).tolist()
    path = None
    if model.vehicle_path is not None:
        path = serpentine_path(
            model, ps, v, math.radians(args.excitation), args.t_end, record_every=every
        )
        out.update(
            {
                "X_m": path.X.tolist(),
                "Y_m": path.Y.tolist(),
                "psi_deg": np.degrees(path.psi).tolist(),
            }
        )
    if args.plot:
        if path is not None:
            plot_serpentine(path, args.plot)
        else:
            _plot_angles(model, t, X, args)
    if args.json:
        json.dump(out, sys.stdout)
        sys.stdout.write("\n")
    else:
        tail = t >= t[-1] - 3.0
        print(f"{model.name} at {args.speed:g} km/h, excitation {args.excitation:g}°: {msg}")
        for w in model.wheels:
            a = np.degrees(np.abs(X[tail, model.state_index(w)])).max()
            print(f"  {w}: max |θ| over the last 3 s {a:.3f}°")
        if path is not None:
            yaw = np.degrees(path.psi[-1])
            print(f"  lateral offset at the end {path.Y[-1]:.3f} m, yaw {yaw:.3f}°")
    return 0


def _plot_angles(model, t, X, args) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 3.5))
    for w in model.wheels:
        ax.plot(t, np.degrees(X[:, model.state_index(w)]), lw=0.8, label=w)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("kingpin angle (deg)")
    ax.set_title(f"{model.name}: {args.speed:g} km/h, excitation {args.excitation:g}°")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(args.plot, dpi=110)
    plt.close(fig)


def register(sub, add_common) -> None:
    p = sub.add_parser("trajectory", help="one run: angles vs time and the vehicle path")
    add_common(p)
    p.add_argument("--speed", type=float, required=True, help="speed (km/h)")
    p.add_argument("--excitation", type=float, default=10.0, help="initial excitation (deg)")
    p.add_argument("--t-end", type=float, default=10.0, help="simulated time (s)")
    p.add_argument("--sample", type=float, default=0.01, help="output sample interval (s)")
    p.add_argument("--plot", help="write the figure to FILE.png or .svg")
    p.set_defaults(func=cmd_trajectory)
