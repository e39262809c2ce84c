"""docs/design.md stays true to the code: every file and test it names exists, and every
comment in the code that points to one of its decisions (``docs/design.md, E<n>``)
points to a decision the document has."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "design.md"
SOURCES = ("hri_core", "app", "tests", "scenarios", "examples")


def _text() -> str:
    return DOC.read_text(encoding="utf-8")


def test_every_named_file_and_test_exists() -> None:
    named = re.findall(
        r"`((?:hri_core|app|tests|examples|benchmarks)/[\w/]+\.py)(?:::(\w+))?`", _text()
    )
    assert named, "the document names no file"
    for path, test in named:
        f = ROOT / path
        assert f.is_file(), path
        if test:
            assert re.search(rf"^def {test}\(", f.read_text(encoding="utf-8"), re.M), (path, test)


def test_every_pointer_in_the_code_has_its_decision() -> None:
    decisions = set(re.findall(r"^### (E\d+)\. ", _text(), re.M))
    assert decisions == {f"E{i}" for i in range(1, 10)}  # the nine open points
    pointers: dict[str, list[str]] = {}
    for top in SOURCES:
        for f in (ROOT / top).rglob("*"):
            if f.suffix not in (".py", ".toml") or ".venv" in f.parts:
                continue
            text = f.read_text(encoding="utf-8")
            for m in re.finditer(r"docs/design\.md,?\s+(E\d+)", text):
                pointers.setdefault(m.group(1), []).append(str(f.relative_to(ROOT)))
    assert pointers, "no code points to the decisions"
    unknown = {k: v for k, v in pointers.items() if k not in decisions}
    assert unknown == {}
