"""The architecture, as imports: no import cycle in ``planner/`` and ``app/``, and a pure core.

The import graph is read with :mod:`ast`, not by importing: every ``import`` and ``from ... import``
counts, function-local ones included (an import moved into a function to dodge a cycle is still the
cycle); imports under ``if TYPE_CHECKING:`` do not (they never run). An edge goes to the deepest module
of ours that an import names (``from planner.maps import grid`` is an edge to ``planner.maps.grid``);
importing one's own package is no edge.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("planner", "app")
CORE_MAY_NOT_IMPORT = ("argparse", "viser", "trimesh", "app")
"""What no module under planner/ imports: the command line, the front end and its 3D library."""


def modules() -> dict[str, Path]:
    out = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            name = ".".join(path.relative_to(ROOT).with_suffix("").parts)
            out[name.removesuffix(".__init__")] = path
    return out


def _is_type_checking(test: ast.expr) -> bool:
    return any(
        isinstance(n, ast.Name)
        and n.id == "TYPE_CHECKING"
        or isinstance(n, ast.Attribute)
        and n.attr == "TYPE_CHECKING"
        for n in ast.walk(test)
    )


def imported_names(tree: ast.Module, package: str) -> Iterator[tuple[str, int]]:
    """Every absolute module name an import statement names, with its line (``TYPE_CHECKING`` blocks skipped).

    Args:
        tree: the module's syntax tree.
        package: the package relative imports are resolved against.
    """
    stack: list[ast.AST] = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            stack.extend(node.orelse)
            continue
        stack.extend(ast.iter_child_nodes(node))
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                parts = parts[: len(parts) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            yield base, node.lineno
            for alias in node.names:
                yield f"{base}.{alias.name}", node.lineno


def import_graph() -> tuple[dict[str, set[str]], dict[str, set[str]]]:
    """``(edges, external)``: our module -> our modules it imports; our module -> every top-level name it imports."""
    mods = modules()
    edges: dict[str, set[str]] = {m: set() for m in mods}
    external: dict[str, set[str]] = {m: set() for m in mods}
    for name, path in mods.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for imported, _ in imported_names(tree, package):
            external[name].add(imported.partition(".")[0])
            target = imported
            while target and target not in mods:
                target = target.rpartition(".")[0]
            if target and target != name and not name.startswith(target + "."):
                edges[name].add(target)
    return edges, external


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm, iteratively), sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    found: list[list[str]] = []
    for root in sorted(edges):
        if root in index:
            continue
        work: list[tuple[str, Iterator[str]]] = [(root, iter(sorted(edges[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(edges[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return sorted(found)


def test_the_cycle_finder_finds_cycles_and_only_cycles() -> None:
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set(), "c": {"d"}, "d": {"c"}}) == [["c", "d"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_the_graph_counts_function_local_imports_and_not_type_checking_ones() -> None:
    tree = ast.parse(
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from app.web import server\n"
        "def f():\n    from planner.maps import grid\n    import planner.pipeline\n"
        "from . import sibling\n"
    )
    names = {n for n, _ in imported_names(tree, "app.cli")}
    assert {"planner.maps.grid", "planner.pipeline", "app.cli.sibling"} <= names
    assert "app.web.server" not in names


def test_no_import_cycles() -> None:
    edges, _ = import_graph()
    found = cycles(edges)
    assert not found, "import cycles: " + "; ".join(" <-> ".join(c) for c in found)


@pytest.mark.parametrize("forbidden", CORE_MAY_NOT_IMPORT)
def test_the_core_imports_no_cli_and_no_front_end(forbidden: str) -> None:
    _, external = import_graph()
    offenders = sorted(m for m, names in external.items() if m.split(".")[0] == "planner" and forbidden in names)
    assert not offenders, f"{forbidden} imported by {', '.join(offenders)}"
