"""Differences between a saved OpenAPI document and the app's own.

Usage: ``python scripts/openapi_diff.py BASELINE.json [--all | --structure]``. Prints one line
per difference (JSON path, what changed) and a count per kind; exits 1 when anything differs
other than an added ``description`` or an added ``x-unit`` (``--all`` lists those too, else only
counts them). ``--structure`` compares only the shape a client relies on: the paths and their
methods, the component names and each component's property names (wording, units and examples
may differ). The app is built with default settings in a temporary data directory.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from collections import Counter
from typing import Any

__all__ = ["diff", "structure", "main"]

ALLOWED = {"added description", "added x-unit"}


def diff(old: Any, new: Any, path: str = "") -> list[tuple[str, str]]:
    """(JSON pointer, kind) of every difference; kind is 'added KEY', 'removed KEY' or 'changed'."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for k in sorted(set(old) | set(new)):
            p = f"{path}/{_escape(k)}"
            if k not in new:
                out.append((p, f"removed {k}"))
            elif k not in old:
                out.append((p, f"added {k}" if k in ("description", "x-unit") else "added"))
            else:
                out += diff(old[k], new[k], p)
        return out
    if isinstance(old, list) and isinstance(new, list) and len(old) == len(new):
        return [d for i, (a, b) in enumerate(zip(old, new)) for d in diff(a, b, f"{path}/{i}")]
    return [] if old == new else [(path, "changed")]


def structure(doc: dict) -> dict[str, set[str]]:
    """The shape of a document: ``paths`` -> {"METHOD /path"}, ``components`` -> names, and
    ``properties of NAME`` -> that component's property names."""
    comps = doc.get("components", {}).get("schemas", {})
    out = {
        "paths": {f"{m.upper()} {p}" for p, ops in doc.get("paths", {}).items() for m in ops},
        "components": set(comps),
    }
    for name, schema in comps.items():
        out[f"properties of {name}"] = set(schema.get("properties", {}))
    return out


def structure_diff(old: dict, new: dict) -> list[str]:
    """One line per path, component or property that is only in one of the documents."""
    a, b = structure(old), structure(new)
    lines = []
    for key in sorted(set(a) | set(b)):
        if key.startswith("properties of ") and (key not in a or key not in b):
            continue  # the component itself is reported missing or added
        for name in sorted(a.get(key, set()) - b.get(key, set())):
            lines.append(f"removed {key}: {name}")
        for name in sorted(b.get(key, set()) - a.get(key, set())):
            lines.append(f"added   {key}: {name}")
    return lines


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("baseline")
    p.add_argument("--all", action="store_true", help="list the allowed differences too")
    p.add_argument(
        "--structure", action="store_true", help="compare paths, components and properties only"
    )
    args = p.parse_args(argv)

    from app.service import Settings, create_app

    with open(args.baseline) as f:
        old = json.load(f)
    with tempfile.TemporaryDirectory() as d:
        new = json.loads(json.dumps(create_app(Settings(data_dir=d)).openapi()))
    if args.structure:
        lines = structure_diff(old, new)
        print("\n".join(lines) if lines else "same paths, components and properties")
        shape = structure(new)
        print(
            f"{len(shape['paths'])} operations, {len(shape['components'])} components, "
            f"{sum(len(v) for k, v in shape.items() if k.startswith('properties'))} properties"
        )
        return 1 if lines else 0
    found = diff(old, new)
    for path, kind in found:
        if args.all or kind not in ALLOWED:
            extra = f": {json.dumps(_at(new, path), ensure_ascii=False)}" if "added" in kind else ""
            print(f"{kind:18} {path}{extra}")
    counts = Counter(kind if kind in ALLOWED else "other" for _, kind in found)
    print(", ".join(f"{n} {k}" for k, n in sorted(counts.items())) or "no differences")
    return 1 if counts.get("other") else 0


def _escape(key: str) -> str:
    """A key as a JSON-pointer token (RFC 6901)."""
    return str(key).replace("~", "~0").replace("/", "~1")


def _at(doc: Any, pointer: str) -> Any:
    for token in pointer.split("/")[1:]:
        part = token.replace("~1", "/").replace("~0", "~")
        doc = doc[int(part)] if isinstance(doc, list) else doc[part]
    return doc


if __name__ == "__main__":
    sys.exit(main())
