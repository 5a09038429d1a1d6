"""The pure core imports neither Django nor Celery, so it can be tested and reused alone."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
#: The pure core and the ground-truth harness: plain Python on numpy arrays, no framework, no Django app
#: (the same list as mypy's strict modules in pyproject.toml and the README's map).
PURE_PACKAGES = ["core", "simulation"]
#: Pure modules inside the Django apps: they may import the core and each other, but no framework.
APP_PURE_MODULES = [
    "config/env.py",
    "video_ingest/probe.py",
    "calibration/plan_image.py",
    "calibration/site_file.py",
    "conflicts/plots.py",
]
APP_FORBIDDEN = ("django", "celery", "kombu", "worker", "jobs", "accounts")
PURE_MODULES = [
    *APP_PURE_MODULES,
    *sorted(str(p.relative_to(REPO)) for package in PURE_PACKAGES for p in (REPO / package).rglob("*.py")),
]
#: Frameworks, and the Django apps that sit above the core (an import of one would pull Django in).
FORBIDDEN = (
    "django",
    "celery",
    "kombu",
    "accounts",
    "calibration",
    "config",
    "conflicts",
    "jobs",
    "video_ingest",
    "worker",
)


def _imported_roots(path: Path) -> set[str]:
    roots = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            roots.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            roots.add(node.module.split(".")[0])
    return roots


@pytest.mark.parametrize("module", PURE_MODULES)
def test_a_pure_core_module_imports_no_framework(module: str) -> None:
    forbidden = APP_FORBIDDEN if module in APP_PURE_MODULES else FORBIDDEN
    assert not _imported_roots(REPO / module) & set(forbidden)


def test_importing_the_pure_core_loads_no_framework_module() -> None:
    names = [m.removesuffix(".py").replace("/", ".") for m in PURE_MODULES if not m.endswith("__init__.py")]
    code = (
        "import sys\n"
        + "".join(f"import {name}\n" for name in names)
        + "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('django', 'celery', 'kombu'))\n"
        + "print(','.join(bad))\n"
    )
    result = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True)
    assert result.stdout.strip() == ""
