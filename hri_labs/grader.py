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
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

from . import LABS, STARTERS_DIR, LabInfo
from .channel import Foreign, Submission
from .checks import checks_for
from .context import (
    DEFAULT_DURATION,
    Check,
    CheckResult,
    Context,
    Draws,
    default_duration,
    env_float,
)
from .errors import BadInput, CheckFailed, CheckTimeout, StudentError
from .pack import Pack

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
