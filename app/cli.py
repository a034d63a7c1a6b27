"""Command-line interface ``shimmy``: the parser and the subcommands of ``app.commands.*``.

Edge units: speeds in km/h, angles in degrees (``caster_deg``); values given with ``--set`` use
the parameter's edge name and unit as listed by ``shimmy models``.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from app.commands.common import add_common_options
from dynamics import ShimmyError

__all__ = ["main", "build_parser"]


class _Help(argparse.RawDescriptionHelpFormatter):
    """--help shows each option's default (options without one, or off by default, show none)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        off = action.default is None or action.default is False
        if "%(default)" in text or off or action.default == argparse.SUPPRESS:
            return text
        if not action.option_strings:
            return text
        return f"{text} (default: %(default)s)"


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="shimmy", description="Shimmy design tool", formatter_class=_Help
    )
    sub = ap.add_subparsers(dest="command", required=True)
    for name in PLUGINS:
        try:
            mod = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != name:
                raise
            continue
        mod.register(sub, add_common_options)
    for p in sub.choices.values():
        p.formatter_class = _Help
    return ap


#: Modules that add subcommands: each defines register(subparsers, add_common_options).
PLUGINS = (
    "app.commands.models",
    "app.commands.sweep",
    "app.commands.analyze",
    "app.commands.recommend",
    "app.commands.serve",
    "app.commands.trajectory",
    "app.commands.map",
    "app.commands.users",
    "app.commands.db",
    "app.commands.calibrate",
    "app.commands.tyre",
    "app.commands.export",
    "app.commands.measure",
)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ShimmyError as exc:
        print(f"shimmy: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
