"""The typed interface of a live session, and the snapshots it hands out.

Two classes implement it: :class:`app.session.LiveSession` (the session in this
process) and :class:`app.session_process.SessionProcess` (the same session in a physics
process of its own). Everything above them (the REST layer, the GUI, the 3D view, the
classroom) is written against :class:`LiveSessionLike` only, so either can be plugged in.

- :class:`LiveQueries` and :class:`LiveCommands` are the calls that reach the session
  itself. ``SessionProcess`` forwards exactly these over its pipe: its command list
  (:data:`COMMANDS`) is read from the two Protocols, never written out a second time.
  Queries change nothing (a cached read may stay valid across them); commands may.
- The snapshots (:class:`LatestSnapshot`, :class:`HandleLock`, :class:`PlayStarted`,
  :class:`PacingStats`, :class:`StatsSnapshot`) are TypedDicts: plain dicts at run time
  (so they pickle over the pipe and serialise to the same JSON as before), checked by
  mypy wherever they cross a module boundary.

Imports nothing heavy at run time (``hri serve`` imports this before its physics process
has started).
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from contextlib import AbstractContextManager
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, TypedDict

import numpy as np

if TYPE_CHECKING:
    from hri_core.plants.base import PlantInfo
    from hri_core.telemetry import LaneTelemetry
    from hri_core.telemetry_layout import Layout

    from .live_params import LiveParams, ParamsUpdate
    from .live_reader import LaneSlot, Recording

# One lane's newest telemetry record: a key per field of
# :data:`hri_core.telemetry_layout.FIELD_NAMES` (a list of floats, ``None`` where not
# finite) plus ``"flag_names"`` (list of str, :func:`hri_core.safety.flag_names`). The
# field names are defined once, in the layout, hence a plain mapping here.
LaneRecord = dict[str, Any]


class Units(TypedDict):
    force: str  # "N·m" (rotational human axis) or "N"
    position: str  # "rad" or "m"


class _LatestRequired(TypedDict):
    t: float  # [s] simulated time since the last reset
    tick: int  # ticks since the last reset
    robot: str  # "panda" or "wrist"
    paused: bool
    handle: list[float]  # where the person wants the hand to go
    x_Hd: list[float]  # the smoothed intention fed to both lanes
    holding: bool  # a client holds the handle (drag in progress)
    handle_owner: str | None
    stale_input: bool  # the holder went silent (the simulated human lets go)
    human_presence: float  # [0, 1] how much the simulated human holds on
    handle_source: str  # "none", "browser", "api", "autoplay", ...
    home: list[float]  # the start position
    units: Units
    autoplay: str | None  # the scenario being played
    recording: str | None  # the id of the running recording
    # the lane each arm runs, by slot ("fixed": left, "intent": right): LaneSlot.as_dict
    slots: dict[str, dict[str, str]]
    lanes: dict[str, LaneRecord]  # by slot; empty before the first tick


# (total=False rather than NotRequired: the keys are then right at run time too, where
# this module's postponed annotations are never evaluated)
class LatestSnapshot(_LatestRequired, total=False):
    """``latest()``: the session's state and the newest record of each lane. SI units;
    positions in the plant's frame. ``warnings`` from the first tick on."""

    warnings: list[str]  # oscillation / windup, over the last second


class StateDocument(LatestSnapshot):
    """``GET /api/state`` and the WebSocket messages: :class:`LatestSnapshot` plus the
    running metrics per lane and the session's message (app.snapshot)."""

    metrics: dict[str, dict[str, float]]
    message: str


class HandleLock(TypedDict):
    owner: str | None  # the client driving the handle
    holding: bool


class PlayStarted(TypedDict):
    scenario: str
    robot: str
    duration_s: float  # [s]


class PacingStats(TypedDict):
    """:meth:`app.realtime.RealtimeStats.as_dict`: the physics thread's pacing."""

    ticks: int
    late_ticks: int
    late_fraction: float
    resyncs: int
    max_lateness_ms: float  # [ms]
    real_time_factor: float
    tick_time_us_median: float  # [µs]
    behind: bool


class _StatsRequired(PacingStats):
    process: str  # "same" (a thread of this process) or "separate"


class StatsSnapshot(_StatsRequired, total=False):
    """``stats()`` of a running demo: the pacing plus where the physics runs (the other
    keys: a physics process of its own only)."""

    heartbeat_s: float  # [s] the child's time.monotonic() at its last tick
    pid: int | None
    alive: bool
    restarts: int


class LaneRows(Protocol):
    """What a reader sees of one lane: its layout, its ring buffer of telemetry rows
    ``(capacity, layout.width)`` and its impedance gains (ImpedanceParams.gains())."""

    @property
    def layout(self) -> Layout: ...
    @property
    def rows(self) -> np.ndarray: ...
    @property
    def imp(self) -> np.ndarray: ...


class LiveQueries(Protocol):
    """Reads answered by the session itself (forwarded to the physics process)."""

    def latest(self) -> LatestSnapshot: ...
    def handle_lock(self) -> HandleLock: ...
    def ramping(self) -> list[str]: ...
    def scenario_names(self) -> list[str]: ...


class LiveCommands(Protocol):
    """Calls that change the session (forwarded to the physics process). Bad values raise
    :class:`hri_core.errors.ConfigError` naming the key, and change nothing."""

    def set_handle(
        self, x_Hd: Any, source: str = "api", hold: bool | None = None, owner: str | None = None
    ) -> np.ndarray: ...
    def release_handle(self, owner: str) -> bool: ...
    def pause(self) -> None: ...
    def resume(self) -> None: ...
    def reset(self) -> None: ...
    def update_params(self, update: ParamsUpdate | dict[str, Any]) -> LiveParams: ...
    def play_scenario(self, name: str) -> PlayStarted: ...
    def start_recording(self) -> str: ...
    def stop_recording(self) -> Recording: ...


class LiveSessionLike(LiveQueries, LiveCommands, Protocol):
    """A live session as its users see it: the calls above plus read-only state. Both
    :class:`app.session.LiveSession` and :class:`app.session_process.SessionProcess`
    satisfy it (mypy checks it; see the end of app/session_process.py)."""

    @property
    def lock(self) -> AbstractContextManager[Any]: ...  # groups reads that belong together
    @property
    def lanes(self) -> Mapping[str, LaneRows]: ...  # by slot: "fixed" (left), "intent" (right)
    @property
    def slots(self) -> dict[str, LaneSlot]: ...  # the lane each slot runs
    @property
    def lane_catalogue(self) -> dict[str, LaneSlot]: ...  # the lanes a slot may run
    @property
    def generation(self) -> int: ...  # counts the (re)builds of the lanes
    @property
    def robot(self) -> str: ...
    @property
    def dt(self) -> float: ...  # [s]
    @property
    def capacity(self) -> int: ...  # [rows] of each ring buffer
    @property
    def info(self) -> PlantInfo: ...
    @property
    def home(self) -> np.ndarray: ...
    @property
    def tick_count(self) -> int: ...
    @property
    def t(self) -> float: ...  # [s]
    @property
    def resets(self) -> int: ...
    @property
    def paused(self) -> bool: ...
    @property
    def params(self) -> LiveParams: ...  # what runs now (mid-ramp values)
    @property
    def target_params(self) -> LiveParams: ...  # what the ramps lead to
    @property
    def message(self) -> str: ...
    @property
    def recordings(self) -> dict[str, Path]: ...
    @property
    def recording(self) -> Recording | None: ...
    @property
    def recordings_dir(self) -> Path: ...
    @property
    def scenario_dir(self) -> Path: ...

    def wait_ready(self) -> None: ...
    def viz_model(self) -> Any: ...  # the mujoco.MjModel the 3D view draws from
    def telemetry(self, seconds: float = ...) -> dict[str, LaneTelemetry]: ...
    def running_metrics(self, seconds: float = ...) -> dict[str, dict[str, Any]]: ...


def protocol_methods(proto: type) -> frozenset[str]:
    """The public methods a Protocol class declares itself (not inherited ones)."""
    return frozenset(
        name
        for name, value in vars(proto).items()
        if inspect.isfunction(value) and not name.startswith("_")
    )


QUERIES = protocol_methods(LiveQueries)
COMMANDS = QUERIES | protocol_methods(LiveCommands)
