"""The import graph of setfusion, planning and experiments: acyclic, one-way, no privates.

Every module's imports are read with :mod:`ast` (function-level ones included, ``if
TYPE_CHECKING:`` blocks left out) and resolved to modules of the three packages. The tests
assert that the graph has no cycle, that nothing imports upward (``setfusion`` ← ``planning`` ←
``experiments``), and that no module imports another module's underscore names.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("setfusion", "planning", "experiments")
LAYER = {name: i for i, name in enumerate(PACKAGES)}  # a package may import lower layers only


@dataclass(frozen=True)
class Import:
    """One resolved import: ``source`` imports ``target`` (``names`` taken from it) at ``line``."""

    source: str
    target: str
    line: int
    names: tuple[str, ...] = ()

    def where(self) -> str:
        """``path:line`` of the import statement."""
        return f"{module_path(self.source).relative_to(ROOT)}:{self.line}"


def module_name(path: Path) -> str:
    """Dotted name of a module file (a package's ``__init__`` is the package)."""
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def module_path(name: str) -> Path:
    """The file of a dotted module name of the three packages."""
    base = ROOT.joinpath(*name.split("."))
    return base.with_suffix(".py") if base.with_suffix(".py").is_file() else base / "__init__.py"


MODULES = {module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _statements(tree: ast.AST) -> list[ast.Import | ast.ImportFrom]:
    """Every import statement at any depth, except under ``if TYPE_CHECKING:``."""
    out: list[ast.Import | ast.ImportFrom] = []
    stack: list[ast.AST] = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            stack.extend(node.orelse)  # the else branch runs
            continue
        if isinstance(node, ast.Import | ast.ImportFrom):
            out.append(node)
        stack.extend(ast.iter_child_nodes(node))
    return out


def _absolute(source: str, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    package = source if MODULES[source].name == "__init__.py" else source.rpartition(".")[0]
    for _ in range(node.level - 1):
        package = package.rpartition(".")[0]
    return f"{package}.{node.module}" if node.module else package


def imports_of(source: str) -> list[Import]:
    """The imports of one module that land in the three packages."""
    tree = ast.parse(MODULES[source].read_text(encoding="utf-8"))
    out: list[Import] = []
    for node in _statements(tree):
        if isinstance(node, ast.Import):
            out += [Import(source, a.name, node.lineno) for a in node.names if a.name in MODULES]
            continue
        base = _absolute(source, node)
        plain: list[str] = []
        for a in node.names:
            sub = f"{base}.{a.name}"
            if sub in MODULES:  # ``from package import module``
                out.append(Import(source, sub, node.lineno))
            else:
                plain.append(a.name)
        if plain and base in MODULES:
            out.append(Import(source, base, node.lineno, tuple(plain)))
    return out


GRAPH = {m: imports_of(m) for m in MODULES}


def _cycles() -> list[list[str]]:
    """Strongly connected components of more than one module, or a module importing itself."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:  # Tarjan
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for e in GRAPH[v]:
            w = e.target
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or any(e.target == v for e in GRAPH[v]):
                out.append(sorted(comp))

    for m in sorted(GRAPH):
        if m not in index:
            visit(m)
    return out


def _describe(component: list[str]) -> str:
    """One cycle of a component, each edge with the import's file and line."""
    members = set(component)
    start = component[0]
    path, edges, seen = [start], [], {start}
    while True:  # walk inside the component until a module repeats
        edge = next(e for e in GRAPH[path[-1]] if e.target in members
                    and (e.target not in seen or e.target == start))
        edges.append(edge)
        if edge.target in seen:
            break
        seen.add(edge.target)
        path.append(edge.target)
    loop = edges[[e.source for e in edges].index(edges[-1].target):]
    steps = "; ".join(f"{e.source} -> {e.target} ({e.where()})" for e in loop)
    return f"cycle among {', '.join(component)}: {steps}"


def test_the_graph_covers_every_module():
    assert {"setfusion", "planning", "experiments", "experiments.tracker"} <= set(MODULES)
    # the resolver sees relative, absolute and function-level imports
    targets = {e.target for e in GRAPH["experiments.runner"]}
    assert {"experiments.config", "setfusion.errors", "planning.suf"} <= targets


def test_type_checking_imports_are_left_out():
    tree = ast.parse("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import a\n"
                     "else:\n    import b\ndef f():\n    import c\n")
    assert sorted(a.name for n in _statements(tree) for a in n.names) == [
        "TYPE_CHECKING", "b", "c"]


def test_no_import_cycle():
    found = [_describe(c) for c in _cycles()]
    assert not found, f"{len(found)} import cycle(s):\n" + "\n".join(found)


def test_no_upward_import():
    upward = [f"{e.source} -> {e.target} ({e.where()})" for edges in GRAPH.values()
              for e in edges
              if LAYER[e.target.partition(".")[0]] > LAYER[e.source.partition(".")[0]]]
    assert not upward, "imports against setfusion <- planning <- experiments:\n" + "\n".join(
        upward)


@pytest.mark.parametrize("package", PACKAGES)
def test_no_private_name_imported_from_another_module(package):
    private = [f"{e.source} imports {n} from {e.target} ({e.where()})"
               for m, edges in GRAPH.items() if m.partition(".")[0] == package
               for e in edges for n in e.names
               if n.startswith("_") and not n.startswith("__") and e.target != e.source]
    assert not private, "\n".join(private)
