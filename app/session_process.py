"""The live session in its own process, so that 1 kHz physics never waits for the GUI.

In one process the physics thread shares Python's GIL with viser's serialisation and our
scene and chart updaters; with a browser connected that made ~1.5 % of the ticks more
than 5 ms late (benchmarks/bench_live.py). Here a child process runs
:class:`app.session.LiveSession` and its :class:`app.realtime.PhysicsThread` and nothing
else; the GUI and the API in the parent talk to it through :class:`SessionProcess`, which
has the same interface as ``LiveSession``:

- **commands** (handle, parameters, reset, autoplay, recording) and ``latest()`` go over
  a pipe (a round trip is ~0.1 ms). Errors come back as the same exception types
  (``ConfigError`` with its ``key``, ``HandleBusy``), raised in the caller;
- **telemetry** is read without asking: the lanes' ring buffers and impedance gains live
  in files under ``/dev/shm`` that both processes map, plus a status vector (tick count,
  generation, pacing statistics, heartbeat) the child writes after every tick. A reader
  copies up to ``tick_count`` and skips the oldest ``read_margin`` rows, which the writer
  may be overwriting meanwhile;
- **faults**: if the child dies, the next call restarts it (at rest, with the last known
  parameters), counts it in ``restarts`` and says so in ``message``. If the parent dies,
  the child sees its pipe close and exits.
"""

from __future__ import annotations

import mmap
import os
import pickle
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from multiprocessing.connection import Connection
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from hri_core.errors import ConfigError, HriError, PlantError
from hri_core.telemetry_layout import Layout

from .live_protocol import (
    COMMANDS,
    QUERIES,
    HandleLock,
    LatestSnapshot,
    LiveSessionLike,
    PlayStarted,
    StatsSnapshot,
)
from .live_reader import HandleBusy, LaneSlot, Recording, TelemetryReader

if TYPE_CHECKING:
    from hri_core.plants.base import PlantInfo

    from .live_params import LiveParams, ParamsUpdate
    from .session import LiveSession

# status vector written by the child (float64 slots)
STATUS = (
    "generation",
    "tick_count",
    "t",  # [s] simulated time since the last reset
    "resets",
    "paused",
    "heartbeat",  # [s] time.monotonic() of the last tick (system-wide clock on Linux)
    "ticks",
    "late_ticks",
    "resyncs",
    "max_lateness_s",  # [s]
    "real_time_factor",
    "tick_time_us_median",  # [µs]
    "behind",
)
S = {name: i for i, name in enumerate(STATUS)}
START_TIMEOUT_S = 180.0  # [s] first start after an install compiles the kernels (~15 s)
CALL_TIMEOUT_S = 30.0  # [s] a command that takes longer means the child is stuck
ATTRS_TTL_S = 0.01  # [s]
HEARTBEAT_STALE_S = 1.0  # [s] no tick for this long: physics is not running
# the calls forwarded to the child: the ones app.live_protocol declares (never listed here)
_HOST_READS = frozenset({"attrs", "describe"})  # the host's own answers (see _Host.call)
_READS = QUERIES | _HOST_READS  # calls that leave the cached attributes valid
_ERRORS: dict[str, type[HriError]] = {
    "ConfigError": ConfigError,
    "HandleBusy": HandleBusy,
    "PlantError": PlantError,
    "HriError": HriError,
}


SHM_PREFIX = "hri-live-"


def _sweep_stale() -> None:
    """Remove shared folders left by sessions whose parent process is gone (killed with
    SIGKILL, so neither it nor its child could clean up)."""
    base = Path(_shm_root() or tempfile.gettempdir())
    for d in base.glob(f"{SHM_PREFIX}*"):
        try:
            pid = int((d / "owner").read_text())
        except (OSError, ValueError):
            continue  # not ours, or still being created
        if pid != os.getpid() and not _pid_alive(pid):
            shutil.rmtree(d, ignore_errors=True)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _shm_root() -> str | None:
    """Where the shared files go: RAM-backed /dev/shm when there is one, else the
    temporary directory (the page cache keeps it in memory just the same)."""
    return "/dev/shm" if os.path.isdir("/dev/shm") and os.access("/dev/shm", os.W_OK) else None


class SharedArrays:
    """float64 arrays backed by files in ``root``, mapped by both processes. The child
    creates them (read-write), the parent attaches (read-only). A mapped array stays valid
    after its file is removed (POSIX), so a rebuild can drop the old generation while a
    reader still copies from it."""

    def __init__(self, root: Path) -> None:
        self.root = root

    def path(self, name: str) -> Path:
        return self.root / f"{name}.f64"

    def create(self, name: str, shape: tuple[int, ...]) -> np.ndarray:
        size = int(np.prod(shape)) * 8
        with self.path(name).open("w+b") as fh:
            fh.truncate(max(size, 8))
            mm = mmap.mmap(fh.fileno(), max(size, 8))
        return np.frombuffer(mm, dtype=np.float64, count=int(np.prod(shape))).reshape(shape)

    def attach(self, name: str, shape: tuple[int, ...]) -> np.ndarray:
        with self.path(name).open("rb") as fh:
            mm = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
        return np.frombuffer(mm, dtype=np.float64, count=int(np.prod(shape))).reshape(shape)

    def remove_other_generations(self, generation: int) -> None:
        keep = f"g{generation}-"
        for p in self.root.glob("g*.f64"):
            if not p.name.startswith(keep):
                p.unlink(missing_ok=True)


# ======================================================================================
# the child
# ======================================================================================
class _Host:
    """Runs in the child: the session, its physics thread, and the command loop."""

    def __init__(self, session: LiveSession, arrays: SharedArrays, status: np.ndarray) -> None:
        self.session = session
        self.arrays = arrays
        self.status = status
        self.generation = session.generation
        self.physics: Any = None  # the PhysicsThread, once started

    def publish(self, stats: Any = None) -> None:
        """Write the status vector (after each tick: physics thread; after each command:
        command loop). Rows are written before ``tick_count``, so a reader that stops at
        ``tick_count`` sees complete rows."""
        s, st = self.session, self.status
        with s.lock:
            st[S["generation"]] = s.generation
            st[S["t"]] = s.t
            st[S["resets"]] = s.resets
            st[S["paused"]] = 1.0 if s.paused else 0.0
            st[S["tick_count"]] = s.tick_count
        st[S["heartbeat"]] = time.monotonic()
        if stats is not None:
            st[S["ticks"]] = stats.ticks
            st[S["late_ticks"]] = stats.late_ticks
            st[S["resyncs"]] = stats.resyncs
            st[S["max_lateness_s"]] = stats.max_lateness_s
            st[S["real_time_factor"]] = stats.real_time_factor
            st[S["tick_time_us_median"]] = stats.tick_time_us_median
            st[S["behind"]] = 1.0 if stats.behind else 0.0

    def describe(self) -> dict[str, Any]:
        """What the parent needs to read this generation's telemetry."""
        s = self.session
        with s.lock:
            return {
                "generation": s.generation,
                "robot": s.robot,
                "dt": s.dt,
                "capacity": s.capacity,
                "info": s.info,
                "home": s.home.copy(),
                "slots": dict(s.slots),
                "lane_catalogue": dict(s.lane_catalogue),
                "pid": os.getpid(),
                "lanes": {
                    name: {
                        "layout": lane.layout,
                        "rows": (f"g{s.generation}-{name}-rows", lane.rows.shape),
                        "imp": (f"g{s.generation}-{name}-imp", lane.imp.shape),
                    }
                    for name, lane in s.lanes.items()
                },
            }

    def attrs(self) -> dict[str, Any]:
        s = self.session
        with s.lock:
            rec = s.recording
            return {
                "params": s.params,
                "target_params": s.target_params,
                "message": s.message,
                "recordings": dict(s.recordings),
                "recording": None if rec is None else Recording(rec.id, rec.path, rec.started_wall),
            }

    def call(self, name: str, args: tuple, kwargs: dict) -> Any:
        if name == "describe":
            return self.describe()
        if name == "attrs":
            return self.attrs()
        if name == "reset_stats":
            if self.physics is not None:
                self.physics.reset_stats()
            return None
        if name not in COMMANDS:
            raise HriError(f"unknown command {name!r}")
        result = getattr(self.session, name)(*args, **kwargs)
        if isinstance(result, Recording):  # the rows are in the CSV already
            result = Recording(
                result.id, result.path, result.started_wall, result.samples, result.status
            )
        return result

    def serve(self, conn: Any) -> None:
        while True:
            try:
                rid, name, args, kwargs = conn.recv()
            except (EOFError, OSError):  # the parent has gone
                return
            if name == "stop":
                conn.send((rid, "ok", None))
                return
            try:
                reply = (rid, "ok", self.call(name, args, kwargs))
            except HriError as exc:
                reply = (rid, "err", (type(exc).__name__, str(exc), getattr(exc, "key", None)))
            except Exception as exc:  # a bug: report it, keep serving
                reply = (rid, "err", ("HriError", f"physics process: {exc!r}", None))
            self.publish()
            if self.session.generation != self.generation:
                self.generation = self.session.generation
                self.arrays.remove_other_generations(self.generation)
            conn.send(reply)


def _host_main(
    conn: Any,
    root: str,
    robot: str,
    recordings_dir: str | None,
    scenario_dir: str,
    params: Any,
) -> None:
    """The physics process: build the session, start physics, serve commands."""
    from .realtime import PhysicsThread
    from .session import LiveSession

    arrays = SharedArrays(Path(root))
    status = arrays.create("status", (len(STATUS),))
    try:
        session = LiveSession(
            robot,
            Path(recordings_dir) if recordings_dir else None,
            **({"scenario_dir": Path(scenario_dir)} if scenario_dir else {}),
            alloc=arrays.create,
        )
        if params is not None:  # a restart: the parameters the user had set
            session.update_params(params.model_dump())
        session.tick()  # loads (first run after install: compiles) the kernels
        session.reset()
    except Exception as exc:
        conn.send((0, "err", (type(exc).__name__, f"physics process: {exc}", None)))
        return
    host = _Host(session, arrays, status)
    host.publish()
    physics = PhysicsThread(session, after_tick=host.publish)
    host.physics = physics
    physics.start()
    conn.send((0, "ok", host.describe()))
    try:
        host.serve(conn)
    finally:
        physics.stop()
        session.close()  # a running recording is published (ended early)
        # the parent may be gone (killed): nobody else would remove the shared files.
        # Its own mappings stay valid after the unlink.
        shutil.rmtree(root, ignore_errors=True)


# ======================================================================================
# the parent
# ======================================================================================
class LaneView:
    """The parent's read-only view of one lane: ``layout``, ``rows`` (capacity, width)
    and ``imp`` (ImpedanceParams.gains() layout), both mapped from the child."""

    def __init__(self, layout: Layout, rows: np.ndarray, imp: np.ndarray) -> None:
        self.layout = layout
        self.rows = rows
        self.imp = imp


class SessionProcess(TelemetryReader):
    """:class:`LiveSession`'s interface, with the session in a child process (see the
    module docstring). The constructor starts the child and returns at once;
    :meth:`wait_ready` (called by every method that needs the child) waits for it."""

    read_margin = 500  # [rows] 0.5 s at 1 kHz: copying a window takes a few ms

    def __init__(
        self,
        robot: str = "panda",
        recordings_dir: Path | None = None,
        scenario_dir: Path | None = None,
    ) -> None:
        self.lock = threading.RLock()  # groups reads, as LiveSession.lock does
        self._rpc_lock = threading.RLock()
        self._scenario_dir = scenario_dir  # None: hri_core.scenario.SCENARIO_DIR
        # absolute: the child writes there and this process serves the files
        self.recordings_dir = Path(recordings_dir or Path("runs") / "recordings").resolve()
        self.restarts = 0
        self.last_exit: int | None = None  # exit code of the last child that died
        self._notice = ""
        self._rid = 0
        self._robot = robot
        self._params: LiveParams | None = None  # last known (for a restart)
        self._viz: Any = None
        self._attrs_cache: tuple[float, dict[str, Any]] | None = None
        self._desc: dict[str, Any] = {}
        self._lanes: dict[str, LaneView] = {}
        self._gen = -1
        self._ready = False
        self._stopped = False
        self._spawn()

    # ------------------------------------------------------------------ process
    def _spawn(self) -> None:
        _sweep_stale()
        self._root = Path(tempfile.mkdtemp(prefix=SHM_PREFIX, dir=_shm_root()))
        (self._root / "owner").write_text(str(os.getpid()))
        self._arrays = SharedArrays(self._root)
        # a fresh interpreter (not fork: this process runs threads; not multiprocessing's
        # spawn: that re-imports the caller's __main__), talking over a socket pair
        ours, theirs = socket.socketpair()
        args = (
            str(self._root),
            self._robot,
            str(self.recordings_dir),
            str(self._scenario_dir or ""),
        )
        # -P: the installed package (wheel or editable), never a same-named folder of
        # the working directory; no PYTHONPATH needed
        self._proc = subprocess.Popen(
            [sys.executable, "-P", "-m", "app.session_process", str(theirs.fileno())],
            pass_fds=(theirs.fileno(),),
            stdin=subprocess.PIPE,
        )
        assert self._proc.stdin is not None
        self._proc.stdin.write(pickle.dumps((*args, self._params)))
        self._proc.stdin.close()
        theirs.close()
        self._conn = Connection(ours.detach())
        self._ready = False

    def wait_ready(self, timeout: float = START_TIMEOUT_S) -> None:
        """Block until the child runs (first start after an install compiles ~15 s)."""
        if self._ready:  # the common case, without waiting for a call in flight
            return
        with self._rpc_lock:
            if self._ready:
                return
            if not self._conn.poll(timeout):
                self._kill()
                raise HriError(f"the physics process did not start within {timeout:.0f} s")
            try:
                _rid, kind, value = self._conn.recv()
            except (EOFError, OSError):
                self._kill()
                code = self._proc.returncode
                raise HriError(f"the physics process exited while starting (code {code})") from None
            if kind == "err":
                self._kill()
                raise _rebuild_error(value)
            self._status = self._arrays.attach("status", (len(STATUS),))
            self._ready = True
            self._adopt(value)

    def _kill(self) -> None:
        if self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(3.0)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait(3.0)
        self._conn.close()
        shutil.rmtree(self._root, ignore_errors=True)

    def _restart(self) -> None:
        """The child died: start a new one at rest with the last known parameters."""
        try:
            self._proc.wait(1.0)
        except subprocess.TimeoutExpired:
            pass
        self.last_exit = self._proc.returncode
        self._kill()
        self.restarts += 1
        self._notice = (
            f"the physics process stopped (exit code {self.last_exit}) and was restarted at rest"
        )
        self._spawn()
        self.wait_ready()

    def stop(self, timeout: float = 3.0) -> None:
        """Stop the child and remove the shared files."""
        with self._rpc_lock:
            if self._stopped:
                return
            self._stopped = True
            try:
                if self._ready and self._proc.poll() is None:
                    self._send("stop", (), {}, timeout)
                    self._proc.wait(timeout)
            except (HriError, OSError, EOFError, subprocess.TimeoutExpired):
                pass
            self._kill()

    @property
    def scenario_dir(self) -> Path:
        if self._scenario_dir is None:
            from hri_core.scenario import SCENARIO_DIR  # loaded after the child started

            return SCENARIO_DIR
        return Path(self._scenario_dir)

    @property
    def pid(self) -> int | None:
        return self._proc.pid

    def alive(self) -> bool:
        """The child runs and its physics thread ticked within HEARTBEAT_STALE_S."""
        if not (self._ready and self._proc.poll() is None):
            return False
        return time.monotonic() - float(self._status[S["heartbeat"]]) < HEARTBEAT_STALE_S

    # ------------------------------------------------------------------ calls
    def _send(self, name: str, args: tuple, kwargs: dict, timeout: float) -> Any:
        self._rid += 1
        rid = self._rid
        self._conn.send((rid, name, args, kwargs))
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0 or not self._conn.poll(left):
                raise HriError(f"the physics process did not answer {name!r} within {timeout} s")
            got, kind, value = self._conn.recv()
            if got != rid:  # the late answer to a call that timed out
                continue
            if kind == "err":
                raise _rebuild_error(value)
            return value

    def _call(self, name: str, *args: Any, **kwargs: Any) -> Any:
        if name not in _READS:
            self._attrs_cache = None
        if self._stopped:
            raise HriError("the live session was stopped")
        with self._rpc_lock:
            self.wait_ready()
            for attempt in (0, 1):
                try:
                    return self._send(name, args, kwargs, CALL_TIMEOUT_S)
                except (EOFError, BrokenPipeError, ConnectionResetError, OSError):
                    if attempt:
                        raise HriError(
                            f"the physics process stopped again during {name!r}"
                        ) from None
                    self._restart()
        raise AssertionError("unreachable")

    # ------------------------------------------------------------------ generation
    def _adopt(self, desc: dict[str, Any]) -> None:
        lanes = {
            name: LaneView(
                d["layout"],
                self._arrays.attach(*d["rows"]),
                self._arrays.attach(*d["imp"]),
            )
            for name, d in desc["lanes"].items()
        }
        self._desc, self._lanes, self._gen = desc, lanes, desc["generation"]
        self._robot = desc["robot"]

    def _current(self) -> dict[str, Any]:
        self.wait_ready()
        if int(self._status[S["generation"]]) != self._gen:
            with self._rpc_lock:
                if int(self._status[S["generation"]]) != self._gen:
                    self._adopt(self._call("describe"))
        return self._desc

    @property
    def lanes(self) -> dict[str, LaneView]:  # type: ignore[override]  # read-only here
        self._current()
        return self._lanes

    @property
    def generation(self) -> int:
        return self._current()["generation"]

    @property
    def robot(self) -> str:
        return self._current()["robot"]

    @property
    def dt(self) -> float:  # type: ignore[override]
        return self._current()["dt"]

    @property
    def capacity(self) -> int:  # type: ignore[override]
        return self._current()["capacity"]

    @property
    def info(self) -> PlantInfo:
        return self._current()["info"]

    @property
    def home(self) -> np.ndarray:
        return self._current()["home"]

    @property
    def slots(self) -> dict[str, LaneSlot]:
        return self._current()["slots"]

    @property
    def lane_catalogue(self) -> dict[str, LaneSlot]:
        return self._current()["lane_catalogue"]

    # ------------------------------------------------------------------ status vector
    def _stat(self, name: str) -> float:
        self.wait_ready()
        return float(self._status[S[name]])

    @property
    def tick_count(self) -> int:  # type: ignore[override]
        return int(self._stat("tick_count"))

    @property
    def t(self) -> float:
        return self._stat("t")

    @property
    def resets(self) -> int:
        return int(self._stat("resets"))

    @property
    def paused(self) -> bool:
        return self._stat("paused") != 0.0

    def stats(self) -> StatsSnapshot:
        """The child's pacing statistics (as ``PhysicsThread.stats.as_dict``) plus the
        process's pid, liveness and restarts."""
        from .realtime import RealtimeStats

        self.wait_ready()
        st = self._status
        rs = RealtimeStats(
            ticks=int(st[S["ticks"]]),
            late_ticks=int(st[S["late_ticks"]]),
            resyncs=int(st[S["resyncs"]]),
            max_lateness_s=float(st[S["max_lateness_s"]]),
            real_time_factor=float(st[S["real_time_factor"]]),
            tick_time_us_median=float(st[S["tick_time_us_median"]]),
            behind=bool(st[S["behind"]]),
        )
        out: StatsSnapshot = {
            **rs.as_dict(),
            "heartbeat_s": float(st[S["heartbeat"]]),  # child's time.monotonic() at its last tick
            "process": "separate",
            "pid": self.pid,
            "alive": self.alive(),
            "restarts": self.restarts,
        }
        return out

    def reset_stats(self) -> None:
        """Restart the pacing statistics (benchmarks measure from here)."""
        self._call("reset_stats")

    # ------------------------------------------------------------------ attributes
    def _attrs(self) -> dict[str, Any]:
        """params, target_params, message, recordings, recording: one call serves the
        reads of one GUI refresh (cached ATTRS_TTL_S; any command clears it)."""
        now = time.monotonic()
        cached = self._attrs_cache
        if cached is not None and now - cached[0] < ATTRS_TTL_S:
            return cached[1]
        a = self._call("attrs")
        self._params = a["target_params"]
        self._attrs_cache = (now, a)
        return a

    @property
    def params(self) -> LiveParams:
        return self._attrs()["params"]

    @property
    def target_params(self) -> LiveParams:
        return self._attrs()["target_params"]

    @property
    def message(self) -> str:
        msg = self._attrs()["message"]
        return f"{self._notice}; {msg}" if self._notice and msg else self._notice or msg

    @property
    def recordings(self) -> dict[str, Path]:
        return self._attrs()["recordings"]

    @property
    def recording(self) -> Recording | None:
        return self._attrs()["recording"]

    def viz_model(self) -> Any:
        """A MuJoCo model of the Panda built here, for drawing (same URDF as the child's)."""
        if self._viz is None:
            from hri_core.plants.panda import build_mujoco_model

            self._viz = build_mujoco_model()
        return self._viz

    # ------------------------------------------------------------------ commands
    # The calls of app.live_protocol.LiveQueries / LiveCommands, forwarded to the child.
    def set_handle(
        self, x_Hd: Any, source: str = "api", hold: bool | None = None, owner: str | None = None
    ) -> np.ndarray:
        return self._call("set_handle", x_Hd, source=source, hold=hold, owner=owner)

    def release_handle(self, owner: str) -> bool:
        return self._call("release_handle", owner)

    def handle_lock(self) -> HandleLock:
        return self._call("handle_lock")

    def pause(self) -> None:
        self._call("pause")

    def resume(self) -> None:
        self._call("resume")

    def reset(self) -> None:
        self._notice = ""
        self._call("reset")

    def update_params(self, update: ParamsUpdate | dict[str, Any]) -> LiveParams:
        new: LiveParams = self._call("update_params", update)
        self._params = new
        return new

    def scenario_names(self) -> list[str]:
        return self._call("scenario_names")

    def play_scenario(self, name: str) -> PlayStarted:
        return self._call("play_scenario", name)

    def start_recording(self) -> str:
        return self._call("start_recording")

    def stop_recording(self) -> Recording:
        return self._call("stop_recording")

    def latest(self) -> LatestSnapshot:
        return self._call("latest")

    def ramping(self) -> list[str]:
        return self._call("ramping")


if TYPE_CHECKING:  # mypy checks that both sessions implement the one interface
    _in_process: type[LiveSessionLike] = LiveSession
    _in_child: type[LiveSessionLike] = SessionProcess


def _rebuild_error(value: tuple[str, str, str | None]) -> HriError:
    """The child's exception as the same type here, message and ``key`` kept."""
    name, msg, key = value
    cls = _ERRORS.get(name, HriError)
    exc = cls.__new__(cls)
    Exception.__init__(exc, msg)
    exc.key = key  # type: ignore[attr-defined]
    return exc


def main() -> None:
    """``python -m app.session_process FD``: the child's entry (started by
    :class:`SessionProcess`; arguments pickled on stdin, commands on socket ``FD``)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    root, robot, recordings_dir, scenario_dir, params = pickle.loads(sys.stdin.buffer.read())
    conn = Connection(int(sys.argv[1]))
    _host_main(conn, root, robot, recordings_dir, scenario_dir, params)


if __name__ == "__main__":
    main()
