"""The autograder: run a lab's checks on a submission and report each result.

Isolation. The checks run here, in the grader's process; the student's file runs in a
child process of its own (:class:`hri_labs.channel.Submission`), which holds no
check, threshold or verdict. A check reaches the student's functions only through
:meth:`Context.fn`: arguments in, plain numbers and float arrays out, each call bounded
by the check's time limit (an endless loop fails that check; the next one gets a fresh
process). What the submission prints goes to stderr.

Draws. Every randomised check runs once per *draw* of hidden inputs and passes only if
it passes on all of them: with an instructor pack (``--pack``) the draws come from the
pack's secret and a fresh nonce (a *graded* verdict, see :mod:`.pack`); without one from
public seeds (a *self-check*); a seed the student picks (``--seed`` / ``HRI_LAB_SEED``)
gives a single *practice* draw.

Exit codes: 0 every check passed, 1 some failed, 2 bad input (a missing file, a syntax
error, a file that cannot be imported or lacks a required name), always with a one-line
message and never a traceback.

Knobs (environment): ``HRI_LAB_QUICK=1`` shortens the simulated runs to 2 s (default 4
s; ``--duration`` sets it); ``HRI_LAB_TIMEOUT`` [s] is the time a submission may take
per check and draw (default 60; the grader's own simulations do not count);
``HRI_LAB_DEBUG=1`` prints the grader's own tracebacks. None of them reaches the child.
"""

from __future__ import annotations

import os
import sys
import textwrap
import time
import traceback
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from . import LABS, STARTERS_DIR, LabInfo
from .channel import Foreign, Submission
from .errors import BadInput, CheckFailed, CheckTimeout, StudentError
from .pack import PUBLIC_SEEDS, Pack, graded_seeds, new_nonce

DEFAULT_DURATION = 4.0  # [s] length of the grader's simulated runs
QUICK_DURATION = 2.0  # [s] with HRI_LAB_QUICK=1
MIN_DURATION = 1.5
MAX_DURATION = 60.0

__all__ = [
    "BadInput",
    "Check",
    "CheckFailed",
    "CheckResult",
    "CheckTimeout",
    "Context",
    "Draws",
    "Foreign",
    "StudentError",
    "grade",
]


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


# ------------------------------------------------------------------------------ loading
def preflight(info: LabInfo, path: Path) -> None:
    """Checks that need no execution: the file exists, is text, and (for a Python
    submission) compiles. Raises :class:`BadInput`."""
    if not path.exists():
        raise BadInput(f"no such file: {path}")
    if not path.is_file():
        raise BadInput(f"{path} is not a file")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise BadInput(f"{path} is not a UTF-8 text file") from None
    except OSError as exc:
        raise BadInput(f"cannot read {path}: {exc.strerror}") from None
    if info.kind != "python":
        return
    try:
        compile(text, str(path), "exec")
    except SyntaxError as exc:
        where = f", line {exc.lineno}" if exc.lineno else ""
        raise BadInput(f"{path}{where}: syntax error: {exc.msg}") from None
    except ValueError as exc:  # e.g. null bytes
        raise BadInput(f"{path}: cannot be compiled: {exc}") from None


def open_submission(info: LabInfo, path: Path, stderr: Callable[[str], None] | None) -> Submission:
    """Start ``path`` in its own process and check it defines what the lab requires."""
    preflight(info, path)
    sub = Submission(path, (*info.required, *info.optional), stderr)
    sub.start()
    missing = [n for n in info.required if not sub.has(n)]
    if missing:
        sub.close()
        raise BadInput(
            f"{path} defines no {', '.join(missing)} "
            f"(start from {display(STARTERS_DIR / info.starter)})"
        )
    return sub


# ------------------------------------------------------------------------------ running
def _run_once(ctx: Context, check: Check, limit: float) -> tuple[str, str, str]:
    """(status, detail, hint) of one check on the current draw."""
    if ctx.sub is not None:
        ctx.sub.budget = limit
    try:
        return "pass", check.fn(ctx) or "", ""
    except CheckFailed as exc:
        return "fail", exc.detail, exc.hint
    except CheckTimeout:
        return (
            "fail",
            f"did not finish within {limit:.0f} s",
            "an endless loop, or a very slow function? The grader calls your function "
            "thousands of times in its closed-loop runs (the limit counts your code's time "
            "only)",
        )
    except Exception as exc:  # an unexpected failure: report it, keep going
        if os.environ.get("HRI_LAB_DEBUG"):
            traceback.print_exc()
        hint = (
            "return plain numbers / numpy arrays of the documented shape"
            if ctx.info.kind == "python"
            else "keep to the exact header and plain comma-separated numbers of a recording "
            "made by hri serve"
        )
        return "fail", f"the check could not use your input: {type(exc).__name__}: {exc}", hint
    finally:
        if ctx.sub is not None:
            ctx.sub.budget = float("inf")


def run_checks(
    ctx: Context, emit: Callable[[CheckResult], None], limit: float | None = None
) -> list[CheckResult]:
    from .checks import checks_for

    limit = env_float("HRI_LAB_TIMEOUT", 60.0) if limit is None else limit
    results: list[CheckResult] = []
    for check in checks_for(ctx.info.number):
        missing = [n for n in check.needs if n not in ctx.passed]
        t0 = time.perf_counter()
        if missing:
            res = CheckResult(check.name, "skip", hint=f"needs “{missing[0]}” to pass first")
        else:
            rounds = range(len(ctx.draws.seeds)) if check.drawn else range(1)
            first = ""
            res = CheckResult(check.name, "pass")
            for r in rounds:
                ctx.round = r
                status, detail, hint = _run_once(ctx, check, limit)
                if status != "pass":
                    draw = f" (hidden draw {r + 1} of {len(rounds)})" if len(rounds) > 1 else ""
                    res = CheckResult(check.name, "fail", detail + draw, hint)
                    break
                first = first or detail
            ctx.round = 0
            if res.status == "pass":
                res.detail = first
                ctx.passed.add(check.name)
        res.seconds = time.perf_counter() - t0
        results.append(res)
        emit(res)
    return results


# ------------------------------------------------------------------------------ report
def format_result(res: CheckResult, shown: set[str] | None = None) -> str:
    """The lines of one result; a hint already in ``shown`` is not repeated."""
    tag = {"pass": "PASS", "fail": "FAIL", "skip": "SKIP"}.get(res.status, res.status.upper())
    lines = [f"  {tag}  {res.name}"]
    width = 92
    if res.detail:
        lines += textwrap.wrap(
            res.detail, width, initial_indent=" " * 8, subsequent_indent=" " * 8
        ) or [""]
    if res.hint and res.status != "pass":
        if shown is not None and res.status == "fail" and res.hint in shown:
            lines.append(" " * 8 + "hint: the same cause as above")
        else:
            lines += textwrap.wrap(
                "hint: " + res.hint, width, initial_indent=" " * 8, subsequent_indent=" " * 14
            )
            if shown is not None and res.status == "fail":
                shown.add(res.hint)
    return "\n".join(lines)


def display(path: Path) -> str:
    """``path`` relative to the working folder when it is inside it, else absolute."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


@dataclass
class GradeReport:
    code: int  # 0 all pass, 1 some fail, 2 cannot be graded
    results: list[CheckResult] = field(default_factory=list)
    message: str = ""  # the one-line reason when code == 2
    draws: Draws | None = None


def grade_file(
    info: LabInfo,
    path: Path,
    duration: float,
    explicit: bool,
    draws: Draws,
    emit: Callable[[CheckResult], None] = lambda r: None,
    limit: float | None = None,
    stderr: Callable[[str], None] | None = None,
) -> GradeReport:
    """Grade one file (a module, or a lab-5 recording); never raises for bad input."""
    try:
        if info.kind == "recording":
            preflight(info, path)
            sub = None
        else:
            sub = open_submission(info, path, stderr)
    except BadInput as exc:
        return GradeReport(2, message=str(exc), draws=draws)
    try:
        ctx = Context(info, path, sub, duration, draws, explicit)
        results = run_checks(ctx, emit, limit)
    finally:
        if sub is not None:
            sub.close()
    ok = bool(results) and all(r.status == "pass" for r in results)
    return GradeReport(0 if ok else 1, results, draws=draws)


def check_duration(duration: float | None) -> tuple[float, bool]:
    """(duration [s], given explicitly); :class:`BadInput` outside the allowed range."""
    dur = default_duration() if duration is None else float(duration)
    explicit = duration is not None or dur != DEFAULT_DURATION
    if not (MIN_DURATION <= dur <= MAX_DURATION):
        raise BadInput(
            f"--duration must be within {MIN_DURATION:g}..{MAX_DURATION:g} s, got {dur:g}"
        )
    return dur, explicit


def grade(
    lab: int,
    file: str | None,
    duration: float | None = None,
    *,
    pack: Pack | None = None,
    seed: int | None = None,
    nonce: str | None = None,
    out: TextIO | None = None,
) -> int:
    """``hri lab check``: grade ``file`` (None: the pack's reference solution, or for
    lab 5 a generated sample recording) and print the results. Returns the exit code
    (0 pass, 1 fail, 2 bad input)."""
    import tempfile

    stream = out if out is not None else sys.stdout

    def say(text: str) -> None:
        print(text, file=stream, flush=True)

    info = LABS.get(lab)
    if info is None:
        say(f"error: no lab {lab}; the labs are {', '.join(map(str, LABS))} (hri lab list)")
        return 2
    try:
        dur, explicit = check_duration(duration)
    except BadInput as exc:
        say(f"error: {exc}")
        return 2
    if seed is None and os.environ.get("HRI_LAB_SEED", "").strip():
        try:
            seed = int(os.environ["HRI_LAB_SEED"])
        except ValueError:
            say(f"error: HRI_LAB_SEED must be an integer, got {os.environ['HRI_LAB_SEED']!r}")
            return 2
    draws = Draws.for_run(lab, pack, seed, nonce)
    with tempfile.TemporaryDirectory(prefix="hri_lab_") as tmp:
        if file is not None:
            path = Path(file)
            what = display(path)
        elif info.kind == "recording":
            from .recording import write_sample_recording

            path = write_sample_recording(Path(tmp) / "sample_recording.csv")
            what = "a sample recording generated by hri_labs.recording"
        else:
            sol = pack.solution(lab) if pack is not None else None
            if sol is None:
                say(
                    f"error: lab {lab} needs --file YOUR_FILE (the student install holds no "
                    "reference solution; an instructor adds --pack DIR)"
                )
                return 2
            path, what = sol, f"the pack's reference solution ({display(sol)})"
        try:
            preflight(info, path)
        except BadInput as exc:
            say(f"error: {exc}")
            return 2
        say(f"lab {lab}: {info.title} {info.equations} — checking {what}")
        if info.kind == "recording":
            upto = f"{dur:g}" if explicit else "10"
            say(f"  (replays up to {upto} s of the recording; --duration S replays S s)")
        else:
            say(f"  (simulated runs of {dur:g} s; --duration changes it)")
        shown: set[str] = set()
        limit = pack.timeout if pack is not None else None
        report = grade_file(
            info, path, dur, explicit, draws, lambda r: say(format_result(r, shown)), limit
        )
    if report.code == 2:
        say(f"error: {report.message}")
        return 2
    n = len(report.results)
    passed = sum(r.status == "pass" for r in report.results)
    verdict = draws.verdict() if info.kind == "python" else draws.mode  # a CSV has no draws
    tail = f" ({verdict})" + (f" [nonce {draws.nonce}]" if draws.nonce else "")
    if report.code == 0:
        say(f"lab {lab}: all {n} checks passed{tail}")
        return 0
    say(f"lab {lab}: {passed} of {n} checks passed — see the FAIL lines and hints above{tail}")
    return 1
