"""``shimmy recommend`` in robust mode: one design over an adhesion range and uncertain
parameters, with a certified distance to the fold-of-cycles boundary and a brute-force audit.

Example::

    shimmy recommend --mu-range 0.4:0.8 --uncertain M=40:65 --json

``--mu-range LO:HI`` (every wheel) or ``LO:HI/LO:HI`` (one range per axle); ``--uncertain
NAME=LO:HI`` in the parameter's edge unit (repeatable); ``--calibration FILE.json`` takes the
95 % intervals of what ``shimmy calibrate --json`` wrote (``parameters.NAME.ci95_profile``, an
end it lacks from ``ci95``, a flat side from the fit's ``bounds``: the calibration's own
``uncertainty_box``).
``--json`` prints a list with one object: the per-adhesion recommendation's keys plus ``robust``.
"""

from __future__ import annotations

import argparse

from dynamics import ParameterError
from optimizer.uncertainty import build_box, parse_interval, parse_uncertain_text, read_calibration

__all__ = ["is_robust", "parse_mu_range", "run_robust", "print_robust", "add_robust_arguments"]


def is_robust(args: argparse.Namespace) -> bool:
    """True when the call asks for a robust recommendation."""
    return bool(args.mu_range or args.uncertain or args.calibration)


def parse_mu_range(text: str | None):
    """ "0.4:0.8" -> (0.4, 0.8); "0.4:0.8/0.5:0.9" -> [(0.4, 0.8), (0.5, 0.9)] (per axle)."""
    if text is None:
        return None
    parts = [p.strip() for p in text.split("/") if p.strip()]
    if not parts:
        raise ParameterError("mu_range", f"use LO:HI (e.g. 0.4:0.8), got {text!r}")
    ranges = [parse_interval(p, "mu_range") for p in parts]
    return ranges[0] if len(ranges) == 1 else ranges


def run_robust(args: argparse.Namespace, model, ps, bounds, speeds, options: dict, bar):
    """Validate the box (before any work) and run the robust recommendation (a
    :class:`optimizer.result.Recommendation` with ``robust``; ``shimmy recommend`` prints it
    as the API's body, or with :func:`print_robust`)."""
    from optimizer.robust_recommend import recommend_robust

    if args.mu is not None:
        raise ParameterError("mu", "give --mu (per-case designs) or --mu-range, not both")
    calibration = read_calibration(args.calibration) if args.calibration else None
    box = build_box(
        model, ps, parse_mu_range(args.mu_range), parse_uncertain_text(args.uncertain), calibration
    )
    rec = recommend_robust(
        model,
        ps,
        box,
        bounds or None,
        speeds,
        options,
        bar,
        args.seed,
        audit_samples=args.audit_samples,
    )
    return rec


def print_robust(rec) -> None:
    """A robust recommendation for people."""
    rb = rec.robust
    print(f"robust over {', '.join(rb.box)}: {rec.status}")
    for k, v in rec.recommended.items():
        print(f"  {k:<12} {rec.nominal[k]:>12.6g} -> {v:<12.6g}")
    dist = rb.distance
    print(
        f"  distance {'none' if dist is None else f'{dist:.4g}'} "
        f"(required {rb.required_distance:.4g})"
    )
    cc = rb.closest_critical
    if cc:
        pts = ", ".join(f"{k} = {v:.4g}" for k, v in cc.parameters.items())
        print(f"  closest critical point ({cc.kind}): {pts} at {cc.speed_kmh:.3g} km/h")
        print(f"  normal (scaled): {rb.normal.scaled}")
    for name, a in (("audit", rb.audit), ("nominal_audit", rb.nominal_audit)):
        print(
            f"  {name}: {a.shimmy} shimmy / {a.coexistence} coexistence of "
            f"{a.samples + a.corner_points} points, worst {a.worst_amplitude_deg:.3g} deg"
        )
    print(f"  {rec.message}")
    print(f"  {rec.wall_seconds:.1f} s")


def add_robust_arguments(p: argparse.ArgumentParser) -> None:
    """The robust-mode options of ``shimmy recommend``."""
    p.add_argument(
        "--mu-range",
        metavar="LO:HI",
        help="robust design over an adhesion range (every wheel), or LO:HI/LO:HI per axle",
    )
    p.add_argument(
        "--uncertain",
        action="append",
        metavar="NAME=LO:HI",
        help="uncertain parameter interval in its edge unit, e.g. M=40:65 (repeatable)",
    )
    p.add_argument(
        "--calibration",
        metavar="FILE.json",
        help="uncertain intervals from a `shimmy calibrate --json` file (95 %% intervals)",
    )
    p.add_argument(
        "--audit-samples",
        type=int,
        default=2048,
        help="Sobol samples of each robust audit (default 2048)",
    )
