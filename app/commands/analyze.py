"""``shimmy analyze``: the stability report (Hopf points, cycle branches, folds, coexistence,
trigger threshold) from continuation."""

from __future__ import annotations

import argparse
import json
import sys

from app.ranges import parse_range
from dynamics import get_model

from .common import Progress, parse_mu, parse_overrides
from .tyre_option import tyre_param_set, tyre_request


def cmd_analyze(args: argparse.Namespace) -> int:
    from dynamics.analysis import run_analysis

    if args.from_:
        from app.commands.analyze_files import cmd_restart

        return cmd_restart(args)
    if args.export:
        from app.commands.analyze_files import check_export

        check_export(args.export)  # an unusable directory fails before the work
    if args.report:
        from app.report import report_format

        report_format(args.report)  # a wrong file name fails before the work
    model = get_model(args.model)
    ps = tyre_param_set(model, args, parse_overrides(args.set))
    speeds = parse_range(args.speeds, "speeds")
    folds = [s.strip() for s in args.fold_curves.split(",")] if args.fold_curves else []
    bar = Progress("analyze", args.progress)
    kept = []  # the continuation's report, for --export
    try:
        rep = run_analysis(
            model,
            ps,
            speeds,
            mu=parse_mu(args.mu),
            fold_params=folds,
            progress=bar,
            on_continuation=kept.append,
        )
    finally:
        bar.close()
    if args.export:
        from app.commands.analyze_files import export_files

        export_files(args.export, model, model.with_adhesion(ps, parse_mu(args.mu)), rep, kept[0])
    if args.plot:
        from pathlib import Path

        from dynamics.plots import plot_analysis, plot_fold_curves

        plot_analysis(rep, args.plot)
        if rep.fold_curves:  # the design-plane boundary goes beside it: NAME-folds.png
            p = Path(args.plot)
            plot_fold_curves(rep, p.with_name(f"{p.stem}-folds{p.suffix}"))
    if args.report:
        from app.report import write_report

        request = {
            "model": model.name,
            "preset": None,
            "parameters": parse_overrides(args.set),
            **tyre_request(args),
            "mu": parse_mu(args.mu),
            "fold_params": folds,
        }
        path = write_report(args.report, "analysis", request, rep.to_dict())
        print(f"report: {path}", file=sys.stderr)
    if args.json:
        json.dump(rep.to_dict(), sys.stdout)
        sys.stdout.write("\n")
        return 0
    print(
        f"model {rep.model}, mu {rep.mu}, {rep.speed_range_kmh[0]:g}-"
        f"{rep.speed_range_kmh[1]:g} km/h ({rep.wall_seconds:.1f} s): {rep.message}"
    )
    for h in rep.hopf_points:
        l1 = "n/a" if h.first_lyapunov is None else f"{h.first_lyapunov:.3g}"
        extra = "" if not h.other_unstable else f" ({h.other_unstable} other unstable)"
        print(
            f"  Hopf ({h.friction} friction) {h.speed_kmh:8.3f} km/h {h.frequency_hz:6.3f} Hz "
            f"{h.direction}, l1 = {l1} -> {h.kind}{extra}"
        )
    if not any(h.friction == "included" for h in rep.hopf_points):
        print("  no Hopf point with friction included: straight running linearly stable")
    print(
        "  folds of cycles: " + (", ".join(f"{v:.2f}" for v in rep.folds_kmh) or "none") + " km/h"
    )
    co = ", ".join(f"{a:.2f}-{b:.2f}" for a, b in rep.coexistence_kmh) or "none"
    print(f"  coexisting attractors: {co} km/h")
    thr = rep.trigger_threshold_deg
    if thr:
        w = [k for k in thr[0] if k != "speed_kmh"]
        for row in thr[:: max(1, len(thr) // 8)]:
            cells = ", ".join(f"{k.removesuffix('_deg')} {row[k]:.2f}°" for k in w)
            print(f"  trigger threshold at {row['speed_kmh']:6.2f} km/h: {cells}")
    for fc in rep.fold_curves:
        lo, hi = min(fc.value), max(fc.value)
        print(f"  fold curve in (speed, {fc.param}): {fc.param} {lo:.3g}-{hi:.3g} {fc.unit}")
        for t in fc.special_points:
            how = "refined" if t.refined else "estimated"
            print(
                f"    tip: {fc.param} = {t.value:.6g} {fc.unit} at {t.speed_kmh:.2f} km/h ({how})"
            )
    print(f"  status: {rep.status}")
    for line in rep.explanation:
        print(f"  {line}")
    return 0


def register(sub, add_common) -> None:
    p = sub.add_parser("analyze", help="stability report by continuation")
    add_common(p)
    p.add_argument("--speeds", default="1:120:1", help="speed range km/h (lo:hi:step)")
    p.add_argument(
        "--fold-curves",
        help="comma list of parameters (edge names) or mu whose "
        "(speed, parameter) fold curves to add, e.g. caster_deg,mu",
    )
    p.add_argument(
        "--plot",
        help="write the bifurcation diagram to FILE.png or .svg (and the "
        "fold curves to FILE-folds.png)",
    )
    p.add_argument(
        "--report", metavar="FILE", help="write the stability report to FILE.pdf or FILE.html"
    )
    p.add_argument(
        "--export", metavar="DIR", help="write branches and special points as CSV and JSON to DIR"
    )
    p.add_argument(
        "--from",
        dest="from_",
        metavar="DIR:LABEL",
        help="continue the branch through a special point of analyze --export files (e.g. "
        "results:LPC1), over their speed range and with their parameters (--set, --mu change "
        "them)",
    )
    p.set_defaults(func=cmd_analyze)
