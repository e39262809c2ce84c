"""A live session without the browser: start it, script the handle, read snapshots, stop.

    python examples/03_live_session.py [--robot wrist|panda] [--hold SECONDS]

This is what ``hri serve`` runs behind the 3D view and the REST API, in this process: a
:class:`app.session.LiveSession` (two lanes, "fixed" and "intent", fed the same human
target x_Hd) stepped at 1 kHz of wall time by an :class:`app.realtime.PhysicsThread`.
The script moves the handle (where the simulated person wants the hand to go) out and
back, and reads the typed snapshots of :mod:`app.live_protocol` on the way. ``drive``
is written against the Protocol, so a :class:`app.session_process.SessionProcess` (the
same session in a physics process of its own) would do as well.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from app.live_protocol import LiveSessionLike
from app.realtime import PhysicsThread
from app.session import LiveSession

STEP = {"wrist": np.array([0.5]), "panda": np.array([0.10, 0.0, 0.0])}  # [rad] / [m]


def drive(session: LiveSessionLike, step: np.ndarray, hold_s: float) -> None:
    """Handle out by ``step``, then back home; print both lanes after each move."""
    home = np.asarray(session.home, dtype=float)
    unit_x, unit_f = session.info.position_unit, session.info.force_unit
    for label, target in (("out", home + step), ("back", home)):
        session.set_handle(target, source="example")
        time.sleep(hold_s)
        lat = session.latest()  # a LatestSnapshot: plain, JSON-able data
        print(f"t = {lat['t']:5.2f} s, handle {label}: x_Hd = {_fmt(lat['x_Hd'])} {unit_x}")
        for name, rec in lat["lanes"].items():
            flags = ", ".join(rec["flag_names"]) or "ok"
            print(
                f"  {name:>6}: x = {_fmt(rec['x'])} {unit_x}, "
                f"f = {_fmt(rec['f'])} {unit_f}, flags: {flags}"
            )
    for name, m in session.running_metrics().items():  # over the telemetry window
        if m:
            print(
                f"  {name:>6} so far: RMS f {m['rms_force']:.3g} {unit_f}, "
                f"human work {m['human_work']:.3g} J"
            )


def _fmt(values: Sequence[float | None]) -> str:
    return "[" + ", ".join("nan" if v is None else f"{v:+.3f}" for v in values) + "]"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robot", choices=("wrist", "panda"), default="wrist")
    ap.add_argument("--hold", type=float, default=1.5, help="[s] wall time after each move")
    args = ap.parse_args(argv)

    with tempfile.TemporaryDirectory() as tmp:  # recordings would go here; none are made
        session = LiveSession(args.robot, recordings_dir=Path(tmp))
        session.tick()  # the first step loads (after an install: compiles) the kernels
        session.reset()
        physics = PhysicsThread(session)
        physics.start()
        try:
            drive(session, STEP[args.robot], args.hold)
        finally:
            physics.stop()
            session.close()
        st = physics.stats.as_dict()  # PacingStats
        print(
            f"physics: {st['ticks']} ticks, real-time factor {st['real_time_factor']:.2f}, "
            f"late {100 * st['late_fraction']:.2f} %, tick {st['tick_time_us_median']:.0f} µs"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
