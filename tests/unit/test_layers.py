"""The top-level folders import each other in one direction only: down the layers below, never in a circle.

Runtime imports count, at module level and inside functions; imports under ``if TYPE_CHECKING:`` do not
(they exist for the type checker and are never executed). ``config.urls`` and ``config.wsgi`` wire every app
together and sit on top; the rest of ``config`` (settings, env, celery, storage) is below every app.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
#: Bottom to top: a module may import its own folder and the folders of lower layers.
LAYERS: list[tuple[str, ...]] = [
    ("core",),
    ("simulation",),
    ("config",),
    ("accounts",),
    ("calibration",),
    ("jobs",),
    ("video_ingest",),
    ("conflicts",),
    ("worker",),
    ("config.urls", "config.wsgi"),
]
LEVEL = {name: level for level, names in enumerate(LAYERS) for name in names}
TOP_FOLDERS = [name for names in LAYERS for name in names if "." not in name]


def _unit(module: str) -> str:
    """The layer name of a dotted module (``config.urls`` is its own; other modules go by their folder)."""
    for wiring in LAYERS[-1]:
        if module == wiring or module.startswith(wiring + "."):
            return wiring
    return module.split(".")[0]


class _RuntimeImports(ast.NodeVisitor):
    def __init__(self) -> None:
        self.modules: list[tuple[int, str]] = []

    def visit_If(self, node: ast.If) -> None:
        test = node.test
        if (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
            isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
        ):
            for child in node.orelse:
                self.visit(child)
            return
        self.generic_visit(node)

    def visit_Import(self, node: ast.Import) -> None:
        self.modules.extend((node.lineno, alias.name) for alias in node.names)

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        if node.module and node.level == 0:
            self.modules.append((node.lineno, node.module))


def _edges() -> list[tuple[str, str, str]]:
    """(importing file:line, its layer unit, imported unit) for every import between two top-level units."""
    edges = []
    for folder in TOP_FOLDERS:
        for path in sorted((REPO / folder).rglob("*.py")):
            if "migrations" in path.parts:
                continue
            relative = path.relative_to(REPO)
            source = _unit(".".join(relative.with_suffix("").parts))
            visitor = _RuntimeImports()
            visitor.visit(ast.parse(path.read_text()))
            for line, module in visitor.modules:
                target = _unit(module)
                if target in LEVEL and target != source:
                    edges.append((f"{relative}:{line}", source, target))
    return edges


EDGES = _edges()


def test_the_import_graph_was_read() -> None:
    # Guards the test itself: the worker imports the jobs app, the core, and the apps below it.
    assert {("worker", "jobs"), ("worker", "core"), ("conflicts", "core")} <= {(s, t) for _, s, t in EDGES}


def test_every_import_points_down_the_layers() -> None:
    upward = [f"{where}: {src} imports {dst}" for where, src, dst in EDGES if LEVEL[dst] >= LEVEL[src]]
    assert upward == []


@pytest.mark.parametrize("low,high", [("jobs", "worker"), ("conflicts", "worker"), ("config", "jobs")])
def test_the_circles_of_issue_13_stay_open(low: str, high: str) -> None:
    assert not [where for where, source, target in EDGES if source == low and target == high]
