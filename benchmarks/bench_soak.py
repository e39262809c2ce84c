"""Soak (issue #6): the demo runs with a scripted handle for a long time; memory must
not grow (<= 10 MiB) and physics must not drift from real time.

    .venv/bin/python benchmarks/bench_soak.py --seconds 3600   # the full hour
    .venv/bin/python benchmarks/bench_soak.py --seconds 60     # what CI runs (test_soak)

Prints the figures and one JSON line.
"""

from __future__ import annotations

import argparse
import json
import socket
import sys
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent


def rss_mib(pid: int | str = "self") -> float:
    """Resident memory [MiB] of process ``pid`` (Linux /proc)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def soak(seconds: float, warmup: float = 10.0, physics: str = "process") -> dict[str, Any]:
    sys.path.insert(0, str(REPO))
    from app.server import start_demo

    demo = start_demo("127.0.0.1", free_port(), free_port(), "panda", physics_mode=physics)
    try:
        s = demo.session
        pids = demo.physics.pids()  # the GUI/API process and (default) the physics process
        s.play_scenario("panda_figure8")
        time.sleep(warmup)  # ring buffers fill, caches settle
        rss0 = [rss_mib(p) for p in pids]
        demo.physics.reset_stats()
        w0 = time.perf_counter()
        end = w0 + seconds
        while time.perf_counter() < end:
            if s.latest()["autoplay"] is None:  # loop the scripted handle
                s.play_scenario("panda_figure8")
            time.sleep(0.2)
        wall = time.perf_counter() - w0
        st = demo.stats()
        sim = st["ticks"] * s.dt  # every tick advances dt of both lanes
        rss1 = [rss_mib(p) for p in pids]
    finally:
        demo.stop()
    return {
        "seconds": wall,
        "physics": physics,
        "rss_start_mib": sum(rss0),
        "rss_end_mib": sum(rss1),
        "rss_growth_mib": sum(rss1) - sum(rss0),
        "rss_growth_mib_per_process": [b - a for a, b in zip(rss0, rss1, strict=True)],
        "sim_over_wall": sim / wall,
        "late_fraction": float(st["late_fraction"]),
        "resyncs": float(st["resyncs"]),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=3600.0)
    ap.add_argument("--warmup", type=float, default=10.0, help="[s] before the first RSS")
    ap.add_argument("--physics", choices=("process", "thread"), default="process")
    args = ap.parse_args()
    res = soak(args.seconds, warmup=args.warmup, physics=args.physics)
    print(
        f"soak {res['seconds']:.0f} s: RSS {res['rss_start_mib']:.1f} → "
        f"{res['rss_end_mib']:.1f} MiB ({res['rss_growth_mib']:+.1f}); simulated/wall "
        f"{res['sim_over_wall']:.4f}; late ticks {100 * res['late_fraction']:.2f} %"
    )
    print(json.dumps(res))


if __name__ == "__main__":
    main()
