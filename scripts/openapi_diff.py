"""Differences between a saved OpenAPI document and the app's own.

Usage: ``python scripts/openapi_diff.py BASELINE.json [--all]``. Prints one line per difference
(JSON path, what changed) and a count per kind; exits 1 when anything differs other than an
added ``description`` or an added ``x-unit`` (``--all`` lists those too, else only counts them).
The app is built with default settings in a temporary data directory.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from collections import Counter
from typing import Any

__all__ = ["diff", "main"]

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


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("baseline")
    p.add_argument("--all", action="store_true", help="list the allowed differences too")
    args = p.parse_args(argv)

    from app.service import Settings, create_app

    with open(args.baseline) as f:
        old = json.load(f)
    with tempfile.TemporaryDirectory() as d:
        new = json.loads(json.dumps(create_app(Settings(data_dir=d)).openapi()))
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
