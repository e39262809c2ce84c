"""The instructor pack: what a course keeps out of the students' hands.

A pack is a folder outside the repository and outside the wheel (see
``docs/labs/README.md``, "Two workflows"):

- ``pack.toml``: ``secret`` (random hex, made by ``hri lab pack init``), ``rounds`` (how
  many independent draws of hidden inputs every randomised check must pass, default 3),
  ``timeout`` [s] per check (default 60), optionally ``course``;
- ``solutions/``: the instructor's reference solutions, named like the starters
  (``lab1_limb.py`` ...); ``hri lab check N --pack DIR`` grades them.

Graded runs draw their hidden inputs from ``sha256(secret, nonce, lab, round)``: the
nonce is fresh for every run (recorded in the results, ``--nonce`` replays it), so
neither reading the pack nor re-running the grader lets a submission know its inputs in
advance. Without a pack the grader runs the same checks on public draws (a
"self-check"); a seed the student chooses (``--seed`` / ``HRI_LAB_SEED``) makes it
"practice". Only a graded verdict counts for a course.
"""

from __future__ import annotations

import hashlib
import os
import secrets
import shutil
import tomllib
from dataclasses import dataclass
from pathlib import Path

from . import LABS
from .errors import BadInput

PUBLIC_SEEDS = (2014, 2015)  # the self-check's draws (anyone can read them)
DEFAULT_ROUNDS = 3


@dataclass(frozen=True)
class Pack:
    root: Path
    secret: str
    rounds: int = DEFAULT_ROUNDS
    timeout: float = 60.0
    course: str = ""

    def solution(self, lab: int) -> Path | None:
        name = LABS[lab].solution
        return self.root / "solutions" / name if name else None


def load_pack(root: str | Path) -> Pack:
    """Read ``root/pack.toml``; :class:`BadInput` naming the problem."""
    root = Path(root)
    f = root / "pack.toml"
    if not f.is_file():
        raise BadInput(f"{root} is not an instructor pack (no pack.toml; hri lab pack init)")
    try:
        data = tomllib.loads(f.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise BadInput(f"{f}: {exc}") from None
    secret = data.get("secret")
    if not isinstance(secret, str) or len(secret) < 32:
        raise BadInput(f"{f}: secret must be a string of at least 32 characters")
    rounds = data.get("rounds", DEFAULT_ROUNDS)
    if isinstance(rounds, bool) or not isinstance(rounds, int) or not 1 <= rounds <= 20:
        raise BadInput(f"{f}: rounds must be an integer in 1..20, got {rounds!r}")
    timeout = data.get("timeout", 60.0)
    if isinstance(timeout, bool) or not isinstance(timeout, int | float) or timeout <= 0:
        raise BadInput(f"{f}: timeout must be a number of seconds > 0, got {timeout!r}")
    return Pack(root, secret, rounds, float(timeout), str(data.get("course", "")))


def init_pack(root: Path, solutions: Path | None = None) -> Pack:
    """Create a pack folder with a fresh secret; copy reference solutions from
    ``solutions`` (files named like the starters) when given."""
    if (root / "pack.toml").exists():
        raise BadInput(f"{root} already holds a pack.toml (not overwritten)")
    (root / "solutions").mkdir(parents=True, exist_ok=True)
    copied = []
    if solutions is not None:
        if not solutions.is_dir():
            raise BadInput(f"--solutions {solutions}: not a folder")
        for info in LABS.values():
            if info.solution and (solutions / info.solution).is_file():
                shutil.copyfile(solutions / info.solution, root / "solutions" / info.solution)
                copied.append(info.solution)
    text = (
        "# hri-intent instructor pack: keep this folder out of the students' reach and out\n"
        '# of any public repository (docs/labs/README.md, "Two workflows").\n'
        f'secret = "{secrets.token_hex(32)}"\n'
        f"rounds = {DEFAULT_ROUNDS}  # independent hidden draws every randomised check passes\n"
        "timeout = 60.0  # [s] per check\n"
        'course = ""\n'
    )
    from hri_core.atomic import atomic_write_text

    atomic_write_text(root / "pack.toml", text)
    readme = (
        "Reference solutions, named like the starters in docs/labs/starters/:\n"
        + "".join(f"  {i.solution}\n" for i in LABS.values() if i.solution)
        + f"copied: {', '.join(copied) or 'none'}\n"
    )
    atomic_write_text(root / "solutions" / "README.txt", readme)
    return load_pack(root)


def new_nonce() -> str:
    return os.urandom(16).hex()


def graded_seeds(pack: Pack, lab: int, nonce: str) -> tuple[int, ...]:
    """``pack.rounds`` seeds nobody can choose or predict without the secret and nonce."""
    out = []
    for r in range(pack.rounds):
        h = hashlib.sha256(f"{pack.secret}|{nonce}|lab{lab}|round{r}".encode()).digest()
        out.append(int.from_bytes(h[:8], "little"))
    return tuple(out)
