"""Run a study into a folder, resuming whatever an earlier session left unfinished.

``DIR`` holds:

- ``study.toml``: the study file as given; ``manifest.json``: what the folder holds
  (the study's fingerprint: a folder never mixes two studies);
- ``journal.jsonl``: the rows of every finished run (:mod:`hri_core.study.results`);
- ``results.parquet``, ``results.csv``: one row per (run, lane), rebuilt from the journal
  every :data:`CONSOLIDATE_S` seconds while the study runs, and at its end;
- ``report.html`` (:mod:`hri_core.study.report`) and ``scenarios/<run>.toml`` for the
  worst runs; ``telemetry/<run>.parquet`` per run when asked for.

Running the same command again skips the finished runs and does the others, among them
any run a killed worker or a killed study left half done.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..atomic import atomic_write_bytes, atomic_write_text, sweep_temporaries
from ..errors import ConfigError
from .engines import Engine
from .results import Journal, build_table, write_tables
from .spec import Study, run_id
from .worker import RunOutcome, RunTask

CONSOLIDATE_S = 15.0  # [s] at least; at most 5 % of the time goes into rebuilding tables
# (runs finished, runs in the study, runs done in this session, seconds since it began)
StudyProgress = Callable[[int, int, int, float], None]


@dataclass(frozen=True)
class StudyRun:
    """What one session of a study did."""

    out: Path
    runs: int  # runs in the study
    skipped: int  # finished in earlier sessions
    done: int  # finished in this session
    errors: int  # runs with an error row (any session)
    wall_s: float  # this session, engine start to the last result
    rows: int
    report: Path | None


def _prepare(study: Study, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    sweep_temporaries(out)
    manifest = out / "manifest.json"
    fp = study.fingerprint()
    if manifest.exists():
        try:
            old = json.loads(manifest.read_text(encoding="utf-8"))
        except ValueError:
            old = {}
        if old.get("fingerprint") != fp:
            raise ConfigError(
                f"holds the results of another study ({old.get('study', '?')}, or this one "
                "before it changed); give another folder",
                key=f"--out {out}",
            )
        return
    atomic_write_text(out / "study.toml", study.text)
    doc = {
        "study": study.name,
        "fingerprint": fp,
        "runs": study.n_runs,
        "lanes": list(study.lanes),
        "reference_lane": study.reference_lane,
        "grid": {k: len(v) for k, v in study.grid.items()},
        "subjects": study.n_subjects if study.population else 0,
    }
    atomic_write_text(manifest, json.dumps(doc, indent=2) + "\n")


def table_rows(study: Study, finished: dict[int, list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """Every row of the finished runs in table order: by run, lanes in the study's order."""
    return [row for i in sorted(finished) for row in finished[i]]


def _rows(study: Study, outcome: RunOutcome) -> list[dict[str, Any]]:
    run = study.run(outcome.index)
    head: dict[str, Any] = {"run_id": run.run_id, "run": run.index}
    if study.grid:
        head["grid_point"] = run.grid_point
    if study.population is not None:
        head["subject"] = run.subject
        head["behaviour"] = run.behaviour
    rows = []
    for r in outcome.rows:
        row = {**head, "lane": r["lane"], **run.params}
        row.update({k: v for k, v in r.items() if k not in ("lane", "error")})
        if "error" in r:
            row["error"] = r["error"]
        rows.append(row)
    return rows


def run_study(
    study: Study,
    out: str | Path,
    engine: Engine,
    telemetry: bool = False,
    progress: StudyProgress | None = None,
    report: bool = True,
) -> StudyRun:
    """Run (or resume) ``study`` into ``out`` on ``engine``; then write the tables and,
    unless ``report`` is False, the report."""
    out = Path(out)
    _prepare(study, out)
    journal = Journal(out)
    finished = journal.finished()
    skipped = len(finished)
    tel_dir = out / "telemetry"

    def tasks() -> Iterator[RunTask]:
        for i in range(study.n_runs):
            if i in finished:
                continue
            run = study.run(i)
            yield RunTask(
                index=i,
                run_id=run_id(i),
                scenario=study.scenario_data(run),
                base_dir=str(study.base_dir),
                lanes=study.lanes,
                reference_lane=study.reference_lane,
                telemetry=telemetry,
            )

    t0 = time.monotonic()
    last_tables = [t0]
    build_s = [0.0]  # how long the last rebuild of the tables took
    done = [0]

    def on_result(outcome: RunOutcome) -> None:
        rows = _rows(study, outcome)
        if outcome.telemetry is not None:
            atomic_write_bytes(tel_dir / f"{run_id(outcome.index)}.parquet", outcome.telemetry)
        journal.append(outcome.index, rows)
        finished[outcome.index] = rows
        done[0] += 1
        now = time.monotonic()
        if progress is not None:
            progress(len(finished), study.n_runs, done[0], now - t0)
        if now - last_tables[0] >= max(CONSOLIDATE_S, 20.0 * build_s[0]):
            write_tables(build_table(table_rows(study, finished)), out)
            last_tables[0] = time.monotonic()
            build_s[0] = last_tables[0] - now

    if progress is not None:
        progress(len(finished), study.n_runs, 0, 0.0)
    try:
        if len(finished) < study.n_runs:
            engine.run(tasks(), on_result)
    finally:
        journal.close()
    wall = time.monotonic() - t0
    rows = table_rows(study, finished)
    table = build_table(rows)
    write_tables(table, out)
    errors = sum(1 for r in finished.values() if any(x.get("status") != "ok" for x in r))
    rep = None
    if report:
        from .report import write_report

        rep = write_report(study, table, out)
    return StudyRun(out, study.n_runs, skipped, done[0], errors, wall, len(rows), rep)
