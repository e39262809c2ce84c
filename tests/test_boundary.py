"""The core library stays free of the web stack: ``hri_core`` never imports viser,
FastAPI, uvicorn or Starlette (the app layer does), so headless runs and the teaching
labs need none of them. The labs (``hri_labs``) sit outside the core: the core imports
neither them nor the app, and the labs do not import the web stack either."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import hri_core
import hri_labs

FORBIDDEN = frozenset({"viser", "fastapi", "uvicorn", "starlette"})
CORE = Path(hri_core.__file__).resolve().parent
LABS = Path(hri_labs.__file__).resolve().parent


def _imported_roots(tree: ast.AST) -> set[str]:
    roots: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            roots.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            roots.add(node.module.split(".")[0])
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute | ast.Name)
            and getattr(node.func, "attr", getattr(node.func, "id", "")) == "import_module"
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            roots.add(node.args[0].value.split(".")[0])
    return roots


def test_walker_sees_imports() -> None:
    src = (
        "import viser.x\nfrom fastapi import A\n"
        "import importlib\nimportlib.import_module('uvicorn')\n"
    )
    assert _imported_roots(ast.parse(src)) >= {"viser", "fastapi", "uvicorn"}


def test_no_web_stack_imports_in_core_sources() -> None:
    files = sorted(CORE.rglob("*.py"))
    assert len(files) >= 10  # the walk found the package
    offenders = {}
    for path in files:
        bad = _imported_roots(ast.parse(path.read_text(), filename=str(path))) & FORBIDDEN
        if bad:
            offenders[str(path.relative_to(CORE))] = sorted(bad)
    assert not offenders, f"hri_core imports the web stack: {offenders}"


def test_the_core_imports_neither_the_labs_nor_the_app() -> None:
    offenders = {}
    for path in sorted(CORE.rglob("*.py")):
        bad = _imported_roots(ast.parse(path.read_text(), filename=str(path))) & {"hri_labs", "app"}
        if bad:
            offenders[str(path.relative_to(CORE))] = sorted(bad)
    assert not offenders, f"hri_core imports the layers above it: {offenders}"


def test_the_labs_import_no_web_stack() -> None:
    files = sorted(LABS.rglob("*.py"))
    assert len(files) >= 10
    offenders = {}
    for path in files:
        bad = _imported_roots(ast.parse(path.read_text(), filename=str(path)))
        if bad & (FORBIDDEN | {"app"}):
            offenders[str(path.relative_to(LABS))] = sorted(bad & (FORBIDDEN | {"app"}))
    assert not offenders, f"hri_labs imports the web layer: {offenders}"


def test_importing_the_lane_loads_no_web_stack() -> None:
    code = (
        "import hri_core.lane, sys; "
        "assert not any(m.split('.')[0] in {'viser','fastapi','uvicorn','starlette'} "
        "for m in sys.modules), sorted(m for m in sys.modules "
        "if m.split('.')[0] in {'viser','fastapi','uvicorn','starlette'})"
    )
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert res.returncode == 0, res.stderr
