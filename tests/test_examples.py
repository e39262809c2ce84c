"""Every script in examples/ runs to the end, as a user would start it.

Each example is a single file with a ``main()``; here each runs in a fresh interpreter
from a folder outside the checkout (so that nothing depends on the working directory),
with its default arguments, and must exit 0 and print something. New examples are
picked up by their file name (``NN_name.py``). The project must be installed (an
editable install in a checkout, scripts/setup.sh).
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("[0-9][0-9]_*.py"))


def test_there_are_examples() -> None:
    assert len(EXAMPLES) >= 2, EXAMPLES


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_has_a_main(path: Path) -> None:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert "main" in names, f"{path.name} has no main()"
    assert ast.get_docstring(tree), f"{path.name} has no docstring saying what it shows"


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs(path: Path, tmp_path: Path) -> None:
    env = dict(os.environ, MPLBACKEND="Agg")  # the project is installed (scripts/setup.sh)
    out = subprocess.run(
        [sys.executable, str(path)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, f"{path.name} exited {out.returncode}:\n{out.stderr[-3000:]}"
    assert out.stdout.strip(), f"{path.name} printed nothing"
    assert "Traceback" not in out.stderr, out.stderr[-3000:]
    assert list(tmp_path.iterdir()) == [], f"{path.name} left files in the working directory"
