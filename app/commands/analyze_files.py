"""``shimmy analyze --export DIR`` and ``--from DIR:LABEL``: continuation results as plain files
(:mod:`dynamics.result_files`) and a restart of the cycle branch through an exported point."""

from __future__ import annotations

import argparse
import json
import sys

from dynamics import ParameterError, get_model

from .common import parse_mu, parse_overrides

__all__ = ["parse_from", "cmd_restart", "check_export", "export_files"]


def parse_from(text: str) -> tuple[str, str]:
    """DIR:LABEL -> (DIR, LABEL)."""
    d, sep, label = text.rpartition(":")
    if not sep or not d or not label:
        raise ParameterError("from", f"use DIR:LABEL (e.g. results:LPC1), got {text!r}")
    return d, label


def check_export(directory: str) -> None:
    """Fail before the work when ``directory`` cannot take the result files."""
    from dynamics.result_files import writable_directory

    writable_directory(directory)


def export_files(directory: str, model, ps, report, continuation) -> None:
    """Write the result files of an analysis and say where (stderr)."""
    from dynamics.result_files import write_results

    paths = write_results(directory, model, ps, report, continuation)
    print(f"results: {', '.join(str(p) for p in paths)}", file=sys.stderr)


def cmd_restart(args: argparse.Namespace) -> int:
    """Continue the cycle branch through an exported special point and print its folds (each
    polished by Newton on the fold system, as the exported ones are)."""
    from dynamics.result_files import folds_kmh, read_point, restart, start_row

    for flag, given in (
        ("--export", args.export),
        ("--plot", args.plot),
        ("--report", args.report),
        ("--fold-curves", args.fold_curves),
    ):
        if given:
            raise ParameterError("from", f"--from restarts one branch; {flag} needs an analysis")
    directory, label = parse_from(args.from_)
    point = read_point(directory, label)
    model = get_model(point.model)
    ps = model.param_set(point.parameters)
    ps.update(parse_overrides(args.set))
    ps = model.with_adhesion(ps, parse_mu(args.mu))
    br = restart(model, ps, point)
    first = start_row(point)
    folds = folds_kmh(model, ps, br)
    out = {
        "model": model.name,
        "from": f"{directory}:{point.id}",
        "start_point": first["point"],
        "start_speed_kmh": first["speed_kmh"],
        "status": br.status,
        "message": br.message,
        "folds_kmh": folds,
        "special_points": [
            {"label": p.kind, "point": i, "speed_kmh": float(p.speed_kmh), "period_s": p.period_s}
            for i, p in enumerate(br.points)
            if p.kind
        ],
        "points": len(br.points),
    }
    if args.json:
        json.dump(out, sys.stdout)
        sys.stdout.write("\n")
        return 0
    where = "" if first is point.row else f", started at its point {first['point']}"
    print(
        f"model {model.name}: branch through {point.id} at {point.row['speed_kmh']:.4f} km/h"
        f"{where} ({first['speed_kmh']:.4f} km/h), {len(br.points)} points, {br.status}: "
        f"{br.message}"
    )
    print("  folds of cycles: " + (", ".join(f"{v:.6f}" for v in folds) or "none") + " km/h")
    for s in out["special_points"]:
        print(f"  {s['label']:<4} {s['speed_kmh']:10.4f} km/h, period {s['period_s']:.4f} s")
    return 0
