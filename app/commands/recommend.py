"""``shimmy recommend``: per adhesion case, recommend values of the model's design variables
(its ``design_variables`` within its ``design_bounds``, see ``shimmy models``).

Example::

    shimmy recommend --mu 0.4,0.6,0.8 --bounds caster_deg=0.5:4 --speeds 5:100 --seed 0 --json

``--mu`` lists adhesion *cases* separated by commas; inside a case, "/" separates values per axle
or per wheel (``--mu 0.8,0.8/0.5`` = all wheels 0.8, then axle 1 at 0.8 and axle 2 at 0.5).
``--json`` prints ``{"recommendations": [...]}`` (one object per case), the body of the API's
result; the progress bar goes to stderr. Defaults (``--help`` shows them) are the optimizer's,
the same as the API's and the form's (operating range 5-100 km/h: ``OPERATING_RANGE_KMH``).
"""

from __future__ import annotations

import argparse
import json
import sys

from dynamics import ParameterError, get_model
from optimizer import parse_bounds_text, recommend
from optimizer.options import OPERATING_RANGE_KMH, RecommendOptions

from .common import Progress, parse_overrides
from .robust import add_robust_arguments, is_robust, print_robust, run_robust
from .tyre_option import tyre_param_set, tyre_request

__all__ = ["register", "cmd_recommend", "parse_mu_cases", "parse_speed_range"]


def parse_mu_cases(text: str | None) -> list[list[float]] | None:
    """ "0.4,0.6,0.8/0.5" -> [[0.4], [0.6], [0.8, 0.5]] (None if not given)."""
    if text is None:
        return None
    cases = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        try:
            cases.append([float(v) for v in part.split("/")])
        except ValueError:
            raise ParameterError("mu", f"not a number list: {part!r}") from None
    if not cases:
        raise ParameterError("mu", f"no adhesion case in {text!r}")
    return cases


def parse_speed_range(text: str) -> tuple[float, float]:
    """ "5:100" -> (5.0, 100.0) km/h."""
    try:
        lo, hi = (float(v) for v in text.split(":"))
    except ValueError:
        raise ParameterError("speeds", f"use LO:HI in km/h (e.g. 5:100), got {text!r}") from None
    return lo, hi


def _pairs(items: list[str] | None, name: str) -> dict[str, float]:
    out: dict[str, float] = {}
    for item in items or []:
        for part in item.split(","):
            if not part.strip():
                continue
            if "=" not in part:
                raise ParameterError(name, f"use NAME=VALUE, got {part!r}")
            k, v = part.split("=", 1)
            try:
                out[k.strip()] = float(v)
            except ValueError:
                raise ParameterError(f"{name}.{k.strip()}", f"not a number: {v!r}") from None
    return out


def _options(args: argparse.Namespace) -> dict:
    opts: dict = {}
    for attr, key in (
        ("min_caster", "min_caster_deg"),
        ("amplitude_limit", "amplitude_limit_deg"),
        ("margin", "margin_required"),
        ("margin_extend", "margin_extend_kmh"),
        ("samples", "n_samples"),
    ):
        if getattr(args, attr) is not None:
            opts[key] = getattr(args, attr)
    if args.priorities:
        opts["priorities"] = tuple(p.strip() for p in args.priorities.split(","))
    if args.weights:
        opts["weights"] = _pairs(args.weights, "weights")
    if args.sampling_excitations:
        exc = tuple(float(v) for v in args.sampling_excitations.split(","))
        opts["sampling"] = {"excitations_deg": exc}
        opts["refine"] = {"excitations_deg": exc}
    if args.no_local_check:
        opts["local_check"] = False
    if args.no_stability_report:
        opts["stability_report"] = False
    return opts


def cmd_recommend(args: argparse.Namespace) -> int:

    if args.report:
        from app.report import report_format

        report_format(args.report)  # a wrong file name fails before the work
    model = get_model(args.model)
    ps = tyre_param_set(model, args, parse_overrides(args.set))
    bounds = parse_bounds_text(args.bounds)
    speeds = parse_speed_range(args.speeds)
    robust = is_robust(args)
    cases = None if robust else parse_mu_cases(args.mu)
    cases = cases or (None if robust else [[ps.values[n] for n in model.adhesion_params]])
    bar = Progress("robust" if robust else "recommend", args.progress)
    try:
        if robust:
            res = [run_robust(args, model, ps, bounds, speeds, _options(args), bar)]
        else:
            opts = _options(args)
            res = recommend(model, ps, cases, bounds or None, speeds, opts, bar, args.seed)
    finally:
        bar.close()
    out = {"recommendations": [r.to_dict() for r in res]}  # the API's result body
    if args.report:
        from app.report import write_report

        request = {
            "model": model.name,
            "preset": args.preset,
            "parameters": parse_overrides(args.set),
            **tyre_request(args),
            "mu_cases": cases,
            "speeds_kmh": {"lo": speeds[0], "hi": speeds[1]},
        }
        path = write_report(args.report, "recommendation", request, out)
        print(f"report: {path}", file=sys.stderr)
    if args.json:
        json.dump(out, sys.stdout, allow_nan=False)
        sys.stdout.write("\n")
    else:
        for r in res:
            (print_robust if robust else _print)(r)
    return 0


def _print(r) -> None:
    print(f"mu {r.mu}: {r.status}")
    for k, v in r.recommended.items():
        print(f"  {k:<12} {r.nominal[k]:>12.6g} -> {v:<12.6g}")
    b, a = r.before, r.after
    for axle in a.max_swing_deg:
        print(
            f"  {axle}: max swing {b.max_swing_deg[axle]:.3f} -> {a.max_swing_deg[axle]:.3f} deg;"
            f" coexistence {b.protocol_coexistence_kmh[axle] or 'none'} -> "
            f"{a.protocol_coexistence_kmh[axle] or 'none'} km/h"
        )
    hm = r.hopf_margin
    print(
        f"  Hopf margin {hm.achieved:.4g} 1/s (required {hm.required:g}, "
        f"{'met' if hm.met else 'not met'}; best in box {hm.best_achievable:.4g})"
    )
    if r.margin_first is not None:
        print(f"  margin-first design: {r.margin_first.design}")
    print(f"  {r.message}")
    print(f"  {r.model_evaluations} simulated cases, {r.wall_seconds:.1f} s")


def register(subparsers, add_common) -> None:
    p = subparsers.add_parser(
        "recommend", help="recommend the model's design values per adhesion case"
    )
    d = RecommendOptions()
    add_common(p)
    for action in p._actions:  # same option as the other commands, read here as a case list
        if action.dest == "mu":
            action.help = "adhesion cases separated by ','; '/' separates per-axle/per-wheel values"
        if action.dest == "json":
            action.help = (
                'print {"recommendations": [...]}, one object per adhesion case (as the API)'
            )
    p.add_argument(
        "--bounds",
        action="append",
        metavar="NAME=LO:HI",
        help="design bounds in edge units, e.g. caster_deg=0.5:4 (repeatable; default: the "
        "model's design box, see shimmy models -v)",
    )
    lo, hi = OPERATING_RANGE_KMH
    p.add_argument("--speeds", default=f"{lo:g}:{hi:g}", help="operating speed range LO:HI (km/h)")
    p.add_argument("--seed", type=int, default=0, help="Sobol scrambling seed")
    p.add_argument(
        "--min-caster",
        type=float,
        help=f"minimum acceptable caster angle (deg; default {d.min_caster_deg:g}; binds nothing "
        "for a model without a caster parameter)",
    )
    p.add_argument(
        "--amplitude-limit",
        type=float,
        help=f"shimmy amplitude limit (deg; default {d.amplitude_limit_deg:g})",
    )
    p.add_argument(
        "--margin",
        type=float,
        help=f"required Hopf margin, -max Re λ with friction excluded (1/s; default "
        f"{d.margin_required:g})",
    )
    p.add_argument(
        "--margin-extend",
        type=float,
        help=f"margin speed extension on both sides (km/h; default {d.margin_extend_kmh:g})",
    )
    p.add_argument(
        "--weights",
        action="append",
        metavar="NAME=W",
        help="weights of the relative change from nominal",
    )
    p.add_argument(
        "--priorities", help=f"order of shimmy,margin,closeness (default {','.join(d.priorities)})"
    )
    p.add_argument("--samples", type=int, help=f"number of Sobol samples (default {d.n_samples})")
    p.add_argument(
        "--sampling-excitations",
        help="excitations (deg) of sampling and refinement, e.g. 2,3.5,10 (default "
        f"{','.join(f'{x:g}' for x in d.sampling.excitations_deg)}; verification: 2,10)",
    )
    p.add_argument("--no-local-check", action="store_true", help="skip the closeness check")
    p.add_argument(
        "--no-stability-report",
        action="store_true",
        help="skip the folds-of-cycles stability report",
    )
    p.add_argument(
        "--report",
        metavar="FILE",
        help="write the design-review report to FILE.pdf or FILE.html",
    )
    add_robust_arguments(p)
    p.set_defaults(func=cmd_recommend)
