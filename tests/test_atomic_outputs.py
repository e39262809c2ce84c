"""Run outputs are published atomically (RunResult.write, hri_core.atomic): a write that
fails or is killed half-way leaves the previous file, or none, under the final name."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from hri_core.run import run_scenario
from hri_core.scenario import load_scenario

from .helpers import REPO, SCENARIOS

PNG_END = b"IEND\xaeB`\x82"


def _complete(out: Path, rows: int) -> None:
    """Every file under its final name in ``out`` is whole."""
    summary = out / "summary.json"
    if summary.exists():
        json.loads(summary.read_text())  # raises on a truncated document
    tel = out / "telemetry.csv"
    if tel.exists():
        with tel.open(newline="") as fh:
            lines = list(csv.reader(fh))
        assert len(lines) == rows + 1, f"telemetry.csv has {len(lines) - 1} rows of {rows}"
        assert len({len(r) for r in lines}) == 1, "a row of telemetry.csv is cut short"
    for png in out.glob("*.png"):
        assert png.read_bytes().endswith(PNG_END), f"{png.name} is truncated"


def test_a_failing_telemetry_write_leaves_the_old_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    sc = load_scenario(SCENARIOS / "paper_time_varying.toml")
    run_scenario(sc, duration=0.5).write(tmp_path)
    old = (tmp_path / "telemetry.csv").read_bytes()
    real_writer = csv.writer

    class Failing:
        def __init__(self, fh: Any) -> None:
            self.w, self.n = real_writer(fh), 0

        def writerow(self, row: Any) -> None:
            self.n += 1
            if self.n > 100:
                raise OSError(28, "No space left on device")
            self.w.writerow(row)

    monkeypatch.setattr(csv, "writer", Failing)
    with pytest.raises(OSError, match="No space"):
        run_scenario(sc, duration=1.0).write(tmp_path)
    assert (tmp_path / "telemetry.csv").read_bytes() == old
    assert not list(tmp_path.glob(".*.partial")), "the temporary file is removed"
    _complete(tmp_path, 500)


CHILD = """
import sys, time
from pathlib import Path
from hri_core.run import run_scenario
from hri_core.scenario import load_scenario
res = run_scenario(load_scenario(Path(sys.argv[1])), duration=float(sys.argv[3]))
out = Path(sys.argv[2])
while True:
    print("start", flush=True)
    t0 = time.perf_counter()
    res.write(out)
    print("done", time.perf_counter() - t0, flush=True)
"""


def test_killed_writer_leaves_whole_files_or_none(tmp_path: Path) -> None:
    """SIGKILL a process while it writes summary.json, telemetry.csv and the figures, at
    several points of the write: every file under its final name is whole."""
    out = tmp_path / "run"
    duration, rows = 6.0, 6000
    env = dict(os.environ, PYTHONPATH=str(REPO), MPLBACKEND="Agg")
    scenario = str(SCENARIOS / "paper_time_varying.toml")
    interrupted = 0
    write_s = None
    for fraction in (None, 0.15, 0.45, 0.8):
        proc = subprocess.Popen(
            [sys.executable, "-c", CHILD, scenario, str(out), str(duration)],
            stdout=subprocess.PIPE,
            text=True,
            env=env,
        )
        assert proc.stdout is not None
        try:
            assert proc.stdout.readline().strip() == "start"
            if fraction is None:  # first: a whole write, to learn how long one takes
                write_s = float(proc.stdout.readline().split()[1])
            else:
                assert write_s is not None
                time.sleep(fraction * write_s)
        finally:
            proc.send_signal(signal.SIGKILL)
            proc.wait(10)
        left = list(out.glob(".*.partial"))
        interrupted += bool(left)
        _complete(out, rows)
    assert interrupted >= 1, "no kill landed during a write"
    assert (out / "telemetry.csv").exists() and (out / "summary.json").exists()


def test_published_files_get_the_mode_open_would_give(tmp_path: Path) -> None:
    """Not mkstemp's 0o600: a study's tables in a shared folder stay readable by the
    group, as a file written with open() is (0o666 less the umask)."""
    from hri_core.atomic import atomic_open, atomic_path, atomic_write_text

    mask = os.umask(0o022)
    os.umask(mask)
    expect = 0o666 & ~mask
    atomic_write_text(tmp_path / "a.json", "{}")
    with atomic_open(tmp_path / "b.bin", "wb") as fh:
        fh.write(b"x")
    with atomic_path(tmp_path / "c.parquet") as p:
        p.write_bytes(b"y")
        p.chmod(0o600)  # a writer that leaves a private mode behind
    for name in ("a.json", "b.bin", "c.parquet"):
        mode = (tmp_path / name).stat().st_mode & 0o777
        assert mode == expect, f"{name}: {oct(mode)} != {oct(expect)}"
