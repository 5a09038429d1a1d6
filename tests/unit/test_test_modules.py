"""No test module imports another test module: what tests share lives in conftest.py or a factory module.

A test module that imports another runs that module's tests' setup again and ties two files' tests together;
a factory (``tests/*_factory.py``, ``tests/unit/measures/scenes.py``, ``tests/browser/actions.py``) says what it
is for.
"""

from __future__ import annotations

import ast
from pathlib import Path

TESTS = Path(__file__).resolve().parents[1]


def _test_module_imports() -> list[str]:
    found = []
    for path in sorted(TESTS.rglob("test_*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names: list[str] = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""] + [alias.name for alias in node.names if node.level]
            if any(name.split(".")[-1].startswith("test_") for name in names):
                found.append(f"{path.relative_to(TESTS.parent)}:{node.lineno}")
    return found


def test_the_check_sees_the_tests() -> None:
    assert len(list(TESTS.rglob("test_*.py"))) > 50


def test_no_test_module_imports_another() -> None:
    assert _test_module_imports() == []
