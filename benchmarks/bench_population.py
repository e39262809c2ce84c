"""The lanes on a population of simulated humans (issue #10/#11): pass rate (no
divergence or chatter, :func:`hri_core.metrics.stability`), median and 95th-percentile
peak-force and human-work ratios to the fixed lane, the handle's RMS speed while the human
holds still (``hold_speed_rms``: ringing or drift that the pass criterion does not see),
and the worst subjects with the command that reruns each.

    .venv/bin/python benchmarks/bench_population.py populations/wrist.toml --out runs/pop_wrist
    .venv/bin/python benchmarks/bench_population.py populations/panda.toml -n 40
    .venv/bin/python benchmarks/bench_population.py populations/panda.toml \
        --set assist.mass_ratio=0.5 --lanes fixed,intent_robust   # one point of a trade-off

A finding, not a target: it prints what it measured. Subjects run in a pool of worker
processes (``--workers``, default: one per core)."""

from __future__ import annotations

import argparse
import json
import os
import time
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from hri_core.atomic import atomic_write_text
from hri_core.metrics import stability
from hri_core.population import Population, load_population
from hri_core.run import run_scenario

_POP: Population | None = None
_SET: list[str] = []
_LANES: list[str] | None = None


def _init(path: str, overrides: list[str], lanes: list[str] | None) -> None:
    global _POP, _SET, _LANES
    _POP = load_population(path)
    _SET, _LANES = overrides, lanes


def run_subject(index: int) -> dict[str, Any]:
    assert _POP is not None
    subj = _POP.subject(index)
    sc = subj.scenario()
    if _SET:
        sc = sc.with_overrides(_SET)
    lanes = run_scenario(sc, lanes=_LANES).summary()["lanes"]
    fixed = lanes["fixed"]
    out: dict[str, Any] = {"index": index, "id": subj.id, "behaviour": subj.behaviour}
    for name, m in lanes.items():
        st = stability(m, fixed if name != "fixed" else None)
        out[name] = {
            "stable": st["stable"],
            "why": sorted(st["safety_flags"]) + (["chatter"] if st["chatter"] else []),
            "peak": m["peak_abs_force"],
            "work": m["human_work"],
            "peak_ratio": m["peak_abs_force"] / fixed["peak_abs_force"],
            "work_ratio": m["human_work"] / fixed["human_work"] if fixed["human_work"] else None,
            "hold_speed": m["hold_speed_rms"],
        }
    return out


def summarise(rows: list[dict[str, Any]], lane: str) -> dict[str, Any]:
    ok = [r[lane]["stable"] for r in rows]
    pr = np.array([r[lane]["peak_ratio"] for r in rows])
    wr = np.array([r[lane]["work_ratio"] for r in rows if r[lane]["work_ratio"] is not None])
    hs = np.array([r[lane]["hold_speed"] for r in rows if r[lane]["hold_speed"] is not None])
    return {
        "pass_rate": float(np.mean(ok)),
        "peak_ratio_median": float(np.median(pr)),
        "peak_ratio_p95": float(np.percentile(pr, 95)),
        "work_ratio_median": float(np.median(wr)),
        "work_ratio_p95": float(np.percentile(wr, 95)),
        # [m/s or rad/s] the handle's RMS speed while the human holds (metrics.hold_speed_rms)
        "hold_speed_median": float(np.median(hs)) if hs.size else None,
        "hold_speed_p95": float(np.percentile(hs, 95)) if hs.size else None,
    }


def _num(v: float | None) -> str:
    return "-" if v is None else f"{v:.4f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("population")
    ap.add_argument("-n", type=int, default=None, help="subjects (default: the file's n)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--out", type=Path, default=None, help="folder for results and subjects")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a dotted override applied to every subject (repeatable), e.g. assist.mass_ratio=0.5",
    )
    ap.add_argument(
        "--lanes", default=None, help="comma-separated lanes (default: all; must include fixed)"
    )
    args = ap.parse_args()
    lanes = args.lanes.split(",") if args.lanes else None
    if lanes is not None and "fixed" not in lanes:
        ap.error("--lanes must include fixed: every ratio is to the fixed lane")
    pop = load_population(args.population)
    n = pop.spec.n if args.n is None else args.n
    t0 = time.perf_counter()
    with get_context("spawn").Pool(args.workers, _init, (args.population, args.set, lanes)) as pool:
        rows = sorted(pool.imap_unordered(run_subject, range(n)), key=lambda r: r["index"])
    wall = time.perf_counter() - t0
    lanes = [k for k in rows[0] if k not in ("index", "id", "behaviour")]
    print(f"population {pop.name}: {n} subjects, {wall:.0f} s on {args.workers} workers")
    sets = "".join(f" --set {kv}" for kv in args.set)
    if sets:
        print(f"every subject with{sets}")
    print(
        f"{'lane':<15}{'pass':>7}{'peak med':>10}{'peak p95':>10}{'work med':>10}{'work p95':>10}"
        f"{'hold v med':>12}{'hold v p95':>12}"
    )
    table = {}
    for lane in lanes:
        s = summarise(rows, lane)
        table[lane] = s
        print(
            f"{lane:<15}{s['pass_rate']:>7.1%}{s['peak_ratio_median']:>10.3f}"
            f"{s['peak_ratio_p95']:>10.3f}{s['work_ratio_median']:>10.3f}{s['work_ratio_p95']:>10.3f}"
            f"{_num(s['hold_speed_median']):>12}{_num(s['hold_speed_p95']):>12}"
        )
    out = args.out
    for lane in [x for x in lanes if x != "fixed"]:
        worst = sorted(rows, key=lambda r: (r[lane]["stable"], -r[lane]["peak_ratio"]))[:5]
        print(f"worst for {lane}:")
        for r in worst:
            cmd = (
                f"hri run {out / 'subjects' / (r['id'] + '.toml')}{sets}"
                if out
                else f"subject {r['index']}"
            )
            print(
                f"  {r['id']} ({r['behaviour']}) stable={r[lane]['stable']} "
                f"{','.join(r[lane]['why'])} peak ratio {r[lane]['peak_ratio']:.3f}: {cmd}"
            )
            if out:
                atomic_write_text(
                    out / "subjects" / f"{r['id']}.toml", pop.subject(r["index"]).to_toml()
                )
    if out:
        atomic_write_text(
            out / "population.json", json.dumps({"summary": table, "rows": rows}, indent=1)
        )


if __name__ == "__main__":
    main()
