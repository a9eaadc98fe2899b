"""The package's modules import one another without a cycle.

The graph is read from the sources with ``ast``, not from ``sys.modules``: every ``import`` and
``from ... import`` counts, at module level or inside a function (a lazy import still ties the
two modules together), absolute or relative. ``from a import b`` is an edge to the module
``a.b`` when there is one, else to ``a``; the parent packages that Python loads on the way are
not edges.
"""

from __future__ import annotations

import ast
import importlib.util
from pathlib import Path

PACKAGE = Path(importlib.util.find_spec("deimos").origin).parent  # type: ignore[union-attr,arg-type]


def modules(root: Path) -> dict[str, Path]:
    """Dotted module name -> source file, for every ``.py`` file of the package at ``root``."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = path.relative_to(root.parent).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def _imported(node: ast.Import | ast.ImportFrom, package: str) -> list[tuple[str, ...]]:
    """Per imported name, the modules it may be (most specific first), for ``package``'s code."""
    if isinstance(node, ast.Import):
        return [(alias.name,) for alias in node.names]
    base = node.module or ""
    if node.level:
        parts = package.split(".")
        base = ".".join(parts[: len(parts) - node.level + 1] + ([base] if base else []))
    return [(f"{base}.{alias.name}", base) for alias in node.names]


def import_graph(root: Path) -> dict[str, set[str]]:
    """Module -> the package's modules it imports, anywhere in its source."""
    known = modules(root)
    graph: dict[str, set[str]] = {}
    for name, path in known.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        deps: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if not isinstance(node, ast.Import | ast.ImportFrom):
                continue
            for candidates in _imported(node, package):
                hit = next((c for c in candidates if c in known), None)
                if hit is not None and hit != name:
                    deps.add(hit)
        graph[name] = deps
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One cycle per strongly connected group of modules, as ``[a, b, ..., a]``."""
    found: list[list[str]] = []
    state: dict[str, int] = {}  # 1: on the current path, 2: finished
    path: list[str] = []

    def visit(node: str) -> None:
        state[node] = 1
        path.append(node)
        for dep in sorted(graph[node]):
            if state.get(dep) == 1:
                cycle = [*path[path.index(dep):], dep]
                if not any(set(cycle) <= set(c) for c in found):
                    found.append(cycle)
            elif dep not in state:
                visit(dep)
        path.pop()
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node)
    return found


def test_the_package_has_no_import_cycle() -> None:
    graph = import_graph(PACKAGE)
    assert len(graph) > 50 and "deimos.tasks.rewards" in graph["deimos.tasks.env"]
    assert cycles(graph) == [], "import cycles: " + "; ".join(
        " -> ".join(c) for c in cycles(graph))


LEAVES = ("deimos.extras", "deimos.tasks.goal_terms", "deimos.tasks.names",
          "deimos.tasks.quaternion", "deimos.tasks.terrain_presets")
"""Modules that hold facts the others share, and so import nothing of the package."""


def test_the_shared_facts_sit_in_leaf_modules() -> None:
    graph = import_graph(PACKAGE)
    assert {leaf: graph[leaf] for leaf in LEAVES} == {leaf: set() for leaf in LEAVES}
    assert "deimos.tasks.rewards" not in graph["deimos.tasks.sim"]


def test_the_graph_sees_lazy_and_relative_imports(tmp_path: Path) -> None:
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("from .b import thing\n")
    (pkg / "a.py").write_text("import os\n\ndef f():\n    from pkg.sub import b\n")
    (pkg / "sub" / "b.py").write_text("from .. import a\nthing = 1\n")
    (pkg / "c.py").write_text("from pkg.sub import thing\nfrom . import a\n")
    graph = import_graph(pkg)
    assert graph == {"pkg": set(), "pkg.a": {"pkg.sub.b"}, "pkg.sub": {"pkg.sub.b"},
                     "pkg.sub.b": {"pkg.a"}, "pkg.c": {"pkg.sub", "pkg.a"}}
    assert cycles(graph) == [["pkg.a", "pkg.sub.b", "pkg.a"]]
