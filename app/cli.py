"""The ``hri`` command: ``hri run``, ``hri study``, ``hri bench`` (and, with the browser
demo, ``hri serve``). A thin layer: the work is in ``hri_core``."""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path

from hri_core.errors import HriError


def _progress_printer(enabled: bool) -> Callable[[float, float, float], None]:
    last = [0.0]

    def show(sim_t: float, total: float, wall: float) -> None:
        if not enabled:
            return
        now = time.monotonic()
        if now - last[0] < 0.5 and sim_t < total:
            return
        last[0] = now
        frac = sim_t / total if total > 0 else 1.0
        bar = "#" * int(30 * frac)
        rtf = sim_t / wall if wall > 0 else float("inf")
        print(
            f"\r[{bar:<30}] {100 * frac:5.1f}%  {sim_t:6.1f}/{total:.1f} s simulated, "
            f"{rtf:5.1f}x real time",
            end="" if sim_t < total else "\n",
            file=sys.stderr,
            flush=True,
        )

    return show


def cmd_run(args: argparse.Namespace) -> int:
    from hri_core.run import run_scenario
    from hri_core.scenario import load_scenario, replay_scenario, resolve_scenario_path

    overrides = list(args.set or [])
    if args.duration is not None:
        overrides.append(f"duration={args.duration}")
    # a shipped scenario by its bare name (the one the GUI and API use) or a file path
    path = resolve_scenario_path(args.scenario) if args.scenario else None
    if args.replay:
        sc = replay_scenario(Path(args.replay), base=path, overrides=overrides)
    else:
        if path is None:
            raise HriError("give a scenario (a shipped name or a TOML file), or --replay REC.csv")
        sc = load_scenario(path, overrides)
    out = Path(args.out) if args.out else Path("runs") / sc.name
    long_run = sc.duration >= 5.0 and not args.quiet and sys.stderr.isatty()
    result = run_scenario(sc, progress=_progress_printer(long_run))
    summary = result.write(out, telemetry=args.telemetry, every=args.every)
    if not args.quiet:
        print(result.table())
        files = ["summary.json", *([summary["telemetry"]] if summary["telemetry"] else [])]
        print(
            f"real-time factor {result.meta['real_time_factor']:.1f}x; wrote {out}/"
            f"{', '.join(files + summary['figures'])}"
        )
    return 0


def _steps(text: str) -> int:
    """``--every``: a whole number of steps >= 1."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a whole number of steps, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {n}")
    return n


def _study_progress(enabled: bool) -> Callable[[int, int, int, float], None]:
    """A bar redrawn in place on a terminal; elsewhere (a log) a line every 10 s."""
    last = [0.0]
    tty = sys.stderr.isatty()

    def show(finished: int, total: int, new: int, elapsed: float) -> None:
        now = time.monotonic()
        if not enabled or (now - last[0] < (0.5 if tty else 10.0) and finished < total):
            return
        last[0] = now
        frac = finished / total if total else 1.0
        rate = new / elapsed if elapsed > 0 and new else 0.0
        eta = f"ETA {(total - finished) / rate:5.0f} s" if rate else "ETA     ? s"
        print(
            ("\r" if tty else "")
            + f"[{'#' * int(30 * frac):<30}] {finished}/{total} runs  {rate:5.2f} runs/s  {eta}",
            end="" if tty and finished < total else "\n",
            file=sys.stderr,
            flush=True,
        )

    return show


def cmd_study(args: argparse.Namespace) -> int:
    from hri_core.study.engines import make_engine
    from hri_core.study.runner import run_study
    from hri_core.study.spec import load_study

    study = load_study(args.study)
    engine = make_engine(args.engine, args.workers, args.address)
    out = Path(args.out)
    res = run_study(
        study,
        out,
        engine,
        telemetry=args.telemetry,
        progress=_study_progress(not args.quiet),
    )
    if not args.quiet:
        print(
            f"{res.runs} runs ({res.skipped} done before, {res.done} now, {res.errors} with an "
            f"error) on {engine.name} x{engine.workers} in {res.wall_s:.1f} s; wrote {out}/"
            "results.parquet, results.csv, report.html"
        )
    restarts = getattr(engine, "restarts", 0)
    if restarts:
        print(
            f"a worker died: the pool was restarted {restarts} time(s) and its runs redone",
            file=sys.stderr,
        )
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from hri_core.bench import bench, format_bench
    from hri_core.scenario import load_scenario

    path = args.scenario or "paper_time_varying"  # a shipped scenario by its bare name
    sc = load_scenario(path)
    res = bench(sc, duration=args.duration, calls=args.calls)
    print(format_bench(res))
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2))
        print(f"wrote {args.json}")
    print(json.dumps(res))
    return 0


def cmd_serve(args: argparse.Namespace) -> int:
    from .server import serve

    return serve(
        args.host, args.port, args.api_port, args.robot, args.token, args.physics, args.classroom
    )


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="hri",
        description=("Human-robot collaboration with motion-intention estimation (Li & Ge 2014)."),
    )
    sub = p.add_subparsers(dest="cmd", required=True)
    sv = sub.add_parser("serve", help="the browser demo: 3D view, live plots, REST API")
    sv.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to bind (default 127.0.0.1; another needs a token)",
    )
    sv.add_argument("--port", type=int, default=8080, help="3D view (viser) port")
    sv.add_argument("--api-port", type=int, default=8000, help="landing page + REST API port")
    sv.add_argument("--robot", choices=("panda", "wrist"), default="panda")
    sv.add_argument("--token", help="require this token on every route but /api/health")
    sv.add_argument(
        "--physics",
        choices=("process", "thread"),
        default="process",
        help="run the 1 kHz physics in its own process (default) or in a thread of this one",
    )
    sv.add_argument(
        "--classroom",
        type=int,
        default=0,
        metavar="N",
        help="each browser gets its own pair of arms, up to N at once (see "
        "benchmarks/bench_classroom.py for how many one machine holds)",
    )
    sv.set_defaults(fn=cmd_serve)
    r = sub.add_parser("run", help="run a scenario headless: both lanes, metrics, figures")
    r.add_argument(
        "scenario",
        nargs="?",
        help="a shipped scenario by name (e.g. paper_time_varying) or a scenario TOML file",
    )
    r.add_argument("--out", help="output folder (default runs/<scenario name>)")
    r.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a scenario value, TOML syntax, e.g. --set limb.G_H=[15.0]",
    )
    r.add_argument("--duration", type=float, help="override the duration [s]")
    r.add_argument(
        "--replay",
        metavar="REC.csv",
        help="replay a recorded handle path (the scenario, if given, is the base)",
    )
    r.add_argument(
        "--telemetry",
        choices=("csv", "parquet", "none"),
        default="csv",
        help="telemetry file: csv (default; fine for short runs), parquet (~6x smaller, "
        "signals as float32: for long runs and replays) or none",
    )
    r.add_argument(
        "--every",
        type=_steps,
        default=1,
        metavar="N",
        help="write every N-th step to the telemetry file (default 1: all; metrics and "
        "figures always use every step)",
    )
    r.add_argument("--quiet", action="store_true", help="print nothing on success")
    r.set_defaults(fn=cmd_run)
    st = sub.add_parser(
        "study", help="many runs: a grid and/or a population, on local processes or Ray"
    )
    st.add_argument("study", help="study TOML file (see studies/)")
    st.add_argument("--out", required=True, help="results folder (rerun to resume)")
    st.add_argument("--workers", type=int, help="worker processes (default: one per core)")
    st.add_argument("--engine", choices=("local", "ray"), default="local")
    st.add_argument("--address", help="join this Ray cluster (e.g. ray://head:10001)")
    st.add_argument("--telemetry", action="store_true", help="keep every run's telemetry (Parquet)")
    st.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    st.set_defaults(fn=cmd_study)
    b = sub.add_parser("bench", help="benchmark one lane step and a two-lane run")
    b.add_argument(
        "--scenario",
        help="a shipped scenario by name or a scenario TOML (default: paper_time_varying)",
    )
    b.add_argument("--duration", type=float, default=20.0, help="two-lane run length [s]")
    b.add_argument("--calls", type=int, default=20000, help="calls per median")
    b.add_argument("--json", help="also write the results to this file")
    b.set_defaults(fn=cmd_bench)
    from hri_labs.cli import add_lab_parser

    add_lab_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.fn(args))
    except HriError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
