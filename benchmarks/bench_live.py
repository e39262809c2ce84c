"""Live-demo benchmark (issue #4): does physics hold 1 kHz for both Panda lanes with a
browser connected, how much CPU does the process use, and how long from command to a
ready URL?

    .venv/bin/python benchmarks/bench_live.py --seconds 300      # the full figure
    .venv/bin/python benchmarks/bench_live.py --seconds 20       # a quick look

Prints a table and one JSON line. Timing is measured here, never asserted in tests.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
from tests.browser.chromium import CHROMIUM, CHROMIUM_ARGS, free_port  # noqa: E402


def cpu_seconds(pid: int) -> float:
    """User + system CPU time [s] of process ``pid`` so far (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def time_to_ready(timeout: float = 60.0) -> float:
    """Wall time from `hri serve` to an answering /api/health, in a child process."""
    port, api = free_port(), free_port()
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        [str(REPO / ".venv" / "bin" / "hri"), "serve", "--port", str(port), "--api-port", str(api)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        while time.perf_counter() - t0 < timeout:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{api}/api/health", timeout=1):
                    return time.perf_counter() - t0
            except OSError:
                time.sleep(0.02)
        return float("nan")
    finally:
        proc.terminate()
        proc.wait(10)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=300.0)
    ap.add_argument("--no-browser", action="store_true")
    ap.add_argument(
        "--physics", choices=("process", "thread"), default="process", help="hri serve --physics"
    )
    args = ap.parse_args()
    sys.path.insert(0, str(REPO))
    from app.server import start_demo

    ready_cold = time_to_ready()
    ready_warm = time_to_ready()
    demo = start_demo("127.0.0.1", free_port(), free_port(), "panda", physics_mode=args.physics)
    browser = None
    pw = None
    try:
        if not args.no_browser:
            from playwright.sync_api import sync_playwright

            pw = sync_playwright().start()
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            page = browser.new_context(viewport={"width": 1600, "height": 900}).new_page()
            page.goto(demo.urls["3d"])
        time.sleep(10.0)  # let the client connect and load the scene
        demo.session.play_scenario("panda_figure8")  # sustained motion for the measurement
        demo.physics.reset_stats()
        pids = demo.physics.pids()
        cpu0 = [cpu_seconds(p) for p in pids]
        w0 = time.perf_counter()
        end = w0 + args.seconds
        while time.perf_counter() < end:
            if demo.session.latest()["autoplay"] is None:
                demo.session.play_scenario("panda_figure8")
            time.sleep(0.5)
        wall = time.perf_counter() - w0
        cpu_each = [cpu_seconds(p) - c for p, c in zip(pids, cpu0, strict=True)]
        cpu = sum(cpu_each)
        st = demo.stats()
    finally:
        if browser is not None:
            browser.close()
        if pw is not None:
            pw.stop()
        demo.stop()
    res = {
        "seconds": wall,
        "browser_connected": not args.no_browser,
        "ticks": st["ticks"],
        "late_fraction_gt_5ms": st["late_fraction"],
        "resyncs": st["resyncs"],
        "max_lateness_ms": st["max_lateness_ms"],
        "tick_time_us_median": st["tick_time_us_median"],
        "cpu_fraction_of_one_core": cpu / wall,
        "cpu_fraction_per_process": [c / wall for c in cpu_each],
        "physics": args.physics,
        "time_to_ready_s_first": ready_cold,
        "time_to_ready_s_second": ready_warm,
        "cpus": os.cpu_count(),
    }
    print(
        f"physics: {st['ticks']} ticks in {wall:.0f} s, "
        f"{100 * st['late_fraction']:.3f} % more than 5 ms late, max lateness "
        f"{st['max_lateness_ms']:.1f} ms, {st['resyncs']} resyncs; tick median "
        f"{st['tick_time_us_median']:.0f} µs"
    )
    each = " + ".join(f"{100 * c / wall:.1f}" for c in cpu_each)
    print(
        f"CPU of the demo's processes (GUI/API + physics): {each} = {100 * cpu / wall:.1f} % "
        f"of one core (browser connected: {not args.no_browser}; the browser not counted)"
    )
    print(f"command to URL-ready: {ready_cold:.2f} s (then {ready_warm:.2f} s)")
    print(json.dumps(res))


if __name__ == "__main__":
    main()
