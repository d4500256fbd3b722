"""The package's modules import one another without a circle, so each can be read (and imported) alone."""

from __future__ import annotations

import ast
from pathlib import Path

import hoprs

PACKAGE = Path(hoprs.__file__).parent


def _imports(path: Path) -> set[str]:
    """The package's modules that ``path`` imports, at its top or inside a function."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            if node.level == 1 and node.module:
                names.add(node.module.split(".")[0])
            elif node.level == 1:
                names.update(alias.name for alias in node.names)
            elif node.module and node.module.startswith("hoprs."):
                names.add(node.module.split(".")[1])
        elif isinstance(node, ast.Import):
            names.update(a.name.split(".")[1] for a in node.names if a.name.startswith("hoprs."))
    return names


def _graph() -> dict[str, set[str]]:
    modules = {path.stem: path for path in PACKAGE.glob("*.py") if path.stem != "__init__"}
    return {name: _imports(path) & modules.keys() for name, path in modules.items()}


def _circle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle of ``graph`` (its modules in order), or None."""
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(name: str) -> list[str] | None:
        state[name] = 1
        path.append(name)
        for other in sorted(graph[name]):
            if state.get(other) == 1:
                return [*path[path.index(other) :], other]
            if other not in state and (found := visit(other)):
                return found
        state[name] = 2
        path.pop()
        return None

    for name in sorted(graph):
        if name not in state and (found := visit(name)):
            return found
    return None


def test_the_search_finds_a_circle() -> None:
    assert _circle({"config": {"flight"}, "flight": {"planning"}, "planning": {"config"}}) == [
        "config",
        "flight",
        "planning",
        "config",
    ]
    assert _circle({"config": {"hop"}, "flight": {"config", "hop"}, "hop": set()}) is None


def test_the_package_has_no_import_circle() -> None:
    graph = _graph()
    assert {"config", "flight", "hop", "planning"} <= graph.keys()
    assert "planning" in graph["flight"] and "config" in graph["planning"]  # the graph was read, edges and all
    assert _circle(graph) is None, " -> ".join(_circle(graph) or [])


def test_the_flight_time_needs_nothing_of_the_package() -> None:
    assert _graph()["hop"] == set()
