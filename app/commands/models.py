"""``shimmy models``: the registered models, their presets and parameters (edge names and
units), and the plug-ins that failed to load."""

from __future__ import annotations

import argparse

from dynamics import broken_models, get_model, list_models

__all__ = ["register", "cmd_models"]


def cmd_models(args: argparse.Namespace) -> int:
    for name in list_models():
        m = get_model(name)
        print(f"{name}: {m.title}")
        if args.verbose and m.presets:
            for pname, values in m.info()["presets"].items():
                vals = ", ".join(f"{k}={v:g}" for k, v in values.items()) or "reference values"
                print(f"  preset {pname}: {vals}")
        if args.verbose:
            for p in m.info()["parameters"]:
                print(
                    f"  {p['name']:<14} {p['default']:>12g} {p['unit']:<10} "
                    f"[{p['min']:g}, {p['max']:g}]  {p['description']}"
                )
    for b in broken_models():  # skipped plug-ins: reported, never fatal
        print(f"{b.name}: not loaded ({b.source}): {b.reason}")
    return 0


def register(sub, add_common) -> None:
    m = sub.add_parser("models", help="list models and their parameters")
    m.add_argument("-v", "--verbose", action="store_true", help="show every parameter")
    m.set_defaults(func=cmd_models)
