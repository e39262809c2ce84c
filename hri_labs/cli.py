"""``hri lab``: list the labs, copy a starter, grade a submission, compare runs.

``add_lab_parser(subparsers)`` adds the ``lab`` command to an argparse parser (the
``hri`` command wires it in); ``main(argv)`` is ``python -m hri_labs``. Every
handler prints its results and returns the exit code (0 all checks pass, 1 some fail,
2 bad input with a one-line message) — it never raises and never prints a traceback.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from . import DOCS_DIR, LABS, STARTERS_DIR

DURATION_HELP = "length of the grader's simulated runs [s] (default 4; HRI_LAB_QUICK=1: 2)"
DEFAULT_KEYS = (
    "rms_force",
    "peak_abs_force",
    "human_work",
    "estimation_rmse",
    "impedance_error_rms",
    "tau_total_variation_per_s",
)


def cmd_list(args: argparse.Namespace) -> int:
    from .grader import display

    print(f"{'lab':<4} {'title':<44} {'equations':<20} starter")
    for lab in LABS.values():
        print(f"{lab.number:<4} {lab.title:<44} {lab.equations:<20} {lab.starter}")
    print()
    print(f"starters: {display(STARTERS_DIR)}/ (hri lab start N copies lab N's into this folder)")
    print(f"handouts: {display(DOCS_DIR)}/lab1.md … lab5.md (in the browser: /static/labs/ "
          "of `hri serve`)")  # fmt: skip
    print("grade:    hri lab check N --file YOUR_FILE   (a self-check; the grade comes from")
    print("          your instructor's pack: hri lab batch N FOLDER --pack PACK --out OUT)")
    return 0


def cmd_start(args: argparse.Namespace) -> int:
    """Copy lab N's starter files (``labN_*`` of the starters folder) into a folder of
    the student's; an existing file is never overwritten."""
    from hri_core.atomic import atomic_write_text

    from .grader import display

    if args.n not in LABS:
        print(f"error: no lab {args.n}; the labs are {', '.join(map(str, LABS))} (hri lab list)")
        return 2
    out = Path(args.dir)
    files = sorted(STARTERS_DIR.glob(f"lab{args.n}_*"))
    taken = [display(out / f.name) for f in files if (out / f.name).exists()]
    if taken:
        print(f"error: {', '.join(taken)} already exists (not overwritten; --dir elsewhere)")
        return 2
    for f in files:
        atomic_write_text(out / f.name, f.read_text(encoding="utf-8"))
        print(f"wrote {display(out / f.name)}")
    starter = display(out / LABS[args.n].starter)
    print(f"next: edit {starter}, then hri lab check {args.n} --file {starter}")
    return 0


def _pack(args: argparse.Namespace) -> Any:
    from .pack import load_pack

    return load_pack(args.pack) if getattr(args, "pack", None) else None


def cmd_check(args: argparse.Namespace) -> int:
    from .errors import BadInput
    from .grader import grade

    try:
        pack = _pack(args)
        if pack is not None and args.seed is not None:
            raise BadInput("--seed and --pack exclude each other (a graded run draws its own)")
        return grade(args.n, args.file, args.duration, pack=pack, seed=args.seed,
                     nonce=args.nonce)  # fmt: skip
    except BadInput as exc:
        print(f"error: {exc}")
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


def cmd_batch(args: argparse.Namespace) -> int:
    from .batch import run_batch
    from .errors import BadInput

    try:
        pack = _pack(args)
        if pack is None:
            raise BadInput("batch grading needs --pack DIR (hri lab pack init DIR)")
        run_batch(args.n, Path(args.folder), pack, Path(args.out), args.duration, args.nonce,
                  jobs=args.jobs)  # fmt: skip
    except BadInput as exc:
        print(f"error: {exc}")
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return 0


def cmd_pack_init(args: argparse.Namespace) -> int:
    from .errors import BadInput
    from .pack import init_pack

    try:
        pack = init_pack(Path(args.dir), Path(args.solutions) if args.solutions else None)
    except BadInput as exc:
        print(f"error: {exc}")
        return 2
    print(f"wrote {pack.root / 'pack.toml'} (a fresh secret; keep the folder private)")
    print(f"reference solutions go in {pack.root / 'solutions'}")
    return 0


def _fmt(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool) or not isinstance(v, int | float):
        return str(v)
    return f"{v:.4g}" if math.isfinite(v) else str(v)


def cmd_compare(args: argparse.Namespace) -> int:
    keys = (
        [k.strip() for k in args.keys.split(",") if k.strip()] if args.keys else list(DEFAULT_KEYS)
    )
    rows: list[tuple[str, str, dict[str, Any]]] = []
    for d in args.dirs:
        path = Path(d) / "summary.json"
        if Path(d).is_file() and Path(d).name == "summary.json":
            path = Path(d)
        try:
            summary = json.loads(path.read_text(encoding="utf-8"))
            lanes = summary["lanes"]
        except OSError:
            print(f"error: no {path} (run `hri run ... --out {d}` first)")
            return 2
        except (ValueError, KeyError, TypeError):
            print(f"error: {path} is not a summary.json written by `hri run`")
            return 2
        for lane, metrics in lanes.items():
            rows.append((str(d), lane, metrics))
    unknown = [k for k in keys if not any(k in m for _, _, m in rows)]
    if unknown:
        known = sorted(
            {k for _, _, m in rows for k, v in m.items() if not isinstance(v, dict | list)}
        )
        print(f"error: unknown metric {unknown[0]!r}; summary.json has {', '.join(known)}")
        return 2
    w0 = max(len("run"), *(len(r[0]) for r in rows))
    widths = [max(10, len(k)) for k in keys]
    print(
        f"{'run':<{w0}}  {'lane':<7}"
        + "".join(f"  {k:>{w}}" for k, w in zip(keys, widths, strict=True))
    )
    for d, lane, m in rows:
        cells = "".join(f"  {_fmt(m.get(k)):>{w}}" for k, w in zip(keys, widths, strict=True))
        print(f"{d:<{w0}}  {lane:<7}{cells}")
    return 0


def _quiet_pipe(fn: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
    """``hri lab check 2 ... | head`` must not end in a BrokenPipeError traceback."""

    @functools.wraps(fn)
    def run(args: argparse.Namespace) -> int:
        try:
            return fn(args)
        except BrokenPipeError:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
            return 1

    return run


def add_lab_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``lab`` (with ``list``, ``check``, ``compare``) to an argparse subparsers
    object. The handlers are stored as ``fn``; each returns an exit code."""
    lab = subparsers.add_parser(
        "lab",
        help="teaching labs: list them, grade a submission (hri lab check N --file F)",
        description="Teaching labs for Li & Ge (2014) with an autograder (docs/labs/).",
    )
    sub = lab.add_subparsers(
        dest="lab_cmd", required=True, metavar="{list,start,check,batch,pack,compare}"
    )
    ls = sub.add_parser("list", help="the labs, their handouts and starter files")
    ls.set_defaults(fn=_quiet_pipe(cmd_list))
    sa = sub.add_parser("start", help="copy lab N's starter files into a folder of yours")
    sa.add_argument("n", type=int, metavar="N", help="lab number (1-5)")
    sa.add_argument("--dir", default=".", metavar="DIR", help="where (default: this folder)")
    sa.set_defaults(fn=_quiet_pipe(cmd_start))
    ck = sub.add_parser(
        "check",
        help="check a lab: your file with --file (with --pack: graded)",
        description="Run lab N's checks on your file. Without --pack this is a self-check "
        "on public draws (--seed S: practice on a draw you choose); with an instructor "
        "pack it is graded on hidden draws, and without --file it grades the pack's "
        "reference solution. Exit code 0: all pass, 1: some fail, 2: bad input.",
    )
    ck.add_argument("n", type=int, metavar="N", help="lab number (1-5)")
    ck.add_argument("--file", metavar="PATH", help="your solution (lab 5: your recording CSV)")
    ck.add_argument("--duration", type=float, metavar="S", help=DURATION_HELP)
    ck.add_argument("--seed", type=int, metavar="S", help="practice on a draw you choose")
    ck.add_argument("--pack", metavar="DIR", help="an instructor pack: a graded run")
    ck.add_argument("--nonce", metavar="HEX", help="replay a graded run's draws (with --pack)")
    ck.set_defaults(fn=_quiet_pipe(cmd_check))
    bt = sub.add_parser(
        "batch",
        help="instructors: grade a folder of submissions into scores.csv and results.json",
        description="Grade every submission in FOLDER (files, or one sub-folder per "
        "student) with the pack's hidden draws; write OUT/scores.csv, OUT/results.json "
        "and OUT/results/<submission>.json (Gradescope's format).",
    )
    bt.add_argument("n", type=int, metavar="N", help="lab number (1-5)")
    bt.add_argument("folder", metavar="FOLDER", help="the submissions")
    bt.add_argument("--pack", metavar="DIR", required=True, help="the instructor pack")
    bt.add_argument("--out", metavar="OUT", required=True, help="folder for the score table")
    bt.add_argument("--duration", type=float, metavar="S", help=DURATION_HELP)
    bt.add_argument("--nonce", metavar="HEX", help="replay the draws of an earlier batch")
    bt.add_argument("--jobs", type=int, default=2, metavar="J", help="submissions at a time")
    bt.set_defaults(fn=_quiet_pipe(cmd_batch))
    pk = sub.add_parser("pack", help="instructors: create an instructor pack")
    pks = pk.add_subparsers(dest="pack_cmd", required=True, metavar="{init}")
    pi = pks.add_parser("init", help="a new pack folder with a fresh secret")
    pi.add_argument("dir", metavar="DIR", help="the folder to create (keep it private)")
    pi.add_argument("--solutions", metavar="SRC", help="copy reference solutions from SRC")
    pi.set_defaults(fn=_quiet_pipe(cmd_pack_init))
    cp = sub.add_parser(
        "compare",
        help="a table of metrics from the summary.json of several `hri run --out` folders",
    )
    cp.add_argument("dirs", nargs="+", metavar="DIR", help="output folders of hri run")
    cp.add_argument(
        "--keys",
        help=f"comma-separated metrics (default: {','.join(DEFAULT_KEYS)})",
    )
    cp.set_defaults(fn=_quiet_pipe(cmd_compare))
    return lab


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="hri", description="hri lab (python -m hri_labs)")
    sub = p.add_subparsers(dest="cmd", required=True)
    add_lab_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    """``python -m hri_labs ...`` = ``hri lab ...``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        args = parser.parse_args(["lab", *argv])
    except SystemExit as exc:  # argparse: --help (0) or a usage error (2)
        return int(exc.code or 0)
    return int(args.fn(args))
