"""Where the shipped files are: the one module that locates package data.

The repository keeps its data in top-level folders (``scenarios/``, ``populations/``,
``studies/``, ``static/``, ``docs/labs/``). ``pyproject.toml`` maps each of them to a
package of ``hri_data`` (``[tool.setuptools.package-dir]``), so a wheel installs them
next to the code and an editable install (``pip install -e``) finds them in the
checkout. Code asks :func:`shipped_dir` for a folder and never builds a path from the
location of a source file, so the same calls work from a checkout, an editable install
and a wheel installed anywhere.

The folders keep the repository's relative layout (a study's ``../populations/x.toml``
and a population's ``../scenarios/y.toml`` resolve the same way in a wheel).
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path
from typing import Literal

from .errors import ConfigError, HriError

Kind = Literal["scenarios", "populations", "studies", "static", "labs"]

PACKAGES: dict[Kind, str] = {
    "scenarios": "hri_data.scenarios",  # scenarios/*.toml
    "populations": "hri_data.populations",  # populations/*.toml
    "studies": "hri_data.studies",  # studies/*.toml
    "static": "hri_data.static",  # static/: the landing page, style sheets, lab pages
    "labs": "hri_data.labs",  # docs/labs/: handouts labN.md and starters/
}


def shipped_dir(kind: Kind) -> Path:
    """The folder of one kind of shipped file, on the file system (pip unpacks wheels;
    a zipped install is not supported and says so)."""
    try:
        package = PACKAGES[kind]
    except KeyError:
        raise HriError(f"no shipped folder {kind!r}; known: {', '.join(PACKAGES)}") from None
    try:
        root = files(package)
    except ModuleNotFoundError:
        raise HriError(
            f"package data {package} is not installed (pip install -e . in the checkout, "
            "or install the wheel)"
        ) from None
    if not isinstance(root, Path):
        raise HriError(f"package data {package} is not on the file system ({root!r})")
    return root


def shipped_names(kind: Kind) -> list[str]:
    """The bare names (file stems) of the shipped ``*.toml`` files of one kind."""
    return sorted(p.stem for p in shipped_dir(kind).glob("*.toml"))


def resolve_shipped(kind: Kind, name_or_path: str | Path, base_dir: Path | None = None) -> Path:
    """A TOML file from a path (absolute, or relative to ``base_dir`` or the current
    folder) or from the bare name of a shipped one (``paper_time_varying``). A path that
    does not exist, or an unknown name (listing the shipped ones), is a :class:`ConfigError`
    naming it."""
    p = Path(name_or_path)
    candidates = [p] if p.is_absolute() else [(base_dir or Path.cwd()) / p, Path.cwd() / p]
    for c in candidates:
        if c.is_file():
            return c.resolve()
    what = {"studies": "study"}.get(kind, kind.removesuffix("s"))  # for the messages
    stem = p.name.removesuffix(".toml")
    shipped = shipped_dir(kind) / f"{stem}.toml"
    if p.parent == Path(".") and shipped.is_file():
        return shipped
    if p.parent != Path(".") or p.suffix:
        raise ConfigError(f"cannot read {what} file: No such file or directory", key=str(p))
    import difflib

    names = shipped_names(kind)
    close = difflib.get_close_matches(stem, names, n=1, cutoff=0.6)
    hint = f"did you mean {close[0]}? " if close else ""
    raise ConfigError(
        f"no {what} file or shipped {what} named {str(name_or_path)!r}; {hint}shipped: "
        + ", ".join(names),
        key=what,
    )


__all__ = ["PACKAGES", "Kind", "resolve_shipped", "shipped_dir", "shipped_names"]
