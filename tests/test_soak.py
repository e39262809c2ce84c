"""A 60 s soak of the demo process with a scripted handle (the hour-long run is
benchmarks/bench_soak.py): memory does not grow and physics keeps up with real time."""

from __future__ import annotations

from .helpers import load_benchmark


def test_soak_60_s() -> None:
    res = load_benchmark("bench_soak").soak(60.0, warmup=5.0)
    print("soak:", res)
    assert res["rss_growth_mib"] <= 10.0
    assert 0.98 <= res["sim_over_wall"] <= 1.02  # no drift from real time
