"""Batch grading time (issue #16, a benchmark, not a test): the instructor pack grades a
folder of 10 lab-2 submissions (7 correct, 1 wrong, 1 that does not parse, 1 endless
loop) with the pack's default time limit per check (60 s) and 2 submissions at a time,
as ``hri lab batch 2 SUBS --pack PACK --out OUT`` does. Target: under 2 minutes.

    .venv/bin/python benchmarks/bench_lab_batch.py [--repeat 1] [--jobs 2]

Prints the wall time of each repeat, the median, and the load average before and after.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from hri_labs.batch import run_batch  # noqa: E402
from hri_labs.pack import init_pack, load_pack  # noqa: E402
from tests.lab_submissions import write_batch_of_ten  # noqa: E402


def once(jobs: int) -> tuple[float, list[dict]]:
    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        write_batch_of_ten(root / "subs")
        pack = load_pack(init_pack(root / "pack").root)  # default: 60 s per check
        t0 = time.perf_counter()
        rows = run_batch(2, root / "subs", pack, root / "out", say=lambda *a: None, jobs=jobs)
        return time.perf_counter() - t0, rows


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    print(f"load average before: {os.getloadavg()}  cores: {os.cpu_count()}")
    times = []
    for k in range(args.repeat):
        wall, rows = once(args.jobs)
        times.append(wall)
        scores = {r["submission"]: f"{r['score']:.0f}/{r['max_score']:.0f}" for r in rows}
        print(f"run {k + 1}: {wall:.1f} s  {scores}")
    print(f"median {statistics.median(times):.1f} s for 10 submissions (target < 120 s)")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
