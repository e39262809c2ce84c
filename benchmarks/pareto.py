"""The Pareto chart of issue #15: median human work against steadiness and against
precision, for every setting of every baseline (fixed rest over C_d, variable admittance
over its gains) and of both intention policies (over α), on the wrist and the Panda
populations. Runs (or resumes) the six ``studies/pareto_*.toml`` studies, each with its
own report, then writes ``docs/figures/pareto.png`` and ``OUT/pareto.json``.

    .venv/bin/python benchmarks/pareto.py --workers 2              # ~30 min on 2 shared cores
    .venv/bin/python benchmarks/pareto.py --only-plot              # from finished studies

A setting's point is the median over its subjects of each metric. A setting is marked
unstable (red ring) when any of its runs chattered or diverged
(:func:`hri_core.metrics.stability`) on a subject whose fixed lane at the paper's damping
ran stably: on the Panda subset that fixed lane itself hits the torque-rate limit for
most subjects (sensor noise and heavy hands of the population), and a baseline is not
blamed for what the paper's setting does too. The swept fixed lane is its own chatter
reference, so for it only divergence counts. The finding (``pareto.json``, printed): for
each robot, the largest effort saving of a stable intention setting over the
least-effort stable baseline setting that is at least as steady and at least as precise.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import FuncFormatter, LogLocator

from hri_core.atomic import atomic_path, atomic_write_text

REPO = Path(__file__).resolve().parent.parent
ROBOTS = ("wrist", "panda")
FAMILIES = ("fixed", "va", "intent")
BASELINES = ("fixed", "variable_admittance")
INTENT = ("intent", "intent_robust")
STYLE = {  # lane: colour, marker, label
    "fixed": ("#555555", "s", "fixed rest (over C_d)"),
    "variable_admittance": ("#1f77b4", "D", "variable admittance (over α_a, α_d)"),
    "intent": ("#ff7f0e", "o", "intent, paper (over α)"),
    "intent_robust": ("#2ca02c", "^", "intent_robust (over α)"),
}
# the lanes each study contributes points for (the fixed lane of the va and intent
# studies is their reference at the paper's damping, not a swept setting)
PLAIN = FuncFormatter(lambda v, _pos: f"{v:g}")
UNSTABLE_LABEL = "unstable (a run chattered or diverged where the paper's fixed lane did not)"
SWEPT = {"fixed": ("fixed",), "va": ("variable_admittance",), "intent": INTENT}


def run_all(workers: int, out: Path, studies: Path) -> None:
    from hri_core.study.engines import make_engine
    from hri_core.study.runner import run_study
    from hri_core.study.spec import load_study

    engine = make_engine("local", workers)
    for robot in ROBOTS:
        for fam in FAMILIES:
            study = load_study(studies / f"pareto_{robot}_{fam}.toml")
            res = run_study(study, out / study.name, engine)
            print(f"{study.name}: {res.runs} runs, {res.errors} with an error, {res.wall_s:.0f} s")


def _median(rows: list[dict[str, Any]], key: str) -> float | None:
    vals = [r[key] for r in rows if isinstance(r.get(key), int | float)]
    vals = [v for v in vals if math.isfinite(v)]
    return float(np.median(vals)) if vals else None


def _unstable(r: dict[str, Any]) -> bool:
    return r.get("status") != "ok" or not r.get("stable", False)


def reference_verdicts(folder: Path, C_d: float) -> dict[int, bool]:
    """Subject → whether the fixed lane at the paper's damping ``C_d`` (from the robot's
    fixed study) chattered or diverged."""
    from hri_core.study.results import read_table

    rows = read_table(folder).to_pylist()
    return {
        int(r["subject"]): _unstable(r)
        for r in rows
        if r["lane"] == "fixed" and math.isclose(r["impedance.C_d"], C_d)
    }


def settings(
    folder: Path, lanes: tuple[str, ...], ref: dict[int, bool] | None = None
) -> list[dict[str, Any]]:
    """One point per (lane, grid point): medians over the subjects; the share of runs
    that chattered or diverged, and the share that did while the fixed lane at the
    paper's damping (``ref``: subject → unstable) ran the same subject stably."""
    from hri_core.study.results import read_table

    ref = ref or {}
    rows = read_table(folder).to_pylist()
    grid_cols = [c for c in rows[0] if c.startswith(("impedance.", "rest_params.", "estimator."))]
    out = []
    for lane in lanes:
        by_point: dict[int, list[dict[str, Any]]] = {}
        for r in rows:
            if r["lane"] == lane:
                by_point.setdefault(int(r.get("grid_point", 0)), []).append(r)
        for _point, rs in sorted(by_point.items()):
            ok = [r for r in rs if r.get("status") == "ok"]
            bad = sum(1 for r in rs if _unstable(r))
            worse = sum(1 for r in rs if _unstable(r) and not ref.get(int(r["subject"]), False))
            out.append(
                {
                    "lane": lane,
                    "setting": {c: rs[0].get(c) for c in grid_cols},
                    "runs": len(rs),
                    "unstable_share": bad / len(rs),
                    "unstable_beyond_paper_fixed": worse / len(rs),
                    "human_work": _median(ok, "human_work"),
                    "steadiness": _median(ok, "tremor_transmission"),
                    "precision": _median(ok, "precision_error"),
                    "peak_abs_force": _median(ok, "peak_abs_force"),
                }
            )
    return out


def paper_damping(robot: str, studies: Path) -> float:
    """C_d of the robot's base scenario (the paper's fixed lane; first axis)."""
    from hri_core.study.spec import load_study

    study = load_study(studies / f"pareto_{robot}_fixed.toml")
    return float(study.base_data["impedance"]["C_d"][0])


def finding(points: list[dict[str, Any]]) -> dict[str, Any]:
    """The best saving of a stable intention setting over the least-effort stable baseline
    at least as steady and as precise (None when no baseline matches any)."""

    def usable(p: dict[str, Any]) -> bool:
        return p["unstable_beyond_paper_fixed"] == 0 and None not in (
            p["human_work"],
            p["steadiness"],
            p["precision"],
        )

    base = [p for p in points if p["lane"] in BASELINES and usable(p)]
    best: dict[str, Any] = {"saving": None}
    for p in (p for p in points if p["lane"] in INTENT and usable(p)):
        match = [
            b
            for b in base
            if b["steadiness"] <= p["steadiness"] and b["precision"] <= p["precision"]
        ]
        if not match:
            continue
        b = min(match, key=lambda b: b["human_work"])
        saving = 1.0 - p["human_work"] / b["human_work"]
        if best["saving"] is None or saving > best["saving"]:
            best = {"saving": saving, "intent": p, "baseline": b}
    best["stable_intent_settings"] = sum(1 for p in points if p["lane"] in INTENT and usable(p))
    best["stable_baseline_settings"] = len(base)
    return best


def plot(all_points: dict[str, list[dict[str, Any]]], path: Path) -> None:
    fig, axes = plt.subplots(2, 2, figsize=(11, 8.5))
    units = {"wrist": ("rad", "J"), "panda": ("m", "J")}
    for i, robot in enumerate(ROBOTS):
        pts = all_points.get(robot, [])
        for j, (key, label) in enumerate(
            (
                ("steadiness", "tremor transmission, 8-12 Hz [-] (lower: steadier)"),
                ("precision", f"precision error [{units[robot][0]}] (lower: more precise)"),
            )
        ):
            ax = axes[i, j]
            for lane, (colour, marker, name) in STYLE.items():
                ps = [p for p in pts if p["lane"] == lane and p[key] is not None]
                ps = [p for p in ps if p["human_work"] is not None]
                if not ps:
                    continue
                ps.sort(key=lambda p: p[key])
                xs = [p[key] for p in ps]
                ys = [p["human_work"] for p in ps]
                ax.plot(xs, ys, color=colour, lw=0.6, alpha=0.4)
                ax.scatter(xs, ys, color=colour, marker=marker, s=36, label=name, zorder=3)
                bad = [p for p in ps if p["unstable_beyond_paper_fixed"] > 0]
                ax.scatter(
                    [p[key] for p in bad],
                    [p["human_work"] for p in bad],
                    s=130,
                    facecolors="none",
                    edgecolors="#d62728",
                    linewidths=1.4,
                    zorder=4,
                    label=UNSTABLE_LABEL if lane == "fixed" else None,
                )
            ax.set_xscale("log")
            ax.set_yscale("log")
            for axis in (ax.xaxis, ax.yaxis):  # ticks at 1, 2, 5 per decade, plain numbers
                axis.set_minor_locator(LogLocator(subs=(2.0, 5.0)))
                axis.set_minor_formatter(PLAIN)
                axis.set_major_formatter(PLAIN)
            ax.set_xlabel(label)
            ax.set_ylabel(f"median human work [{units[robot][1]}]")
            ax.set_title(f"{robot}")
            ax.grid(True, which="both", alpha=0.25)
    handles: dict[str, Any] = {}
    for ax in axes.flat:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(lab, h)
    if UNSTABLE_LABEL not in handles:  # keep the legend entry for the marking
        handles[UNSTABLE_LABEL] = plt.Line2D(
            [], [], marker="o", ls="", mfc="none", mec="#d62728", ms=10
        )
    fig.legend(handles.values(), handles.keys(), loc="lower center", ncol=3, fontsize=9)
    fig.suptitle("Effort against steadiness and precision: medians over the population subsets")
    fig.tight_layout(rect=(0, 0.07, 1, 0.97))
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("out/pareto"))
    ap.add_argument("--figure", type=Path, default=REPO / "docs" / "figures" / "pareto.png")
    ap.add_argument("--only-plot", action="store_true", help="use the finished studies")
    ap.add_argument("--studies", type=Path, default=REPO / "studies", help="study files")
    args = ap.parse_args()
    if not args.only_plot:
        run_all(args.workers, args.out, args.studies)
    all_points: dict[str, list[dict[str, Any]]] = {}
    result: dict[str, Any] = {}
    for robot in ROBOTS:
        pts: list[dict[str, Any]] = []
        ref_folder = args.out / f"pareto_{robot}_fixed"
        if not (ref_folder / "results.parquet").exists():
            continue
        ref = reference_verdicts(ref_folder, paper_damping(robot, args.studies))
        for fam in FAMILIES:
            folder = args.out / f"pareto_{robot}_{fam}"
            if (folder / "results.parquet").exists():
                pts += settings(folder, SWEPT[fam], ref)
        all_points[robot] = pts
        result[robot] = {"settings": pts, "finding": finding(pts)}
        f = result[robot]["finding"]
        if f["saving"] is None:
            print(f"{robot}: no stable intention setting is matched by a baseline")
        else:
            i, b = f["intent"], f["baseline"]
            print(
                f"{robot}: {i['lane']} {i['setting']} saves {100 * f['saving']:.0f} % of the "
                f"human work of {b['lane']} {b['setting']} ({i['human_work']:.4g} vs "
                f"{b['human_work']:.4g} J) at steadiness {i['steadiness']:.3g} vs "
                f"{b['steadiness']:.3g} and precision {i['precision']:.3g} vs {b['precision']:.3g}"
            )
    plot(all_points, args.figure)
    atomic_write_text(args.out / "pareto.json", json.dumps(result, indent=1, default=str))
    print(f"wrote {args.figure} and {args.out / 'pareto.json'}")


if __name__ == "__main__":
    main()
