"""Packaging facts that the slow wheel test (tests/test_wheel.py) would only find late:
every code package is listed in ``pyproject.toml``, every shipped file matches a
package-data pattern, and data is found through ``hri_core.resources`` alone."""

from __future__ import annotations

import fnmatch
import re
import tomllib
from pathlib import Path
from typing import Any

import pytest

from hri_core.errors import ConfigError, HriError
from hri_core.resources import PACKAGES, resolve_shipped, shipped_dir, shipped_names

REPO = Path(__file__).resolve().parents[1]
CODE = ("hri_core", "hri_labs", "app")


def _setuptools() -> dict[str, Any]:
    data = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))
    return dict(data["tool"]["setuptools"])


def test_every_code_package_is_listed_in_pyproject() -> None:
    listed = set(_setuptools()["packages"])
    found = {
        ".".join(init.parent.relative_to(REPO).parts)
        for top in CODE
        for init in (REPO / top).rglob("__init__.py")
    }
    assert found - listed == set(), "add these to [tool.setuptools] packages"
    assert not [p for p in listed if p.split(".")[0] in CODE and p not in found], "stale"


def test_the_data_packages_are_the_ones_resources_locates() -> None:
    st = _setuptools()
    package_dir: dict[str, str] = st["package-dir"]
    assert set(PACKAGES.values()) == set(package_dir), "resources.PACKAGES vs package-dir"
    for kind, package in PACKAGES.items():
        folder = REPO / package_dir[package]
        assert shipped_dir(kind).resolve() == folder.resolve(), kind


def test_every_shipped_file_is_in_the_package_data() -> None:
    """A new file type in a data folder (say static/app.js) must not be silently left
    out of the wheel: each file matches its package's package-data patterns."""
    st = _setuptools()
    package_dir: dict[str, str] = st["package-dir"]
    patterns: dict[str, list[str]] = st["package-data"]
    missing = []
    for package, folder in package_dir.items():
        root = REPO / folder
        for f in root.rglob("*"):
            rel = f.relative_to(root)
            if f.is_dir() or "__pycache__" in rel.parts or f.name == "__init__.py":
                continue
            sub = ".".join((package, *rel.parts[:-1]))
            if not any(fnmatch.fnmatch(f.name, p) for p in patterns.get(sub, [])):
                missing.append(str(f.relative_to(REPO)))
    assert missing == [], "not matched by [tool.setuptools.package-data]"


def test_bare_names_and_paths_resolve() -> None:
    p = resolve_shipped("scenarios", "paper_time_varying")
    assert p == shipped_dir("scenarios") / "paper_time_varying.toml"
    assert resolve_shipped("scenarios", str(p)) == p  # a path still works
    assert resolve_shipped("studies", "ci_wrist_grid").name == "ci_wrist_grid.toml"
    assert "paper_time_varying" in shipped_names("scenarios")
    with pytest.raises(ConfigError, match=r"study: no study file or shipped study named"):
        resolve_shipped("studies", "ci_wrist_gird")
    with pytest.raises(ConfigError, match="did you mean ci_wrist_grid"):
        resolve_shipped("studies", "ci_wrist_gird")
    with pytest.raises(ConfigError, match="cannot read scenario file"):
        resolve_shipped("scenarios", "nowhere/paper_time_varying.toml")
    with pytest.raises(HriError, match="no shipped folder 'recipes'"):
        shipped_dir("recipes")  # type: ignore[arg-type]


def test_no_source_builds_a_path_into_the_checkout() -> None:
    """Data is found through hri_core.resources, never from a source file's location
    (``Path(__file__).parent.parent / "scenarios"``), and no child process is given a
    PYTHONPATH."""
    up = re.compile(r"__file__\).*\.(parent\.parent|parents\[)|REPO_ROOT|env\[\"PYTHONPATH")
    offenders = [
        f"{f.relative_to(REPO)}:{i}: {line.strip()}"
        for top in CODE
        for f in (REPO / top).rglob("*.py")
        for i, line in enumerate(f.read_text(encoding="utf-8").splitlines(), 1)
        if up.search(line)
    ]
    assert offenders == []
