"""``shimmy tyre FILE.tir``: a tyre property file reduced to the model's tyre, each value with
its unit, formula and the model parameter it becomes."""

from __future__ import annotations

import argparse
import json
import sys

from dynamics import get_model
from dynamics.registry import DEFAULT_MODEL

from .common import parse_overrides


def cmd_tyre(args: argparse.Namespace) -> int:
    from dynamics.tyres import (
        MODEL_TYRES,
        PARAMETER_OF,
        QUANTITIES,
        formulas,
        model_load,
        read_tir,
        reduce_tyre,
        tyre_parameters,
    )

    model = get_model(args.model)
    ps = model.param_set(parse_overrides(args.set))
    tir = read_tir(args.file)
    slots = MODEL_TYRES.get(model.name)
    fz = args.fz if args.fz is not None else model_load(model.name, ps.values)
    red = reduce_tyre(tir, fz)
    params = tyre_parameters(model.name, ps, red)
    if args.plot:
        from dynamics.tyres.plot import plot_tyre

        print(f"plot: {plot_tyre(tir, red, args.plot)}", file=sys.stderr)
    if args.json:
        json.dump({"model": model.name, "reduced": red.to_dict(), "parameters": params}, sys.stdout)
        sys.stdout.write("\n")
        return 0
    form = formulas("6" if red.formulation.startswith("MF 6") else "5.2")
    load = "--fz" if args.fz is not None else f"{model.name}: {slots.load_text}"
    print(
        f"{red.source}: {red.formulation}, FNOMIN {red.fnomin:g} N, "
        f"reduced at Fz = {red.fz:g} N ({load}); μy = {red.mu_y:.5g}"
    )
    for sym, attr, unit in QUANTITIES:
        value = getattr(red, attr)
        u = "" if unit == "-" else f" {unit}"
        text = "not given: the model keeps its value" if value is None else f"{value:.6g}{u}"
        param = PARAMETER_OF[sym].format(sigma=slots.sigma, trail=slots.trail)
        print(f"  {sym:<4}= {text}")
        print(f"        {form[sym]}  -> {param}")
    print(f"  B = {red.B_per_deg:.6g} 1/deg in the model's law (α in degrees)")
    print(f"parameters of {model.name} (every other parameter keeps its value):")
    for k, v in params.items():
        spec, _ = ps.resolve(k)
        print(f"  {k} = {v:.8g} {'' if spec.unit == '-' else spec.unit}".rstrip())
    for u in red.unrepresented:
        unit = "" if u["unit"] == "-" else f" {u['unit']}"
        print(f"not represented: {u['name']} = {u['value']:.4g}{unit} ({u['reason']})")
    for w in red.warnings:
        print(f"warning: {w}")
    for n in red.notes:
        print(f"note: {n}")
    return 0


def register(sub, add_common) -> None:
    p = sub.add_parser("tyre", help="reduce a TNO/Pacejka .tir tyre file to the model's tyre")
    p.add_argument("file", help="tyre property file (.tir: MF 6.1/6.2, MF 5.2, PAC2002)")
    p.add_argument("--model", default=DEFAULT_MODEL, help="model name (see: shimmy models)")
    p.add_argument(
        "--set", action="append", metavar="NAME=VALUE", help="override a model parameter"
    )
    p.add_argument("--fz", type=float, help="reduce at this load (N) instead of the model's")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", help="write full MF and reduced force vs slip to FILE.png/.svg")
    p.set_defaults(func=cmd_tyre)
