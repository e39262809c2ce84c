"""Stiff humans with a delayed reflex, on the Panda (issue #11; docs/robust_intent.md, 3,
"The force guard", 4, "The velocity loop's gain", and 5, the corner): one run of a
scenario per human, every other value as the scenario ships it (panda_reach: an ideal
sensor), and whether each lane runs stably against the fixed lane
(hri_core.metrics.stability: torque variation at most 3x the fixed lane's, no safety flag
but the workspace clamp).

    .venv/bin/python benchmarks/reflex_grid.py                     # 72 humans, ~1 min
    .venv/bin/python benchmarks/reflex_grid.py --corner            # the corner's 16 cells
    .venv/bin/python benchmarks/reflex_grid.py --damped            # 360 very damped ones
    .venv/bin/python benchmarks/reflex_grid.py --set assist.quiet_gain_ratio=1.0
"""

from __future__ import annotations

import argparse
import itertools
from multiprocessing import get_context
from typing import Any

from hri_core.metrics import stability
from hri_core.run import run_scenario
from hri_core.scenario import load_scenario

# the default grid: stiff humans at and just above the Panda population's least damping
# (C_H/G_H 0.02-0.2 s), with the population's reflex delays (0-0.12 s) and shares (0.1-0.4)
GRID = {
    "G_H": (600.0, 1000.0, 1500.0),  # [N/m]
    "ratio": (0.02, 0.03),  # [s] C_H/G_H
    "delay": (0.0, 0.02, 0.05, 0.08),  # [s]
    "share": (0.1, 0.2, 0.4),  # [-] limb.delayed_fraction
}
# the corner of the population's box (docs/robust_intent.md, 5): the longest delay
CORNER = {
    "G_H": (30.0, 150.0, 400.0, 1500.0),
    "ratio": (0.02, 0.05),
    "delay": (0.12,),
    "share": (0.2, 0.4),
}
# the very damped side of the box (docs/robust_intent.md, 3, "The force guard"): stiff
# humans at and near the population's most damping, every hand mass, delay and share
DAMPED = {
    "G_H": (1000.0, 1500.0),
    "ratio": (0.1, 0.14, 0.2),
    "delay": (0.0, 0.02, 0.05, 0.09, 0.12),
    "share": (0.1, 0.25, 0.4),
    "M_H": (0.0, 0.1, 0.5, 1.5),  # [kg]
}


def human(
    args: tuple[str, list[str], tuple[str, ...], float, float, float, float, float | None],
) -> dict[str, Any]:
    """One human: the lanes' stability verdicts and peak-force ratios to the fixed lane
    (the hand mass M_H [kg]: the scenario's when None)."""
    scenario, extra, lanes, G, ratio, delay, share, mass = args
    vec = "[" + ", ".join([repr(G)] * 3) + "]"
    cvec = "[" + ", ".join([repr(G * ratio)] * 3) + "]"
    hand = [] if mass is None else ["limb.M_H=[" + ", ".join([repr(mass)] * 3) + "]"]
    sets = [
        *hand,
        "metrics.compare_model_based=false",
        f"limb.G_H={vec}",
        f"limb.C_H={cvec}",
        f"limb.delay={delay}",
        f"limb.delayed_fraction={share}",
        *extra,
    ]
    out = run_scenario(load_scenario(scenario, sets), lanes=["fixed", *lanes]).summary()["lanes"]
    row: dict[str, Any] = {"G_H": G, "ratio": ratio, "delay": delay, "share": share, "M_H": mass}
    for lane in lanes:
        st = stability(out[lane], out["fixed"])
        row[lane] = {
            "stable": st["stable"],
            "tv_ratio": st["tv_ratio_to_fixed"],
            "peak_ratio": out[lane]["peak_abs_force"] / out["fixed"]["peak_abs_force"],
            "hold_speed": out[lane]["hold_speed_rms"],
        }
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="panda_reach")
    ap.add_argument("--lanes", default="intent_robust", help="comma-separated, beside fixed")
    grid = ap.add_mutually_exclusive_group()
    grid.add_argument("--corner", action="store_true", help="the corner's 16 cells instead")
    grid.add_argument("--damped", action="store_true", help="the 360 very damped humans")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    lanes = tuple(n for n in a.lanes.split(",") if n)
    axes = CORNER if a.corner else DAMPED if a.damped else GRID
    humans = [(*c, None)[:5] for c in itertools.product(*axes.values())]
    jobs = [(a.scenario, a.set, lanes, *cell) for cell in humans]
    with get_context("spawn").Pool(a.workers) as pool:
        rows = pool.map(human, jobs)
    print(f"{'G_H':>7} {'C_H/G_H':>8} {'delay':>6} {'share':>6} {'M_H':>5}  " + "  ".join(lanes))
    for r in rows:
        cells = [
            f"{'ok ' if r[n]['stable'] else 'NO '}{r[n]['tv_ratio']:6.2f} {r[n]['peak_ratio']:.3f}"
            for n in lanes
        ]
        mass = "-" if r["M_H"] is None else f"{r['M_H']:.1f}"
        print(
            f"{r['G_H']:7.0f} {r['ratio']:8.3f} {r['delay']:6.2f} {r['share']:6.2f} {mass:>5}  "
            + "  ".join(cells)
        )
    for n in lanes:
        print(
            f"{n}: stable in {sum(r[n]['stable'] for r in rows)} of {len(rows)}"
            " (columns: torque variation / fixed, peak ratio)"
        )


if __name__ == "__main__":
    main()
