"""Stability map of both intention policies over human stiffness × damping (issue #11):
for each (G_H, C_H) cell, whether the lane ran stably (hri_core.metrics.stability) and its
peak-force ratio to the fixed lane. Writes docs/figures/stability_map.png.

The damping axis spans the populations' C_H/G_H (0.02-0.2 s) in ``--cells`` rows and
continues below it, at the same spacing, for ``--below`` rows (humans less damped than
the populations': where the robust policy's margin ends). The figure marks the edge.

    .venv/bin/python benchmarks/stability_map.py            # wrist and Panda, 8 x (8 + 4)
    .venv/bin/python benchmarks/stability_map.py --cells 5 --below 0  # a quicker look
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
from hri_core.population import load_population
from hri_core.run import run_scenario
from hri_core.scenario import load_scenario

ROBOTS = {  # scenario, nominal G_H, axes
    "wrist": ("paper_time_varying", 3.0, 1),
    "panda": ("panda_reach", 150.0, 3),
}
LANES = ("intent", "intent_robust")
POPULATIONS = Path(__file__).resolve().parent.parent / "populations"


def box_damping(robot: str) -> tuple[float, float]:
    """[s] the range of C_H/G_H that ``populations/<robot>.toml`` draws from."""
    d = load_population(POPULATIONS / f"{robot}.toml").spec.params["limb.C_H"]
    assert d.times == "limb.G_H" and d.lo is not None and d.hi is not None
    return (d.lo, d.hi)


def damping_rows(box: tuple[float, float], cells: int, below: int) -> np.ndarray:
    """C_H/G_H [s] of the map's rows: ``cells`` log-spaced over ``box``, and ``below``
    more under its lower edge at the same ratio from row to row, ascending."""
    inside = np.geomspace(*box, cells)
    step = inside[1] / inside[0] if cells > 1 else 2.0
    return np.concatenate([inside[0] * step ** -np.arange(below, 0, -1), inside])


def in_box(box: tuple[float, float], ratio: float) -> bool:
    """Whether a damping ratio C_H/G_H [s] lies within ``box`` (rounding aside)."""
    return bool(box[0] * (1 - 1e-9) <= ratio <= box[1] * (1 + 1e-9))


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
    ap.add_argument("--cells", type=int, default=8, help="cells per axis in the populations' box")
    ap.add_argument("--below", type=int, default=4, help="damping rows below the box")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--out", type=Path, default=Path("docs/figures"))
    args = ap.parse_args()
    jobs = []
    grids = {}
    for robot, (_, g0, _) in ROBOTS.items():
        G = g0 * np.geomspace(0.2, 10.0, args.cells)  # 0.2x-10x nominal stiffness
        box = box_damping(robot)
        tc = damping_rows(box, args.cells, args.below)  # C_H/G_H [s]
        grids[robot] = (G, tc, box)
        jobs += [(robot, float(g), float(g * t)) for t in tc for g in G]
    with get_context("spawn").Pool(args.workers) as pool:
        rows = pool.map(cell, jobs)
    fig, axes = plt.subplots(2, 2, figsize=(10, 8), constrained_layout=True)
    for i, robot in enumerate(ROBOTS):
        G, tc, box = grids[robot]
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
            inside = np.array([in_box(box, t) for t in tc])
            ax.axhline(box[0], color="white", ls="--", lw=1, label="populations' lower edge")
            ax.set_title(
                f"{robot}: {lane}  ({ok[inside].mean():.0%} stable in the box"
                + (f", {ok[~inside].mean():.0%} below)" if (~inside).any() else ")"),
                fontsize=10,
            )
            ax.legend(loc="best", fontsize=8, framealpha=0.8)
            fig.colorbar(im, ax=ax, label="log10 peak |f| ratio to fixed")
    with atomic_path(args.out / "stability_map.png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    atomic_write_text(args.out / "stability_map.json", json.dumps(rows, indent=1))
    for robot in ROBOTS:
        box = grids[robot][2]
        for lane in LANES:
            for where, keep in (("box", True), ("below", False)):
                mine = [
                    r[lane]
                    for r in rows
                    if r["robot"] == robot and in_box(box, r["C_H"] / r["G_H"]) == keep
                ]
                if not mine:
                    continue
                print(
                    f"{robot:6s} {lane:14s} {where:5s} ({len(mine):2d} cells) stable "
                    f"{np.mean([m['stable'] for m in mine]):6.1%}  median peak ratio "
                    f"{np.median([m['peak_ratio'] for m in mine]):.3f}"
                )


if __name__ == "__main__":
    main()
