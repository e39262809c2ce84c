"""Lab 5: a recorded human in the loop. ``hri lab check 5 --file REC.csv`` validates a
recording (header, numbers, strictly increasing time, at least 3 s, no long gaps,
plausible speeds, a real movement, inside the robot's workspace) and replays it headless
on both lanes, checking that both ran and that the outputs (summary.json,
telemetry.csv, figures) were written.
"""

from __future__ import annotations

import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from hri_core.errors import ConfigError
from hri_core.scenario import replay_scenario

from ..common import base_data, fmt
from ..context import Check, Context
from ..errors import CheckFailed
from ..recording import RecordingData, RecordingError, read_recording

MIN_LENGTH = 3.0  # [s]
MAX_GAP = 0.25  # [s]
MAX_SPEED = {"panda": 2.0, "wrist": 15.0}  # [m/s], [rad/s] a hand, not a teleport
MIN_MOVE = {"panda": 0.02, "wrist": 0.05}  # [m], [rad]
MAX_JITTER = {"panda": 0.002, "wrist": 0.01}  # [m], [rad] one sample beyond MAX_SPEED·Δt
MAX_START = {"panda": 0.05, "wrist": 0.1}  # [m], [rad] from the handle's start
UNIT = {"panda": "m", "wrist": "rad"}
DEFAULT_REPLAY = 10.0  # [s] replayed when --duration is not given
REPLAY_HINT = (
    "the file passed the format checks above but the replay reads it differently: keep to "
    "the exact header of hri serve's Record button and plain comma-separated numbers"
)


def _rec(ctx: Context) -> RecordingData:
    if "rec" not in ctx.state:
        try:
            ctx.state["rec"] = read_recording(ctx.path)
        except RecordingError as exc:
            raise CheckFailed(str(exc), exc.hint) from None
    rec: RecordingData = ctx.state["rec"]
    return rec


def check_format(ctx: Context) -> str:
    rec = _rec(ctx)
    return f"{rec.robot} recording: {rec.t.size} rows of {','.join(rec.header)}"


def check_time(ctx: Context) -> str:
    rec = _rec(ctx)
    dt = np.diff(rec.t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        i = int(bad[0])
        raise CheckFailed(
            f"time does not increase at line {i + 3}: t = {rec.t[i]:.6g} s, then "
            f"{rec.t[i + 1]:.6g} s",
            "t must be strictly increasing (did you paste two recordings together, or sort "
            "the rows by another column?)",
        )
    gap = float(dt.max())
    if gap > MAX_GAP:
        i = int(np.argmax(dt))
        raise CheckFailed(
            f"a gap of {gap:.3g} s without samples after t = {rec.t[i]:.4g} s",
            f"samples must come at least every {MAX_GAP:g} s; the replay would draw a "
            "straight line through the gap",
        )
    return f"t strictly increasing, median step {1000 * float(np.median(dt)):.3g} ms"


def check_length(ctx: Context) -> str:
    rec = _rec(ctx)
    length = float(rec.t[-1] - rec.t[0])
    if length < MIN_LENGTH:
        raise CheckFailed(
            f"the recording is {length:.3g} s long",
            f"record at least {MIN_LENGTH:g} s: a reach, a hold and a return take ~5 s",
        )
    return f"{length:.3g} s long"


def check_motion(ctx: Context) -> str:
    rec = _rec(ctx)
    u = UNIT[rec.robot]
    steps = np.linalg.norm(np.diff(rec.x, axis=0), axis=1)
    allowed = MAX_SPEED[rec.robot] * np.diff(rec.t) + MAX_JITTER[rec.robot]
    if steps.size and np.any(steps > allowed):
        i = int(np.argmax(steps - allowed))
        raise CheckFailed(
            f"the target jumps {fmt(steps[i])} {u} in one sample at t = {rec.t[i + 1]:.4g} s "
            f"(line {i + 3}; at most {fmt(allowed[i])} {u} in {fmt(rec.t[i + 1] - rec.t[i])} s)",
            f"a hand moves at most ~{MAX_SPEED[rec.robot]:g} {u}/s, so consecutive samples lie "
            "close together; a jump means rows were cut out or two recordings were joined. "
            "The robot would be yanked toward the new target in one millisecond",
        )
    # speed over windows of >= 20 ms (a 1 kHz recording would amplify rounding noise)
    step = max(1, round(0.02 / max(float(np.median(np.diff(rec.t))), 1e-6)))
    dx = np.linalg.norm(rec.x[step:] - rec.x[:-step], axis=1)
    dt = rec.t[step:] - rec.t[:-step]
    speed = float(np.max(dx / dt)) if dx.size else 0.0
    if speed > MAX_SPEED[rec.robot]:
        i = int(np.argmax(dx / dt))
        raise CheckFailed(
            f"the target moves at {fmt(speed)} {u}/s near t = {rec.t[i]:.3g} s",
            f"no hand moves faster than ~{MAX_SPEED[rec.robot]:g} {u}/s; a jump usually "
            "means two recordings were joined or a unit is wrong (mm instead of m?)",
        )
    moved = float(np.max(np.linalg.norm(rec.x - rec.x[0], axis=1)))
    if moved < MIN_MOVE[rec.robot]:
        raise CheckFailed(
            f"the target never moves more than {fmt(moved)} {u} from where it started",
            f"drag the handle (or PUT /api/handle) at least {MIN_MOVE[rec.robot]:g} {u} "
            "while recording",
        )
    return f"moves up to {fmt(moved)} {u} from the start, at most {fmt(speed)} {u}/s"


def check_start(ctx: Context) -> str:
    rec = _rec(ctx)
    from hri_core.run import build_lanes

    try:
        sc = replay_scenario(ctx.path, overrides=["duration=0.01"])
    except (ConfigError, ValueError) as exc:
        raise CheckFailed(f"the replay cannot read this recording: {exc}", REPLAY_HINT) from None
    x0 = np.asarray(build_lanes(sc, 1)["fixed"].x0, float)
    gap = float(np.linalg.norm(rec.x[0] - x0))
    u = UNIT[rec.robot]
    if gap > MAX_START[rec.robot]:
        raise CheckFailed(
            f"the recording starts {fmt(gap)} {u} from the handle (first target "
            f"{np.round(rec.x[0], 3).tolist()}, handle at {np.round(x0, 3).tolist()})",
            f"start recording with the hand on the handle, where the robot rests (within "
            f"{MAX_START[rec.robot]:g} {u}): a first target far away is a spring stretched "
            "at t = 0, a huge force in the first millisecond",
        )
    return f"starts {fmt(gap)} {u} from the handle"


def check_workspace(ctx: Context) -> str:
    rec = _rec(ctx)
    if rec.robot == "wrist":
        lim = 2.5  # [rad] WristParams.q_limit
        out = np.mean(np.abs(rec.x[:, 0]) > lim)
        if out > 0.01:
            raise CheckFailed(
                f"{100 * out:.1f} % of the samples lie beyond the wrist's ±{lim:g} rad",
                "the wrist joint cannot go there; the replay would press against its limit",
            )
        return f"within the wrist's ±{lim:g} rad"
    saf = base_data("panda_reach.toml")["safety"]
    lo, hi = np.asarray(saf["workspace_min"]), np.asarray(saf["workspace_max"])
    inside = np.all((rec.x >= lo) & (rec.x <= hi), axis=1)
    if np.mean(~inside) > 0.01:
        i = int(np.flatnonzero(~inside)[0])
        raise CheckFailed(
            f"{100 * np.mean(~inside):.1f} % of the samples lie outside the Panda's "
            f"workspace box {lo.tolist()}..{hi.tolist()} m (first at t = {rec.t[i]:.3g} s: "
            f"{np.round(rec.x[i], 3).tolist()})",
            "positions are in metres in the robot's base frame (the handle starts near "
            "[0.31, 0, 0.49]); the safety layer clamps targets outside the box",
        )
    return "inside the Panda's workspace box"


def check_replay(ctx: Context) -> str:
    rec = _rec(ctx)
    length = float(rec.t[-1] - rec.t[0])
    replay = min(length, ctx.duration if ctx.duration_explicit else DEFAULT_REPLAY)
    with tempfile.TemporaryDirectory(prefix="hri_lab5_") as tmp:
        from hri_core.run import run_scenario

        try:
            sc = replay_scenario(ctx.path, overrides=[f"duration={replay!r}"])
        except (ConfigError, ValueError) as exc:
            raise CheckFailed(
                f"the replay cannot read this recording: {exc}", REPLAY_HINT
            ) from None
        res = run_scenario(sc)
        summary = res.write(Path(tmp))
        files = ["summary.json", "telemetry.csv", *summary.get("figures", [])]
        missing = [
            f for f in files if not (Path(tmp) / f).is_file() or (Path(tmp) / f).stat().st_size == 0
        ]
        if missing or len(summary.get("figures", [])) < 2:
            raise CheckFailed(
                f"the replay wrote no {', '.join(missing) or 'figures'}",
                "this is a grader or installation problem (matplotlib?); tell your instructor",
            )
    lanes = summary["lanes"]
    for name in ("fixed", "intent"):
        m = lanes.get(name)
        steps = round(replay / sc.dt)
        if m is None or m["steps"] < steps - 1:
            raise CheckFailed(f"the {name} lane did not run all {steps} steps", "see the flags")
        tel = res.lanes[name]
        if not np.all(np.isfinite(tel["x"])) or m["sim_warnings"] or m.get("recoveries"):
            raise CheckFailed(
                f"the {name} lane left the simulation's safe range (flags {m['flags']})",
                "a target far outside the workspace or a jump can do this; check the "
                "speed and workspace checks above",
            )
    ratio = summary["ratios"].get("rms_force_intent_over_fixed")
    return (
        f"replayed {replay:.3g} s on both lanes; summary.json, telemetry.csv and "
        f"{len(summary['figures'])} figures written; RMS force intent/fixed = "
        f"{fmt(ratio) if ratio is not None else '—'}"
    )


FORMAT = "header and numbers"
TIME = "time strictly increasing, no long gaps"
WORKSPACE = "inside the robot's workspace"
START = "starts at the handle"
MOTION = "plausible speeds, no jumps, a real movement"
CHECKS = [
    Check(FORMAT, check_format),
    Check(TIME, check_time, (FORMAT,)),
    Check(f"at least {MIN_LENGTH:g} s long", check_length, (FORMAT,)),
    Check(MOTION, check_motion, (TIME,)),
    Check(WORKSPACE, check_workspace, (FORMAT,)),
    Check(START, check_start, (FORMAT,)),
    Check(
        "replay headless: both lanes ran, outputs written",
        check_replay,
        (TIME, WORKSPACE, START, MOTION),
    ),
]
CHECKS = [replace(c, drawn=False) for c in CHECKS]  # a recording has no hidden draws
