"""Classroom capacity (issue #6): how many independent live sessions (each a pair of
Panda lanes in its own physics process, as ``hri serve`` runs one) hold 1 kHz real time
on this machine at once?

    .venv/bin/python benchmarks/bench_classroom.py --sessions 1 2 3 4 --seconds 30

Each session plays panda_figure8 on a loop (the scripted handle); no browser. A session
"holds real time" when at most 1 % of its ticks start more than 5 ms late (the demo's
criterion, issue #4) and its real-time factor stays >= 0.99. Prints a table and one JSON
line per count. Timing is measured here, never asserted in tests.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
from benchmarks.bench_live import cpu_seconds  # noqa: E402


def run(n: int, seconds: float) -> dict[str, object]:
    from app.session_process import SessionProcess

    sessions = [SessionProcess("panda") for _ in range(n)]
    try:
        for s in sessions:
            s.wait_ready()
            s.play_scenario("panda_figure8")
        time.sleep(3.0)
        for s in sessions:
            s.reset_stats()
        pids = [s.pid for s in sessions]
        cpu0 = [cpu_seconds(p) for p in pids if p]
        w0 = time.perf_counter()
        while time.perf_counter() - w0 < seconds:
            for s in sessions:
                if s.latest()["autoplay"] is None:
                    s.play_scenario("panda_figure8")
            time.sleep(0.5)
        wall = time.perf_counter() - w0
        cpu = sum(cpu_seconds(p) for p in pids if p) - sum(cpu0)
        stats = [s.stats() for s in sessions]
    finally:
        for s in sessions:
            s.stop()
    late = [float(st["late_fraction"]) for st in stats]
    sim_over_wall = [int(st["ticks"]) * 0.001 / wall for st in stats]
    held = [lf <= 0.01 and r >= 0.99 for lf, r in zip(late, sim_over_wall, strict=True)]
    return {
        "sessions": n,
        "seconds": wall,
        "late_fraction_each": late,
        "sim_over_wall_each": sim_over_wall,
        "max_lateness_ms_each": [float(st["max_lateness_ms"]) for st in stats],
        "all_hold_real_time": all(held),
        "cpu_cores_used": cpu / wall,
        "cpus": os.cpu_count(),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sessions", type=int, nargs="+", default=[1, 2, 3, 4])
    ap.add_argument("--seconds", type=float, default=30.0)
    args = ap.parse_args()
    rows = []
    for n in args.sessions:
        res = run(n, args.seconds)
        rows.append(res)
        late = res["late_fraction_each"]
        assert isinstance(late, list)
        print(
            f"{n} session(s): late ticks (> 5 ms) worst {100 * max(late):.2f} %, "
            f"simulated/wall worst {min(res['sim_over_wall_each']):.4f}, "  # type: ignore[type-var]
            f"CPU {res['cpu_cores_used']:.2f} cores -> "
            f"{'all hold real time' if res['all_hold_real_time'] else 'NOT all real time'}",
            flush=True,
        )
        print(json.dumps(res), flush=True)


if __name__ == "__main__":
    main()
