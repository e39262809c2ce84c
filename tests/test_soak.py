"""A 60 s soak of the demo process with a scripted handle (the hour-long run is
benchmarks/bench_soak.py): memory does not grow and physics keeps up with real time.

The demo runs in a process of its own, as ``hri serve`` does: the test runner's own
memory (every earlier test's imports, threads and garbage) is not the demo's."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from .helpers import REPO

pytestmark = pytest.mark.slow


def test_soak_60_s() -> None:
    out = subprocess.run(
        [sys.executable, str(REPO / "benchmarks" / "bench_soak.py"), "--seconds", "60"],
        capture_output=True,
        text=True,
        timeout=240,
        cwd=REPO,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    res = json.loads(out.stdout.strip().splitlines()[-1])
    print("soak:", res)
    assert res["rss_growth_mib"] <= 10.0
    assert 0.98 <= res["sim_over_wall"] <= 1.02  # no drift from real time
