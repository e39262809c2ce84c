"""Classroom capacity (issue #6): how many seats of ``hri serve --classroom N`` (each a
pair of Panda lanes in its own physics process, with its own 3D scene and panels) hold
1 kHz real time on this machine at once?

    .venv/bin/python benchmarks/bench_classroom.py --sessions 1 2 3 4 --seconds 30
    .venv/bin/python benchmarks/bench_classroom.py --physics-only ...   # no server, no views

Each seat is taken by a headless viser client (tests/viser_client.py) that receives
everything a browser would, without rendering: the students' browsers run on their own
machines. Every seat plays panda_figure8 on a loop. A seat "holds real time" when at most
1 % of its ticks start more than 5 ms late (the demo's criterion, issue #4) and simulated
time keeps >= 0.99 of wall time. Prints one line and one JSON line per count. Timing is
measured here, never asserted in tests.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
from benchmarks.bench_live import cpu_seconds  # noqa: E402


def _classroom(n: int) -> tuple[Any, list[Any], list[Any]]:
    """A classroom server with ``n`` seats, each taken by a headless client."""
    from app.server import start_demo
    from tests.browser.chromium import free_port
    from tests.helpers import wait_for
    from tests.viser_client import ViserClient

    demo = start_demo("127.0.0.1", free_port(), free_port(), "panda", classroom=n)
    url = f"ws://127.0.0.1:{demo.viser_server.get_port()}"
    clients = [ViserClient(url) for _ in range(n)]
    seats = demo.classroom.seats
    wait_for(
        lambda: len(seats) == n and all(s.view is not None for s in seats.values()),
        timeout=120,
        what=f"{n} seats running",
    )
    return demo, clients, [s.session for s in seats.values()]


def run(n: int, seconds: float, physics_only: bool = False) -> dict[str, object]:
    from app.session_process import SessionProcess

    demo, clients = None, []
    if physics_only:
        sessions = [SessionProcess("panda") for _ in range(n)]
    else:
        demo, clients, sessions = _classroom(n)
    try:
        for s in sessions:
            s.wait_ready()
            s.play_scenario("panda_figure8")
        time.sleep(3.0)
        for s in sessions:
            s.reset_stats()
        pids = [s.pid for s in sessions] + ([os.getpid()] if demo is not None else [])
        cpu0 = [cpu_seconds(p) for p in pids if p]
        rx0 = sum(c.bytes for c in clients)
        time.sleep(0.1)  # the reset statistics are published at the next tick
        st0 = [s.stats() for s in sessions]
        updaters = [] if demo is None else [seat.updater for seat in demo.classroom.seats.values()]
        ups0 = [(u.scene_updates, u.panel_updates) for u in updaters]
        w0 = time.perf_counter()
        while time.perf_counter() - w0 < seconds:
            for s in sessions:
                if s.latest()["autoplay"] is None:
                    s.play_scenario("panda_figure8")
            time.sleep(0.5)
        wall = time.perf_counter() - w0
        cpu = sum(cpu_seconds(p) for p in pids if p) - sum(cpu0)
        stats = [s.stats() for s in sessions]
        # simulated over wall time, both by the child's own clock (tick count, heartbeat)
        sim_over_wall = [
            (int(b["ticks"]) - int(a["ticks"])) * 0.001 / (b["heartbeat_s"] - a["heartbeat_s"])
            for a, b in zip(st0, stats, strict=True)
        ]
        scene_hz = [(u.scene_updates - a) / wall for u, (a, _) in zip(updaters, ups0, strict=True)]
        panel_hz = [(u.panel_updates - b) / wall for u, (_, b) in zip(updaters, ups0, strict=True)]
        rx = (sum(c.bytes for c in clients) - rx0) / wall
        parent_cpu = (cpu_seconds(os.getpid()) - cpu0[-1]) / wall if demo is not None else 0.0
    finally:
        for c in clients:
            c.close()
        if demo is not None:
            demo.stop()
        else:
            for s in sessions:
                s.stop()
    late = [float(st["late_fraction"]) for st in stats]
    held = [lf <= 0.01 and r >= 0.99 for lf, r in zip(late, sim_over_wall, strict=True)]
    return {
        "sessions": n,
        "seconds": wall,
        "late_fraction_each": late,
        "sim_over_wall_each": sim_over_wall,
        "max_lateness_ms_each": [float(st["max_lateness_ms"]) for st in stats],
        "all_hold_real_time": all(held),
        # every seat's view refreshed at >= 20 Hz (panels, issue #4) and >= 50 Hz (scene)
        "views_keep_up": bool(updaters) and min(panel_hz) >= 19.0 and min(scene_hz) >= 50.0,
        "cpu_cores_used": cpu / wall,
        "gui_process_cpu_of_one_core": parent_cpu,
        "scene_hz_each": scene_hz,  # target ~60 (server.SCENE_HZ)
        "panel_hz_each": panel_hz,  # target >= 20 (issue #4)
        "bytes_per_s_to_each_client": rx / n if clients else 0.0,
        "mode": "physics only" if physics_only else "classroom (server, views, clients)",
        "cpus": os.cpu_count(),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sessions", type=int, nargs="+", default=[1, 2, 3, 4])
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--physics-only", action="store_true")
    args = ap.parse_args()
    rows = []
    for n in args.sessions:
        res = run(n, args.seconds, args.physics_only)
        rows.append(res)
        late = res["late_fraction_each"]
        assert isinstance(late, list)
        print(
            f"{n} session(s): late ticks (> 5 ms) worst {100 * max(late):.2f} %, "
            f"simulated/wall worst {min(res['sim_over_wall_each']):.4f}, "  # type: ignore[type-var]
            f"CPU {res['cpu_cores_used']:.2f} cores (GUI process "
            f"{100 * res['gui_process_cpu_of_one_core']:.0f} % of one); views refreshed "
            f"{min(res['scene_hz_each'], default=0):.0f} Hz scene, "  # type: ignore[type-var]
            f"{min(res['panel_hz_each'], default=0):.0f} Hz panels (slowest seat) -> "  # type: ignore[type-var]
            f"physics: {'all hold real time' if res['all_hold_real_time'] else 'NOT all real time'}"
            f"; views: {'keep up' if res['views_keep_up'] else 'fall behind'}",
            flush=True,
        )
        print(json.dumps(res), flush=True)


if __name__ == "__main__":
    main()
