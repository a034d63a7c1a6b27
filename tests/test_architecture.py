"""The code's shape, read from the source with ``ast``.

* The import graph of dynamics, optimizer, app and bench (imports at module level and inside
  functions, relative imports resolved, a name imported from a package followed to the module
  that defines it) has no cycle.
* No module imports a ``_private`` name from another project module.
* Dependencies point one way: app -> optimizer -> dynamics (dynamics imports neither,
  optimizer does not import app); bench may use all three, none of them uses bench.
* No .py file of those packages is over 500 lines.
* No tracker number and no possessive of "today" in the code, the tests or the published
  OpenAPI text.

Imports under ``if TYPE_CHECKING:`` are not edges (they never run) but do say where a
package's lazily exported names live.
"""

from __future__ import annotations

import ast
import json
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from tests.support.service import builtin, client

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("dynamics", "optimizer", "app", "bench")
#: Layers from the bottom: a package may import only packages at its own layer or below.
LAYERS = {"dynamics": 0, "optimizer": 1, "app": 2, "bench": 3}
MAX_LINES = 500
#: Folders searched for forbidden wording (the code and the tests).
WORDING_DIRS = ("dynamics", "optimizer", "app", "bench", "tests", "scripts", "deploy")
#: A tracker reference or the possessive of "today", built from pieces so that this file does
#: not match itself.
FORBIDDEN = re.compile("iss" + r"ue\s+[0-9]+" + "|" + "tod" + "ay['\u2019]s", re.IGNORECASE)


@dataclass(frozen=True)
class Import:
    """One imported module (and name, for ``from m import name``) at a line of a module;
    relative: written with dots; top: at module level (not inside a function or class)."""

    source: str
    target: str
    name: str | None
    line: int
    relative: bool = False
    top: bool = True


def module_files() -> dict[str, Path]:
    """Dotted module name -> file, for every .py file of the packages."""
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            if "__pycache__" in parts:
                continue
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


MODULES = module_files()
TREES = {name: ast.parse(path.read_text(), str(path)) for name, path in MODULES.items()}


def _package_of(module: str) -> str:
    """The package a module's relative imports start from."""
    return module if MODULES[module].name == "__init__.py" else module.rpartition(".")[0]


def _absolute(module: str, node: ast.ImportFrom) -> str:
    """The absolute module name of ``from <node.module> import ...`` in ``module``."""
    if not node.level:
        return node.module or ""
    base = _package_of(module).split(".")
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _module_named(name: str, importer: str) -> str | None:
    """The project module ``name`` means in ``importer``: itself, or a sibling inside bench
    (its scripts import each other as ``import auto07p`` when run as files)."""
    if name in MODULES:
        return name
    if importer.startswith("bench.") and f"bench.{name}" in MODULES:
        return f"bench.{name}"
    return None


def _project_module(name: str, importer: str) -> str | None:
    """The longest prefix of dotted ``name`` that is a project module (``import a.b.c``)."""
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        found = _module_named(".".join(parts[:k]), importer)
        if found:
            return found
    return None


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _import_nodes(tree: ast.AST) -> Iterator[tuple[ast.Import | ast.ImportFrom, bool, bool]]:
    """Every import statement with (at module level, under ``if TYPE_CHECKING``)."""

    def walk(node: ast.AST, top: bool, typing_only: bool):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.Import | ast.ImportFrom):
                yield child, top, typing_only
            elif isinstance(child, ast.If) and _is_type_checking(child.test):
                for stmt in child.body:
                    yield from walk(ast.Module(body=[stmt], type_ignores=[]), top, True)
                for stmt in child.orelse:
                    yield from walk(ast.Module(body=[stmt], type_ignores=[]), top, typing_only)
            else:
                inner = top and not isinstance(
                    child, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef | ast.Lambda
                )
                yield from walk(child, inner, typing_only)

    yield from walk(tree, True, False)


def _bindings() -> dict[str, dict[str, tuple[str, str | None]]]:
    """Per module, the names its top-level imports bind: name -> (module, name in it or None
    for a module)."""
    out: dict[str, dict[str, tuple[str, str | None]]] = {}
    for module, tree in TREES.items():
        names: dict[str, tuple[str, str | None]] = {}
        for node, top, _ in _import_nodes(tree):
            if not top or not isinstance(node, ast.ImportFrom):
                continue
            source = _absolute(module, node)
            for alias in node.names:
                if alias.name != "*":
                    names[alias.asname or alias.name] = (source, alias.name)
        out[module] = names
    return out


BINDINGS = _bindings()


def _defining_module(module: str, name: str, source: str) -> tuple[str, str]:
    """Follow ``from module import name`` through re-exports to (defining module, name)."""
    seen = set()
    while (module, name) not in seen:
        seen.add((module, name))
        if f"{module}.{name}" in MODULES:
            return f"{module}.{name}", ""
        bound = BINDINGS.get(module, {}).get(name)
        if bound is None:
            return module, name
        target = _module_named(bound[0], source)
        if f"{bound[0]}.{bound[1]}" in MODULES:
            return f"{bound[0]}.{bound[1]}", ""
        if target is None:
            return module, name
        module, name = target, bound[1] or ""
    return module, name


def project_imports() -> list[Import]:
    """Every import of one project module by another (TYPE_CHECKING blocks left out)."""
    out = []
    for module, tree in TREES.items():
        for node, top, typing_only in _import_nodes(tree):
            if typing_only:
                continue
            if isinstance(node, ast.Import):
                for alias in node.names:
                    target = _project_module(alias.name, module)
                    if target:
                        out.append(Import(module, target, None, node.lineno, top=top))
                continue
            source = _absolute(module, node)
            base = _module_named(source, module)
            relative = bool(node.level)
            for alias in node.names:
                sub = _module_named(f"{source}.{alias.name}", module)
                if sub:
                    out.append(Import(module, sub, None, node.lineno, relative, top))
                elif base is None:
                    continue
                elif alias.name == "*":
                    out.append(Import(module, base, None, node.lineno, relative, top))
                else:
                    target, name = _defining_module(base, alias.name, module)
                    imported = alias.name if name else None
                    out.append(Import(module, target, imported, node.lineno, relative, top))
    return [i for i in out if i.target != i.source]


IMPORTS = project_imports()


def _cycles(edges: dict[str, set[str]]) -> list[tuple[list[str], list[str]]]:
    """Each strongly connected group of modules (Tarjan) with one cycle through it
    (a -> ... -> a)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    groups: list[list[str]] = []

    def connect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                groups.append(sorted(group))

    for v in sorted(edges):
        if v not in index:
            connect(v)
    return [(group, _one_cycle(group, edges)) for group in groups]


def _one_cycle(group: list[str], edges: dict[str, set[str]]) -> list[str]:
    """A shortest cycle through the group's first module, inside the group."""
    start, members = group[0], set(group)
    paths = {start: [start]}
    frontier = [start]
    while frontier:
        nxt = []
        for v in frontier:
            for w in sorted(edges.get(v, set()) & members):
                if w == start:
                    return paths[v] + [start]
                if w not in paths:
                    paths[w] = paths[v] + [w]
                    nxt.append(w)
        frontier = nxt
    return group


def test_the_graph_reader_sees_relative_function_level_and_script_imports():
    """The reader itself: relative and function-level imports are resolved to project
    modules, and bench's scripts import their siblings (``from bench import auto07p`` from a
    folder without __init__.py, and the bare ``import auto07p`` of a script run as a file)."""
    assert any(i.relative for i in IMPORTS) and any(not i.top for i in IMPORTS)
    assert all(i.target in MODULES and i.source in MODULES for i in IMPORTS)
    bench = [i for i in IMPORTS if i.source == "bench.vs_auto" and i.target == "bench.auto07p"]
    assert len(bench) == 2, bench
    assert len({i.source for i in IMPORTS}) > 0.5 * len(MODULES)


def test_the_import_graph_has_no_cycle():
    edges: dict[str, set[str]] = {}
    for i in IMPORTS:
        edges.setdefault(i.source, set()).add(i.target)
    cycles = _cycles(edges)
    lines = []
    for group, cycle in cycles:
        lines.append(f"{len(group)} modules in a circle: {', '.join(group)}; one cycle:")
        lines.append("  " + " -> ".join(cycle))
        for a, b in zip(cycle, cycle[1:]):
            where = sorted({i.line for i in IMPORTS if i.source == a and i.target == b})
            lines.append(f"    {MODULES[a].relative_to(ROOT)}:{where} imports {b}")
    assert not cycles, "import cycles:\n" + "\n".join(lines)


def test_no_private_name_is_imported_from_another_module():
    bad = [
        f"{MODULES[i.source].relative_to(ROOT)}:{i.line}: {i.name} from {i.target}"
        for i in IMPORTS
        if i.name and i.name.startswith("_") and not i.name.startswith("__")
    ]
    assert not bad, "private names imported across modules:\n" + "\n".join(sorted(set(bad)))


def test_dependencies_point_from_app_to_optimizer_to_dynamics():
    up = sorted(
        {
            f"{MODULES[i.source].relative_to(ROOT)}:{i.line} imports {i.target}"
            for i in IMPORTS
            if LAYERS[i.target.split(".")[0]] > LAYERS[i.source.split(".")[0]]
        }
    )
    assert not up, "imports against app -> optimizer -> dynamics:\n" + "\n".join(up)


def test_no_python_file_is_over_500_lines():
    long = {
        str(path.relative_to(ROOT)): n
        for path in MODULES.values()
        if (n := len(path.read_text().splitlines())) > MAX_LINES
    }
    assert not long, f"files over {MAX_LINES} lines: {long}"


def _wording_hits(text: str, where: str) -> list[str]:
    return [
        f"{where}:{text.count(chr(10), 0, m.start()) + 1}: {m.group(0)!r}"
        for m in FORBIDDEN.finditer(text)
    ]


def test_the_wording_pattern_finds_what_it_forbids():
    assert _wording_hits("see " + "is" + "sue 24 and tod" + "ay's design", "x") == [
        "x:1: " + repr("is" + "sue 24"),
        "x:1: " + repr("tod" + "ay's"),
    ]
    assert not _wording_hits("an issue with today and 24 issues", "x")


def test_no_tracker_numbers_or_todays_in_code_tests_or_the_openapi_text(tmp_path):
    hits = []
    for folder in WORDING_DIRS:
        for path in sorted((ROOT / folder).rglob("*")):
            rel = path.relative_to(ROOT)
            if not path.is_file() or any(p.startswith((".", "__pycache__")) for p in rel.parts):
                continue
            try:
                text = path.read_text()
            except UnicodeDecodeError:
                continue  # images, fonts
            hits += _wording_hits(text, str(rel))
    with client(tmp_path, builtin()) as c:
        document = json.dumps(c.app.openapi(), indent=1, ensure_ascii=False)
    hits += _wording_hits(document, "openapi.json")
    assert not hits, "tracker numbers or the possessive of today:\n" + "\n".join(hits)
