"""What a check sees and what it reports: :class:`Check`, :class:`Context` (the
submission behind its channel, the run length, the seeded draws), :class:`Draws` and
:class:`CheckResult`.

The checks (:mod:`hri_labs.checks`) and the grader (:mod:`hri_labs.grader`) both import
this module; the grader imports the checks, and the checks never import the grader.
"""

from __future__ import annotations

import os
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import LabInfo
from .channel import Submission
from .errors import CheckFailed, StudentError
from .pack import PUBLIC_SEEDS, Pack, graded_seeds, new_nonce

DEFAULT_DURATION = 4.0  # [s] length of the grader's simulated runs
QUICK_DURATION = 2.0  # [s] with HRI_LAB_QUICK=1


# ------------------------------------------------------------------------------ results
@dataclass
class CheckResult:
    name: str
    status: str  # "pass", "fail" or "skip"
    detail: str = ""
    hint: str = ""
    seconds: float = 0.0


@dataclass(frozen=True)
class Check:
    """One check. ``fn(ctx)`` returns a one-line detail on success and raises
    :class:`CheckFailed` otherwise; ``needs`` names checks that must have passed;
    ``drawn`` checks use hidden random inputs and run once per draw."""

    name: str
    fn: Callable[[Context], str]
    needs: tuple[str, ...] = ()
    drawn: bool = True


@dataclass(frozen=True)
class Draws:
    """Where the hidden inputs come from: ``mode`` is "graded", "self-check" or
    "practice"; ``nonce`` is recorded with graded results."""

    mode: str
    seeds: tuple[int, ...]
    nonce: str = ""

    @staticmethod
    def for_run(lab: int, pack: Pack | None, seed: int | None, nonce: str | None) -> Draws:
        if pack is not None:
            n = nonce or new_nonce()
            return Draws("graded", graded_seeds(pack, lab, n), n)
        if seed is not None:
            return Draws("practice", (int(seed),))
        return Draws("self-check", PUBLIC_SEEDS)

    def verdict(self) -> str:
        if self.mode == "graded":
            return f"graded, {len(self.seeds)} hidden draws"
        if self.mode == "practice":
            return f"practice: seed {self.seeds[0]} chosen by you — not a grade"
        return (
            f"self-check on {len(self.seeds)} public draws — your instructor grades with "
            "hidden ones"
        )


def env_float(name: str, default: float) -> float:
    try:
        v = float(os.environ.get(name, default))
    except ValueError:
        return default
    return v if v > 0 else default


def default_duration() -> float:
    return (
        QUICK_DURATION if os.environ.get("HRI_LAB_QUICK", "") not in ("", "0") else DEFAULT_DURATION
    )


# ------------------------------------------------------------------------------ context
class Context:
    """What a check sees: the submission (through the channel) or the recording path,
    the run length and seeded random streams (one per check name and draw). ``state``
    lets a check leave a diagnosis for a later one (one per draw)."""

    def __init__(
        self,
        info: LabInfo,
        path: Path,
        sub: Submission | None,
        duration: float,
        draws: Draws,
        duration_explicit: bool = False,
    ) -> None:
        self.info = info
        self.path = path
        self.sub = sub
        self.duration = duration  # [s] length of the simulated runs
        self.duration_explicit = duration_explicit  # given by --duration / HRI_LAB_QUICK
        self.draws = draws
        self.round = 0
        self._states: dict[int, dict[str, Any]] = {}
        self.passed: set[str] = set()

    @property
    def seed(self) -> int:
        return self.draws.seeds[self.round]

    @property
    def state(self) -> dict[str, Any]:
        return self._states.setdefault(self.round, {})

    def rng(self, name: str) -> np.random.Generator:
        return np.random.default_rng([self.seed, zlib.crc32(name.encode())])

    def has(self, name: str) -> bool:
        assert self.sub is not None
        return self.sub.has(name)

    def attr(self, name: str) -> Any:
        """A constant of the submission (numbers, strings, lists, dicts; arrays as
        numpy arrays); :class:`Foreign` for anything else."""
        assert self.sub is not None
        return self.sub.value(name)

    def fn(self, name: str) -> Callable[..., Any]:
        """The submission's function ``name`` behind the channel; an exception inside
        it becomes a failed check that says where it happened."""
        sub = self.sub
        assert sub is not None
        if sub.kind(name) != "function":
            raise CheckFailed(f"{name} is not a function", f"define `def {name}(...)`")

        def call(*args: Any, **kwargs: Any) -> Any:
            try:
                return sub.call(name, *args, **kwargs)
            except StudentError as exc:
                if exc.exc_type == "NotImplementedError":
                    raise StudentError(
                        f"{name}() still raises NotImplementedError",
                        f"implement the part marked TODO in {name}()",
                    ) from None
                raise StudentError(
                    exc.detail if exc.detail.startswith(name) else f"{name}(): {exc.detail}",
                    "run your function on small inputs by hand (see the handout's step "
                    "list) and compare with the equation",
                ) from None

        return call
