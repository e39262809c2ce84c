"""Throughput of ``hri study`` (a benchmark, not a test): a 200-run wrist study
(paper_time_varying over a 20 × 10 grid of G_H × C_H, lanes fixed and intent, 9 s each).

Measured, in runs per second of wall time:

- back to back: the same runs one after another in this process (``run_scenario`` and
  ``summary()`` on new plants, and on one :class:`PlantCache`), after a warm-up run;
- the local engine with 1 and 2 workers (``run_study``: pool start, journal, tables);
- the Ray engine with 2 workers, once starting Ray (as ``hri study --engine ray``) and
  once on a Ray already running (as with ``--address``).

Targets (issue #12): 2 workers >= 1.8x 1 worker; 1 worker >= 90 % of back to back; Ray
>= 80 % of local. The machine may be shared: the load average is printed before and after.

    .venv/bin/python benchmarks/bench_study.py [--runs 200] [--no-ray]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from hri_core.plants.cache import PlantCache
from hri_core.run import run_scenario
from hri_core.scenario import Scenario
from hri_core.study.engines import LocalEngine
from hri_core.study.runner import run_study
from hri_core.study.spec import Study

STUDY = """
name = "bench_wrist"
scenario = "paper_time_varying"
lanes = ["fixed", "intent"]
[grid]
"limb.G_H" = {{ lo = 0.5, hi = 30.0, n = {n_g}, scale = "log" }}
"limb.C_H" = {{ lo = 0.02, hi = 1.0, n = 10, scale = "log" }}
"""


def make_study(runs: int, folder: Path) -> Study:
    text = STUDY.format(n_g=max(1, runs // 10))
    return Study.from_text(text, folder)


def back_to_back(study: Study, cached: bool) -> float:
    """Seconds for every run of ``study`` one after another in this process."""
    cache = PlantCache() if cached else None
    first = Scenario.from_dict(study.scenario_data(study.run(0)), study.base_dir)
    run_scenario(first, lanes=list(study.lanes), plants=cache).summary()  # warm-up
    t0 = time.perf_counter()
    for run in study.runs():
        sc = Scenario.from_dict(study.scenario_data(run), study.base_dir)
        run_scenario(sc, lanes=list(study.lanes), plants=cache).summary()
    return time.perf_counter() - t0


def engine_seconds(study: Study, engine: object, root: Path, tag: str) -> float:
    t0 = time.perf_counter()
    run_study(study, root / tag, engine, report=False)  # type: ignore[arg-type]
    return time.perf_counter() - t0


class Results(dict[str, float]):
    """Seconds per configuration, printed as each one is measured."""

    def __init__(self, n: int) -> None:
        super().__init__()
        self.n = n

    def __setitem__(self, key: str, seconds: float) -> None:
        super().__setitem__(key, seconds)
        print(f"  {key:<32} {seconds:7.2f} s  {self.n / seconds:6.2f} runs/s", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--no-ray", action="store_true")
    args = ap.parse_args()
    print(f"load average before: {os.getloadavg()}  cores: {os.cpu_count()}")
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        study = make_study(args.runs, root)
        n = study.n_runs
        print(f"{n} runs of a 9 s wrist scenario, lanes fixed + intent", flush=True)
        res = Results(n)
        res["back to back, new plants"] = back_to_back(study, cached=False)
        res["back to back, cached plants"] = back_to_back(study, cached=True)
        res["local, 1 worker"] = engine_seconds(study, LocalEngine(1), root, "l1")
        res["local, 2 workers"] = engine_seconds(study, LocalEngine(2), root, "l2")
        if not args.no_ray:
            from hri_core.study.ray_engine import RayEngine, import_ray

            res["ray, 2 workers (starts Ray)"] = engine_seconds(
                study, RayEngine(2), root, "r_start"
            )
            ray = import_ray()
            running = RayEngine(2)
            running.connect(ray)  # a Ray that is up before the study starts
            try:
                res["ray, 2 workers (Ray running)"] = engine_seconds(study, running, root, "r_up")
            finally:
                ray.shutdown()

    def rate(k: str) -> float:
        return n / res[k]

    b2b = rate("back to back, cached plants")
    print("\nratios (target)")
    print(
        f"  plant cache: cached / new plants back to back  "
        f"{b2b / rate('back to back, new plants'):.3f}"
    )
    print(
        f"  2 workers / 1 worker                           "
        f"{rate('local, 2 workers') / rate('local, 1 worker'):.3f}  (>= 1.8)"
    )
    print(
        f"  1 worker / back to back                        "
        f"{rate('local, 1 worker') / b2b:.3f}  (>= 0.90)"
    )
    if not args.no_ray:
        local2 = rate("local, 2 workers")
        print(
            f"  ray (starts Ray) / local, 2 workers            "
            f"{rate('ray, 2 workers (starts Ray)') / local2:.3f}  (>= 0.80)"
        )
        print(
            f"  ray (Ray running) / local, 2 workers           "
            f"{rate('ray, 2 workers (Ray running)') / local2:.3f}  (>= 0.80)"
        )
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
