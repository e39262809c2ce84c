"""``hri lab batch N SUBMISSIONS --pack PACK --out OUT``: grade a folder of submissions.

Every file in SUBMISSIONS (``*.py`` for labs 1-4, ``*.csv`` for lab 5; or one sub-folder
per student holding such a file) is graded in its own process with the pack's hidden
draws, one after the other in this process, so the simulator is compiled once. A file
that cannot be graded scores 0 with its one-line reason; an endless loop costs the
pack's time limit of the check it hangs in. Written to OUT:

- ``scores.csv``: one row per submission (submission, score, max_score, passed checks,
  status, message) and one column per check (1 pass, 0 fail or skip);
- ``results.json``: ``{"lab", "nonce", "mode", "submissions": [...]}``, each submission
  in the shape Gradescope's autograder expects of a ``results.json`` (``score``,
  ``max_score``, ``tests`` with ``name``, ``score``, ``max_score``, ``status``,
  ``output``);
- ``results/<submission>.json``: that per-submission object alone, ready to upload.

``jobs`` submissions are graded at a time (threads of this process; each submission
still runs in a process of its own): while one child computes, the grader works on
another's checks.
"""

from __future__ import annotations

import csv
import io
import json
import re
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from . import LABS, LabInfo
from .errors import BadInput
from .grader import CheckResult, Draws, GradeReport, check_duration, grade_file
from .pack import Pack


def find_submissions(info: LabInfo, folder: Path) -> list[tuple[str, Path]]:
    """(name, file) for every submission in ``folder``, sorted by name."""
    if not folder.is_dir():
        raise BadInput(f"{folder} is not a folder of submissions")
    ext = ".csv" if info.kind == "recording" else ".py"
    out: list[tuple[str, Path]] = []
    for entry in sorted(folder.iterdir()):
        if entry.is_file() and entry.suffix == ext:
            out.append((entry.stem, entry))
        elif entry.is_dir() and not entry.name.startswith((".", "__")):
            files = sorted(entry.glob(f"*{ext}"))
            if files:
                named = [f for f in files if info.starter.split(".")[0] in f.stem]
                out.append((entry.name, (named or files)[0]))
    if not out:
        raise BadInput(f"{folder} holds no {ext} submissions for lab {info.number}")
    return out


def _gradescope(name: str, report: GradeReport, check_names: list[str]) -> dict[str, Any]:
    by_name = {r.name: r for r in report.results}
    tests: list[dict[str, Any]] = []
    for cn in check_names:
        r = by_name.get(cn, CheckResult(cn, "fail", report.message or "not run"))
        text = r.detail + (f"\nhint: {r.hint}" if r.hint and r.status != "pass" else "")
        tests.append(
            {
                "name": cn,
                "score": 1.0 if r.status == "pass" else 0.0,
                "max_score": 1.0,
                "status": "passed" if r.status == "pass" else "failed",
                "output": text.strip(),
            }
        )
    return {
        "submission": name,
        "score": float(sum(float(t["score"]) for t in tests)),
        "max_score": float(len(tests)),
        "output": report.message if report.code == 2 else "",
        "tests": tests,
    }


def _safe(name: str) -> str:
    return re.sub(r"[^\w.-]+", "_", name) or "submission"


def run_batch(
    lab: int,
    folder: Path,
    pack: Pack,
    out: Path,
    duration: float | None = None,
    nonce: str | None = None,
    say: Any = print,
    jobs: int = 2,
) -> list[dict[str, Any]]:
    """Grade every submission in ``folder``; write the score table to ``out``."""
    from hri_core.atomic import atomic_write_text

    from .checks import checks_for

    info = LABS.get(lab)
    if info is None:
        raise BadInput(f"no lab {lab}; the labs are {', '.join(map(str, LABS))}")
    dur, explicit = check_duration(duration)
    subs = find_submissions(info, folder)
    draws = Draws.for_run(lab, pack, None, nonce)
    names = [c.name for c in checks_for(lab)]
    say(f"lab {lab}: grading {len(subs)} submissions in {folder} ({draws.verdict()})")

    def one(item: tuple[str, Path]) -> dict[str, Any]:
        name, path = item
        report = grade_file(info, path, dur, explicit, draws, limit=pack.timeout,
                            stderr=lambda _s: None)  # fmt: skip
        gs = _gradescope(name, report, names)
        status = "ungradable" if report.code == 2 else "graded"
        say(f"  {name:<24} {gs['score']:g}/{gs['max_score']:g}  {status} {report.message}".rstrip())
        return gs

    # while one submission's process computes, the grader works on another's checks;
    # lab 5 writes figures with matplotlib, which wants one thread
    n_jobs = 1 if info.kind == "recording" else max(1, min(jobs, len(subs)))
    with ThreadPoolExecutor(max_workers=n_jobs) as pool:
        rows = list(pool.map(one, subs))
    out.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["submission", "score", "max_score", "status", "message", *names])
    for gs in rows:
        status = "ungradable" if gs["output"] else "graded"
        w.writerow(
            [gs["submission"], f"{gs['score']:g}", f"{gs['max_score']:g}", status, gs["output"]]
            + [f"{t['score']:g}" for t in gs["tests"]]
        )
    atomic_write_text(out / "scores.csv", buf.getvalue())
    summary = {"lab": lab, "mode": draws.mode, "nonce": draws.nonce, "submissions": rows}
    atomic_write_text(out / "results.json", json.dumps(summary, indent=1, ensure_ascii=False))
    (out / "results").mkdir(exist_ok=True)
    for gs in rows:
        atomic_write_text(
            out / "results" / f"{_safe(gs['submission'])}.json",
            json.dumps(gs, indent=1, ensure_ascii=False),
        )
    say(f"wrote {out / 'scores.csv'} and {out / 'results.json'} (nonce {draws.nonce})")
    return rows
