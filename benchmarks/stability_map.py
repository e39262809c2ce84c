"""Stability map of both intention policies over human stiffness × damping (issue #11):
for each (G_H, C_H) cell, whether the lane ran stably (hri_core.metrics.stability) and its
peak-force ratio to the fixed lane. Writes docs/figures/stability_map.png.

    .venv/bin/python benchmarks/stability_map.py            # wrist and Panda, 8 x 8 cells
    .venv/bin/python benchmarks/stability_map.py --cells 5  # a quicker look
"""

from __future__ import annotations

import argparse
import json
import os
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from hri_core.atomic import atomic_path, atomic_write_text
from hri_core.metrics import stability
from hri_core.run import run_scenario
from hri_core.scenario import load_scenario

ROBOTS = {  # scenario, nominal G_H, axes
    "wrist": ("paper_time_varying", 3.0, 1),
    "panda": ("panda_reach", 150.0, 3),
}
LANES = ("intent", "intent_robust")


def cell(args: tuple[str, float, float]) -> dict[str, Any]:
    robot, G, C = args
    name, _, n = ROBOTS[robot]
    vec = lambda v: "[" + ", ".join([repr(float(v))] * n) + "]"  # noqa: E731
    sc = load_scenario(name, [f"limb.G_H={vec(G)}", f"limb.C_H={vec(C)}"])
    lanes = run_scenario(sc, lanes=["fixed", *LANES]).summary()["lanes"]
    fixed = lanes["fixed"]
    out: dict[str, Any] = {"robot": robot, "G_H": G, "C_H": C}
    for lane in LANES:
        m = lanes[lane]
        out[lane] = {
            "stable": stability(m, fixed)["stable"],
            "peak_ratio": m["peak_abs_force"] / fixed["peak_abs_force"],
        }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, default=8, help="cells per axis")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--out", type=Path, default=Path("docs/figures"))
    args = ap.parse_args()
    jobs = []
    grids = {}
    for robot, (_, g0, _) in ROBOTS.items():
        G = g0 * np.geomspace(0.2, 10.0, args.cells)  # 0.2x-10x nominal stiffness
        tc = np.geomspace(0.02, 0.2, args.cells)  # C_H/G_H [s]
        grids[robot] = (G, tc)
        jobs += [(robot, float(g), float(g * t)) for t in tc for g in G]
    with get_context("spawn").Pool(args.workers) as pool:
        rows = pool.map(cell, jobs)
    fig, axes = plt.subplots(2, 2, figsize=(10, 8), constrained_layout=True)
    for i, robot in enumerate(ROBOTS):
        G, tc = grids[robot]
        mine = [r for r in rows if r["robot"] == robot]
        for j, lane in enumerate(LANES):
            ratio = np.array([r[lane]["peak_ratio"] for r in mine]).reshape(len(tc), len(G))
            ok = np.array([r[lane]["stable"] for r in mine]).reshape(len(tc), len(G))
            ax = axes[i, j]
            im = ax.pcolormesh(G, tc, np.log10(ratio), vmin=-2, vmax=1, cmap="viridis",
                               shading="nearest")  # fmt: skip
            bad = np.argwhere(~ok)
            ax.scatter(G[bad[:, 1]], tc[bad[:, 0]], marker="x", color="red", s=40,
                       label="diverged or chatter")  # fmt: skip
            ax.set_xscale("log")
            ax.set_yscale("log")
            unit = "N·m/rad" if robot == "wrist" else "N/m"
            ax.set_xlabel(f"human stiffness G_H [{unit}]")
            ax.set_ylabel("C_H / G_H [s]")
            ax.set_title(f"{robot}: {lane}  ({ok.mean():.0%} stable)")
            if bad.size:
                ax.legend(loc="lower left", fontsize=8)
            fig.colorbar(im, ax=ax, label="log10 peak |f| ratio to fixed")
    with atomic_path(args.out / "stability_map.png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    atomic_write_text(args.out / "stability_map.json", json.dumps(rows, indent=1))
    for robot in ROBOTS:
        for lane in LANES:
            mine = [r[lane] for r in rows if r["robot"] == robot]
            print(
                f"{robot:6s} {lane:14s} stable {np.mean([m['stable'] for m in mine]):6.1%}  "
                f"median peak ratio {np.median([m['peak_ratio'] for m in mine]):.3f}"
            )


if __name__ == "__main__":
    main()
