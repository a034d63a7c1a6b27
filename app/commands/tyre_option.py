"""``--tyre FILE.tir`` of the vehicle commands: the parameter set with the file's tyre, and the
file for a report's request. Imports nothing of :mod:`app.cli` (which uses it)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["tyre_param_set", "tyre_request"]


def tyre_param_set(model, args: argparse.Namespace, overrides: dict[str, float]):
    """A command's parameter set: defaults, ``--preset``, the ``--set`` ``overrides``, then the
    tyre of ``--tyre`` reduced at the resulting load (its force law, σ and trail; a parameter
    also given with ``--set`` keeps that value). The reduction's warnings go to stderr."""
    from dynamics.tyres import apply_tyre, read_tir

    ps = model.param_set(overrides, preset=args.preset)
    if getattr(args, "tyre", None):
        ps, red = apply_tyre(model.name, ps, read_tir(args.tyre), keep=overrides)
        print(f"tyre: {red.source} ({red.formulation}) at Fz = {red.fz:g} N", file=sys.stderr)
        for w in red.warnings:
            print(f"warning: {w}", file=sys.stderr)
    return ps


def tyre_request(args: argparse.Namespace) -> dict:
    """The ``tyre`` entry of a report's request for ``--tyre`` (name and text), else empty."""
    if not getattr(args, "tyre", None):
        return {}
    return {"tyre": {"name": Path(args.tyre).name, "text": Path(args.tyre).read_text()}}
