"""A headless run: one shipped scenario through the public API, its summary printed.

    python examples/01_headless_run.py [SCENARIO] [--duration SECONDS]

SCENARIO is the name of a file in ``scenarios/`` (default ``paper_time_varying``: the
paper's 1-DOF wrist on a time-varying motion, Figs. 6-7). Both lanes, "fixed" (rest at
the start position) and "intent" (rest at the RBF network's estimate x̂_Hd, eq. 7 and
11-18), are fed the same intention x_Hd(t). Nothing is written to disk; ``hri run`` does
the same and also writes summary.json, the telemetry and the figures.
"""

from __future__ import annotations

import argparse

from hri_core.run import run_scenario
from hri_core.scenario import SCENARIO_DIR, load_scenario


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", nargs="?", default="paper_time_varying")
    ap.add_argument("--duration", type=float, default=None, help="[s] (default: the file's)")
    args = ap.parse_args(argv)

    scenario = load_scenario(SCENARIO_DIR / f"{args.scenario}.toml")
    result = run_scenario(scenario, duration=args.duration)
    print(result.table())

    # the summary is plain data (the summary.json document): read what you need
    summary = result.summary()
    unit = summary["units"]["force"]
    lanes = summary["lanes"]
    for name, m in lanes.items():
        print(f"{name:>14}: peak |f| {m['peak_abs_force']:.4g} {unit}, RMS f {m['rms_force']:.4g}")
    if "fixed" in lanes and "intent" in lanes and lanes["fixed"]["rms_force"] > 0:
        ratio = lanes["intent"]["rms_force"] / lanes["fixed"]["rms_force"]
        print(f"the human's RMS force with intention estimation is {ratio:.1%} of fixed rest")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
