"""``shimmy calibrate``: fit model parameters to measured shimmy, with honest uncertainty.

Example::

    shimmy calibrate --data examples/calibration/synthetic_M.csv --fit M --json
    shimmy calibrate --data DATA.csv --fit M,c_l1 --bounds M=30:90 --mu 0.8 --plot fit.png
    shimmy calibrate --data examples/calibration/paper_tables.csv --fit M --method two-stage
    shimmy calibrate --log examples/measurements/synthetic_M60.mf4 --fit M --mu 0.8 --json

Columns of the CSV: see :mod:`optimizer.calibration.data`. ``--bounds NAME=LO:HI`` in the
parameter's edge unit (repeatable). ``--json`` prints one object (the result's ``to_dict()``);
the progress bar goes to stderr. ``--log`` reduces a measured log first (``shimmy measure``,
:mod:`app.commands.measure`); its JSON then has a ``measurement`` section (file, hold table).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from dynamics import ParameterError, get_model
from dynamics.runners import get_runner

from .common import Progress, parse_mu, parse_overrides
from .tyre_option import tyre_param_set

__all__ = ["register", "cmd_calibrate"]


def _print_rows(rows: list[dict]) -> None:
    """The residual rows: data value, model value, standardised residual, reason."""
    print("  row  quantity           speed   wheel     value     model   residual")
    for r in rows:
        where = r["speed_kmh"] if r["speed_kmh"] is not None else ""
        model = "—" if r["model"] is None else f"{r['model']:.4g}"
        who = r["wheel"] or r.get("axle") or ""
        print(
            f"  {r['row']:>3}  {r['quantity']:<16} {where!s:>7} {who:<8}"
            f" {r['value']:>9.4g} {model:>9} {r['residual']:>9.3f}"
            + (f"  ({r['reason']})" if r["reason"] else "")
        )


def _print_side_by_side(rows: list[dict]) -> None:
    """The residual rows with the start's model value beside the fit's (two-stage method):
    the data value ("paper"), the model at the start values ("start"), at the fit, the unit."""
    print(
        f"  row  {'quantity':<17} {'mu':<16} {'where':<10} {'value':>9} {'start':>9}"
        f" {'model':>9}  {'unit':<5} {'residual':>8}"
    )
    for r in rows:
        mu = "/".join(f"{x:g}" for x in r["mu"]) if r.get("mu") else ""
        where = " ".join(
            str(x) for x in (r.get("axle") or r["wheel"], r.get("edge"), r["speed_kmh"]) if x
        )

        def f(x):
            return "—" if x is None else "0" if abs(x) < 1e-3 else f"{x:.4g}"

        print(
            f"  {r['row']:>3}  {r['quantity']:<17} {mu:<16} {where:<10} {r['value']:>9.4g}"
            f" {f(r['model_start']):>9} {f(r['model']):>9}  {r['unit']:<5} {r['residual']:>8.2f}"
            + (f"  ({r['reason']})" if r["reason"] else "")
        )


def _print(d: dict) -> None:
    print(f"model {d['model']}, mu {d['mu']}: {d['status']} ({d['wall_seconds']:.1f} s)")
    for name, p in d["parameters"].items():
        ci = p["ci95"] or [None, None]
        cp = p["ci95_profile"] or [None, None]

        def f(x):
            return "—" if x is None else f"{x:.5g}"

        print(
            f"  {name:<10} {p['value']:>12.6g} {p['unit']:<10} start {p['start']:g}; "
            f"Wald 95% [{f(ci[0])}, {f(ci[1])}]; profile 95% [{f(cp[0])}, {f(cp[1])}]"
            + ("" if p["identifiable"] else "  NOT IDENTIFIABLE")
            + ("  at bound" if p["at_bound"] else "")
        )
        if p["message"]:
            print(f"      {p['message']}")
    c = d["correlation"]
    if len(c["names"]) > 1:
        print(
            "  correlation: "
            + "; ".join(
                f"{a}/{b} {c['matrix'][i][j]:.3f}"
                if c["matrix"][i][j] is not None
                else f"{a}/{b} —"
                for i, a in enumerate(c["names"])
                for j, b in enumerate(c["names"])
                if j > i
            )
        )
    p = "—" if d["p_value"] is None else f"{d['p_value']:.3g}"
    print(f"  chi2 {d['chi2']:.4g}, dof {d['dof']}, p-value {p}")
    ms = d["multistart"]
    print(
        f"  multistart: {ms['starts']} starts, {ms['converged']} converged, "
        f"best share {ms['best_share']:.2f}"
    )
    if any("model_start" in r for r in d["residuals"]):
        _print_side_by_side(d["residuals"])
    else:
        _print_rows(d["residuals"])
    st = d.get("stages")
    if st:
        s1 = st["stage1"]
        print(
            f"  two-stage: stage 1 (folds, branch peaks) {len(s1['rows'])} rows, "
            f"chi2 {s1['chi2']:.4g}, {s1['evaluations']} evaluations, {s1['seconds']:.0f} s; "
            f"stage 2 (protocol, {st['stage2']['speed_step_kmh']:g} km/h, "
            f"{st['stage2']['caster_step_deg']:g}°) {st['stage2']['seconds']:.0f} s"
        )
        pol = st.get("polish")
        if pol:
            print(
                f"  polish ({pol['message']}): full chi2 {pol['chi2_before']:.5g} -> "
                f"{pol['chi2_after']:.5g}, {pol['evaluations']} evaluations"
            )
    if d["message"]:
        print(f"  {d['message']}")


def _env_scheduler() -> str | None:
    return os.environ.get("DASK_SCHEDULER_ADDRESS")


def cmd_calibrate(args: argparse.Namespace) -> int:
    from optimizer import parse_bounds_text
    from optimizer.calibration import CalibrationSettings, calibrate, parse_csv, prepare
    from optimizer.calibration.plot import plot_calibration

    model = get_model(args.model)
    ps = tyre_param_set(model, args, parse_overrides(args.set))
    red = None
    if args.log:
        from app.commands.measure import measurement_data, print_holds

        data, red = measurement_data(args, model)
        if not args.json:
            print(f"{red.file['name']}: {len(red.holds)} holds, {len(data)} rows")
            print_holds(red)
    else:
        path = Path(args.data)
        try:
            text = path.read_text()
        except OSError as exc:
            raise ParameterError("data", f"cannot read {path}: {exc.strerror}") from None
        data = parse_csv(text, model, source=str(path))
    fit = [f.strip() for f in args.fit.split(",") if f.strip()]
    bounds = parse_bounds_text(args.bounds)
    mu = parse_mu(args.mu)
    prepare(model, ps, fit, bounds, mu)  # rejected before any work
    settings = CalibrationSettings().with_(
        n_starts=args.starts,
        seed=args.seed,
        profiles=False if args.no_profiles else None,
        protocol_method=args.method.replace("-", "_") if args.method else None,
        protocol_speed_step_kmh=args.protocol_speed_step,
        protocol_caster_step_deg=args.protocol_caster_step,
        polish_evaluations=args.polish,
    )
    # a Dask scheduler (--scheduler or DASK_SCHEDULER_ADDRESS) runs the starts as its tasks
    runner = get_runner("inline", args.scheduler) if args.scheduler or _env_scheduler() else None
    bar = Progress("calibrate", args.progress)
    try:
        res = calibrate(
            model,
            ps,
            data,
            fit,
            bounds,
            mu=mu,
            settings=settings,
            progress=bar,
            curves=bool(args.plot),
            runner=runner,
        )
    finally:
        bar.close()
        if runner is not None:
            runner.close()
    d = res.to_dict()
    if red is not None:
        d["measurement"] = red.to_dict()
    if args.plot:
        plot_calibration(d, args.plot)
    if args.json:
        json.dump(d, sys.stdout, allow_nan=False)
        sys.stdout.write("\n")
    else:
        _print(d)
    return 0 if res.status == "ok" else 1


def register(subparsers, add_common) -> None:
    p = subparsers.add_parser("calibrate", help="fit model parameters to measured shimmy")
    add_common(p)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--data", help="CSV of measurements (see the README)")
    src.add_argument("--log", help="a measured log (MF4, TDMS, CSV), reduced as by shimmy measure")
    from app.commands.measure import add_log_options

    add_log_options(p)
    p.add_argument("--fit", required=True, help="parameters to fit, e.g. M or M,c_l1 (edge names)")
    p.add_argument(
        "--bounds",
        action="append",
        metavar="NAME=LO:HI",
        help="search bounds in edge units, e.g. M=30:90 (repeatable)",
    )
    p.add_argument("--starts", type=int, help="multistart starts (default 20)")
    p.add_argument(
        "--scheduler",
        help="Dask scheduler address: the multistart's starts run as its tasks "
        "(default: DASK_SCHEDULER_ADDRESS; none: one after another here)",
    )
    p.add_argument("--seed", type=int, help="Sobol scrambling seed (default 0)")
    p.add_argument("--no-profiles", action="store_true", help="skip the profile likelihoods")
    p.add_argument(
        "--method",
        choices=("derivative-free", "two-stage"),
        help="solver of protocol-level rows: derivative-free (default) or two-stage (outer "
        "edges as folds and max swings as branch peaks by least squares, then the protocol)",
    )
    p.add_argument(
        "--protocol-speed-step",
        type=float,
        metavar="KMH",
        help="speed grid of the protocol rows (default 1 km/h; the paper's: 0.5)",
    )
    p.add_argument(
        "--protocol-caster-step",
        type=float,
        metavar="DEG",
        help="caster grid of the caster-edge rows (default 0.05°; the paper's tables: 0.02)",
    )
    p.add_argument(
        "--polish",
        type=int,
        metavar="N",
        help="two-stage: N protocol evaluations of the full chi2 along the first fitted "
        "parameter's stage-1 profile (default 0: none)",
    )
    p.add_argument("--plot", help="write the two-panel figure to FILE.png or FILE.svg")
    p.set_defaults(func=cmd_calibrate)
