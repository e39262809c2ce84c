"""The lanes on a population of simulated humans (issue #10/#11): pass rate (no
divergence or chatter, :func:`hri_core.metrics.stability`), median and 95th-percentile
peak-force and human-work ratios to the fixed lane, the handle's RMS speed while the human
holds still (``hold_speed_rms``: ringing or drift that the pass criterion does not see),
and the worst subjects with the command that reruns each.

    .venv/bin/python benchmarks/bench_population.py populations/wrist.toml --out runs/pop_wrist
    .venv/bin/python benchmarks/bench_population.py populations/panda.toml -n 40
    .venv/bin/python benchmarks/bench_population.py populations/panda.toml \
        --set assist.mass_ratio=0.5 --lanes fixed,intent_robust   # one point of a trade-off

``--peak-lowpass-hz 5`` adds what makes up each lane's peak force: its peak after a
zero-phase low-pass at that frequency (:func:`hri_core.metrics.lowpass_peak`; the ratio of
those peaks to the fixed lane's, and of the raw peak to it), the share of raw peaks that
fall during a hold, and the force's RMS below and above the cutoff
(:func:`hri_core.metrics.band_rms`):

    .venv/bin/python benchmarks/bench_population.py populations/panda.toml \
        --lanes fixed,intent_robust --set metrics.compare_model_based=false --peak-lowpass-hz 5

``--by KEY`` breaks the ratios down by one drawn value of the subjects (a dotted scenario
key of the population file; per-axis values by their mean): into quartiles, or into the
bins that ``--by KEY=E0,E1,...`` gives by their edges (:func:`summarise_by`):

    .venv/bin/python benchmarks/bench_population.py populations/panda.toml \
        --lanes fixed,intent_robust --set metrics.compare_model_based=false \
        --by sensor.noise_std=0,0.25,0.5,0.75,1 --by limb.M_H

``population.json`` keeps the bins under ``by`` (key, lane) and each subject's drawn
numbers in its row, under ``values``.

A finding, not a target: it prints what it measured. Subjects run in a pool of worker
processes (``--workers``, default: one per core)."""

from __future__ import annotations

import argparse
import json
import os
import time
from itertools import pairwise
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from hri_core.atomic import atomic_write_text
from hri_core.metrics import band_rms, lowpass_peak, stability, still_steps
from hri_core.population import Population, load_population
from hri_core.run import run_scenario

# the keys of a result row that describe its subject; every other key is a lane
SUBJECT_KEYS = ("index", "id", "behaviour", "values")

_POP: Population | None = None
_SET: list[str] = []
_LANES: list[str] | None = None
_LOWPASS_HZ: float | None = None


def _init(
    path: str, overrides: list[str], lanes: list[str] | None, lowpass_hz: float | None = None
) -> None:
    global _POP, _SET, _LANES, _LOWPASS_HZ
    _POP = load_population(path)
    _SET, _LANES, _LOWPASS_HZ = overrides, lanes, lowpass_hz


def peak_composition(tel: Any, cutoff_hz: float) -> dict[str, Any]:
    """What one lane's peak force is made of: its peak after the low-pass at
    ``cutoff_hz: [Hz]``, whether the raw peak falls in a hold of the intention, and the
    force's RMS [N or N·m] below and above the cutoff."""
    t, f = tel.t, tel["f"]
    fn = np.linalg.norm(f, axis=1)
    k = int(np.argmax(fn)) if fn.size else 0
    still = still_steps(tel["x_Hd"], tel.dt)
    nyquist = 0.5 / tel.dt
    return {
        "peak_lowpass": lowpass_peak(t, f, cutoff_hz),
        "peak_in_hold": bool(still[min(max(k - 1, 0), still.size - 1)]) if still.size else False,
        "rms_below": band_rms(t, f, (0.0, cutoff_hz)),
        "rms_above": band_rms(t, f, (cutoff_hz, nyquist)),
    }


def _numbers(v: Any) -> bool:
    """Whether a drawn value is a number or a list of numbers (what ``--by`` can bin)."""
    items = v if isinstance(v, list) else [v]
    return bool(items) and all(
        isinstance(x, int | float) and not isinstance(x, bool) for x in items
    )


def subject_value(row: dict[str, Any], key: str) -> float | None:
    """The subject's drawn value of ``key`` (per-axis values: their mean), or None if
    it was not drawn (a key only some behaviours set)."""
    v = row.get("values", {}).get(key)
    if v is None:
        return None
    return float(np.mean(v))


def check_edges(key: str, edges: list[float]) -> None:
    """Raise ValueError unless ``edges`` are at least two finite bin edges, each above the
    last (``--by KEY=E0,E1,...``)."""
    if len(edges) < 2 or not all(np.isfinite(edges)) or any(b <= a for a, b in pairwise(edges)):
        raise ValueError(f"--by {key}: needs at least two finite edges, each above the last")


def summarise_by(
    rows: list[dict[str, Any]], lane: str, key: str, edges: list[float] | None = None
) -> list[dict[str, Any]]:
    """``lane``'s pass rate and peak- and work-ratio medians per bin of the subjects'
    ``key``: quartiles of the drawn values, or the bins [e0, e1), ..., [e_n-1, e_n]
    of ``edges`` (the last one closed). Subjects without the key are left out; a bin
    without subjects is reported with n = 0. Raises ValueError if no subject has the
    key, naming the keys they have."""
    have = [(subject_value(r, key), r) for r in rows]
    have = [(v, r) for v, r in have if v is not None]
    if not have:
        known = sorted({k for r in rows for k in r.get("values", {})})
        raise ValueError(f"no subject has a drawn value {key!r}; drawn: {', '.join(known)}")
    vals = np.array([v for v, _ in have])
    if edges is None:
        order = np.argsort(vals, kind="stable")
        groups = [g for g in np.array_split(order, 4) if g.size]
        bounds = [(float(vals[g].min()), float(vals[g].max())) for g in groups]
    else:
        check_edges(key, edges)
        bounds = list(pairwise(edges))
        last = len(bounds) - 1
        groups = [
            np.flatnonzero((vals >= lo) & ((vals < hi) if i < last else (vals <= hi)))
            for i, (lo, hi) in enumerate(bounds)
        ]
    out = []
    for (lo, hi), g in zip(bounds, groups, strict=True):
        sub = [have[int(j)][1] for j in g]
        entry: dict[str, Any] = {"key": key, "lo": lo, "hi": hi, "n": len(sub)}
        if sub:
            s = summarise(sub, lane)
            entry.update(
                pass_rate=s["pass_rate"],
                peak_ratio_median=s["peak_ratio_median"],
                work_ratio_median=s["work_ratio_median"],
            )
        out.append(entry)
    return out


def _parse_by(spec: str) -> tuple[str, list[float] | None]:
    """``KEY`` or ``KEY=E0,E1,...`` (bin edges)."""
    key, _, rest = spec.partition("=")
    if not rest:
        return key, None
    try:
        edges = [float(e) for e in rest.split(",")]
    except ValueError:
        raise ValueError(f"--by {spec}: edges must be numbers, e.g. {key}=0,0.5,1") from None
    check_edges(key, edges)
    return key, edges


def run_subject(index: int) -> dict[str, Any]:
    assert _POP is not None
    subj = _POP.subject(index)
    sc = subj.scenario()
    if _SET:
        sc = sc.with_overrides(_SET)
    result = run_scenario(sc, lanes=_LANES)
    lanes = result.summary()["lanes"]
    fixed = lanes["fixed"]
    out: dict[str, Any] = {
        "index": index,
        "id": subj.id,
        "behaviour": subj.behaviour,
        "values": {k: v for k, v in subj.values.items() if _numbers(v)},
    }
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
        if _LOWPASS_HZ is not None:
            out[name].update(peak_composition(result.lanes[name], _LOWPASS_HZ))
    if _LOWPASS_HZ is not None:
        for name in lanes:
            out[name]["peak_lowpass_ratio"] = (
                out[name]["peak_lowpass"] / out["fixed"]["peak_lowpass"]
            )
    return out


def summarise_composition(rows: list[dict[str, Any]], lane: str) -> dict[str, float]:
    """Medians (and the 95th percentile of the ratio) of :func:`peak_composition`."""
    r = [row[lane] for row in rows]
    lp = np.array([x["peak_lowpass_ratio"] for x in r])
    return {
        "peak_lowpass_ratio_median": float(np.median(lp)),
        "peak_lowpass_ratio_p95": float(np.percentile(lp, 95)),
        "raw_over_lowpass_median": float(np.median([x["peak"] / x["peak_lowpass"] for x in r])),
        "peak_in_hold_share": float(np.mean([x["peak_in_hold"] for x in r])),
        "rms_below_median": float(np.median([x["rms_below"] for x in r])),
        "rms_above_median": float(np.median([x["rms_above"] for x in r])),
    }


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
    ap.add_argument(
        "--peak-lowpass-hz",
        type=float,
        default=None,
        metavar="HZ",
        help="also report what makes up the peak force: below and above HZ (e.g. 5)",
    )
    ap.add_argument(
        "--by",
        action="append",
        default=[],
        metavar="KEY[=E0,E1,...]",
        help="break the ratios down by a drawn value: quartiles, or bins with these edges",
    )
    args = ap.parse_args()
    try:
        by = [_parse_by(b) for b in args.by]
    except ValueError as exc:
        ap.error(str(exc))
    if args.peak_lowpass_hz is not None and not 0.0 < args.peak_lowpass_hz < 500.0:
        ap.error("--peak-lowpass-hz must be above 0 and below the Nyquist frequency")
    lanes = args.lanes.split(",") if args.lanes else None
    if lanes is not None and "fixed" not in lanes:
        ap.error("--lanes must include fixed: every ratio is to the fixed lane")
    pop = load_population(args.population)
    drawn = set(pop.spec.params).union(*({*b.params, *b.set} for b in pop.spec.behaviours))
    for key, _ in by:
        if key not in drawn:
            ap.error(
                f"--by {key}: the population draws no such key; it draws {', '.join(sorted(drawn))}"
            )
    n = pop.spec.n if args.n is None else args.n
    t0 = time.perf_counter()
    with get_context("spawn").Pool(
        args.workers, _init, (args.population, args.set, lanes, args.peak_lowpass_hz)
    ) as pool:
        rows = sorted(pool.imap_unordered(run_subject, range(n)), key=lambda r: r["index"])
    wall = time.perf_counter() - t0
    lanes = [k for k in rows[0] if k not in SUBJECT_KEYS]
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
    if args.peak_lowpass_hz is not None:
        hz = args.peak_lowpass_hz
        print(
            f"peak force below {hz:g} Hz (zero-phase low-pass), ratios to the fixed lane's:\n"
            f"{'lane':<15}{'lp med':>9}{'lp p95':>9}{'raw/lp':>9}{'in hold':>9}"
            f"{'rms <':>9}{'rms >':>9}  [rms: N or N·m, median]"
        )
        for lane in lanes:
            c = summarise_composition(rows, lane)
            table[lane]["composition"] = {"cutoff_hz": hz, **c}
            print(
                f"{lane:<15}{c['peak_lowpass_ratio_median']:>9.3f}{c['peak_lowpass_ratio_p95']:>9.3f}"
                f"{c['raw_over_lowpass_median']:>9.2f}{c['peak_in_hold_share']:>9.1%}"
                f"{c['rms_below_median']:>9.3f}{c['rms_above_median']:>9.3f}"
            )
    by_table: dict[str, dict[str, list[dict[str, Any]]]] = {}  # key -> lane -> bins
    for key, edges in by:
        how = "quartiles" if edges is None else "bins"
        print(f"by {key} ({how}; per-axis values by their mean):")
        print(f"{'lane':<15}{'bin':>20}{'n':>5}{'pass':>7}{'peak med':>10}{'work med':>10}")
        by_table[key] = {}
        for lane in lanes:
            try:
                bins = summarise_by(rows, lane, key, edges)
            except ValueError as exc:
                raise SystemExit(f"error: {exc}") from None
            by_table[key][lane] = bins
            for b in bins:
                span = f"[{b['lo']:.4g}, {b['hi']:.4g}]"
                if b["n"]:
                    print(
                        f"{lane:<15}{span:>20}{b['n']:>5}{b['pass_rate']:>7.1%}"
                        f"{b['peak_ratio_median']:>10.3f}{b['work_ratio_median']:>10.3f}"
                    )
                else:
                    print(f"{lane:<15}{span:>20}{0:>5}{'-':>7}{'-':>10}{'-':>10}")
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
            out / "population.json",
            json.dumps({"summary": table, "by": by_table, "rows": rows}, indent=1),
        )


if __name__ == "__main__":
    main()
