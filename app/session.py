"""The live session behind the browser demo and the REST API.

Two arms on the selected robot, each running a lane of the robot's base scenario (the
user picks them; the slots are called "fixed" for the left arm and "intent" for the
right, whatever they run: ``latest()["slots"]``), fed the same human target x_Hd: the
browser handle, a REST client, or the autoplay of a scenario. Telemetry goes to a ring
buffer per lane; everything the GUI, the 3D scene and the API show is read from it.

Threads: the physics thread calls :meth:`LiveSession.tick` at 1 kHz; GUI callbacks, REST
handlers and the scene/plot updaters call the other methods. One lock serialises them;
each critical section is short (a tick is ~40 µs).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from hri_core.errors import ConfigError
from hri_core.impedance import ImpedanceParams
from hri_core.lane import Lane
from hri_core.metrics import OSCILLATION_HOLD_S, LiveWindow, live_warnings
from hri_core.plants.base import PlantInfo
from hri_core.run import axis_names
from hri_core.safety import FLAG_OVERSPEED, FLAG_STALE_INPUT, flag_names
from hri_core.scenario import SCENARIO_DIR, Scenario, load_scenario, load_scenario_data
from hri_core.telemetry_layout import F_FLAGS

from .live_params import (
    CONTINUOUS,
    LIVE_DELAYED_FRACTION,
    STRUCTURAL,
    TEACHING_REFERENCE_SPEED,
    TEACHING_SPEED,
    LiveParams,
    ParamsUpdate,
)
from .live_protocol import HandleLock, LaneRecord, LatestSnapshot, PlayStarted
from .live_reader import WINDOW_S, HandleBusy, LaneSlot, Recording, TelemetryReader
from .recording_store import COMPLETE, ENDED_EARLY, RecordingJournal, new_id, recover_journals

BASE_SCENARIO = {"panda": "panda_reach.toml", "wrist": "paper_time_varying.toml"}
# The handle is where the person wants the hand to go; the intention x_Hd that drives the
# limb model follows it as a critically damped 2nd-order response, a stand-in for the
# smooth trajectory the CNS plans toward a goal (Flash & Hogan 1985): a mouse jump or a
# REST step is not a physical hand motion. ω_n [rad/s]: 90 % of a step in ~0.5 s.
INTENT_OMEGA = 8.0
# A client that holds the handle (a drag in progress, or a REST client that said
# "hold") and then goes silent for longer than this has lost contact: the simulated
# human lets go (the limb's force fades to zero over FADE_S) until input resumes, and
# fades back in the same way (no jump). Franka's controller stops after 20 ms without
# packets; a browser drag sends ~30-60 updates/s.
HANDLE_TIMEOUT_S = 0.5
FADE_S = 0.3
# [s] an overspeed warning stays on screen this long after the arm's last overspeed step:
# it is over in well under a second (docs/design.md, "Teaching mode"), too short to read
OVERSPEED_SHOWN_S = 10.0
HOLD_RELEASE_S = 2.0  # [s] a holder silent this long has gone (disconnect): lock released


def params_from_scenario(robot: str, sc: Scenario) -> LiveParams:
    s = sc.spec
    est = sc.build_lane_configs()["intent"].estimator
    return LiveParams(
        M_H=max(s.limb.M_H) if s.limb.M_H else 0.0,
        delay=s.limb.delay,
        robot=robot,
        G_H=s.limb.G_H[0],
        C_H=s.limb.C_H[0],
        M_d=s.impedance.M_d[0],
        C_d=s.impedance.C_d[0],
        G_d=s.impedance.G_d[0],
        alpha=est.alpha,
        p=est.p,
        dead_zone=est.dead_zone,
        inner_loop=s.controller.kind,
    )


class LiveSession(TelemetryReader):
    """See module docstring. Units SI; positions of the human axes in the plant's frame.

    ``alloc(name, shape)`` places the lanes' telemetry rows and impedance gains (see
    :class:`hri_core.lane.Lane`); ``name`` is ``"g<generation>-<lane>-<what>"``, and
    ``generation`` counts the (re)builds of the lanes."""

    def __init__(
        self,
        robot: str = "panda",
        recordings_dir: Path | None = None,
        scenario_dir: Path = SCENARIO_DIR,
        alloc: Callable[[str, tuple[int, ...]], np.ndarray] | None = None,
    ) -> None:
        self.lock = threading.RLock()
        self._alloc = alloc
        self.generation = 0
        self.scenario_dir = scenario_dir
        self.recordings_dir = recordings_dir or Path("runs") / "recordings"
        self.paused = False
        self.tick_count = 0
        self.t = 0.0  # [s] simulated time since the last reset
        self.autoplay: dict[str, Any] | None = None
        self.recording: Recording | None = None
        self.recordings: dict[str, Path] = {}
        self.handle_source = "none"
        self.last_handle_wall = time.monotonic()
        self.holding = False  # a client is holding the handle (see HANDLE_TIMEOUT_S)
        self.handle_owner: str | None = None  # the client that drives (one at a time)
        self.resets = 0  # cheap resets so far (views watch it to restart their windows)
        self.presence = 1.0  # [0, 1] how much the simulated human is holding on
        self.stale = False
        self.message = ""
        self._build(robot, None)
        # recordings cut short by a crash of an earlier session: published, listed
        self.recovered = recover_journals(Path(self.recordings_dir))
        for rid in self.recovered:
            self.recordings[rid] = Path(self.recordings_dir) / f"{rid}.csv"
        if self.recovered:
            self.message = f"recovered {len(self.recovered)} recording(s) that ended early"

    # ------------------------------------------------------------------------ building
    def _build(self, robot: str, params: LiveParams | None) -> None:
        if robot not in BASE_SCENARIO:
            raise ConfigError(f"'panda' or 'wrist', got {robot!r}", key="robot")
        path = self.scenario_dir / BASE_SCENARIO[robot]
        if params is None:
            params = params_from_scenario(robot, load_scenario(path))
        sc = Scenario.from_dict(_apply_params(load_scenario_data(path), params), path.parent)
        available = sc.lane_names()
        chosen = {"fixed": params.left_lane, "intent": params.right_lane}
        for slot, name in chosen.items():
            if name not in available:
                key = "left_lane" if slot == "fixed" else "right_lane"
                raise ConfigError(
                    f"no lane {name!r} for the {robot}; its lanes: {', '.join(available)}",
                    key=key,
                )
        self.scenario = sc
        self.params = params
        self.target_params = params
        self.robot = robot
        self.dt = sc.dt
        self.capacity = round(WINDOW_S / sc.dt)
        lanes: dict[str, Lane] = {}
        q0 = np.asarray(sc.spec.plant.q0, float) if sc.spec.plant.q0 is not None else None
        gen = self.generation + 1
        configs = sc.build_lane_configs()
        # two arms, each running a lane of the scenario chosen by the user (left_lane,
        # right_lane); the telemetry keeps calling the two slots "fixed" (left) and
        # "intent" (right), and ``slots`` says which lane each one runs
        self.lane_catalogue = {
            name: LaneSlot(name, sec.rest, sec.description) for name, sec in sc.spec.lanes.items()
        }
        self.slots = {slot: self.lane_catalogue[name] for slot, name in chosen.items()}
        for slot, name in chosen.items():
            alloc = self._lane_alloc(f"g{gen}-{slot}")
            cfg = configs[name]
            lane = Lane(name, cfg, sc.make_plant(), capacity=self.capacity, alloc=alloc)
            lane.reset(q0)
            lanes[slot] = lane
        self.lanes = lanes
        self.generation = gen
        first = lanes["fixed"]
        self.info: PlantInfo = first.plant.info
        self.home = np.array(first.x0)
        self.handle = self.home.copy()
        self.x_Hd = self.home.copy()  # smoothed intention fed to both lanes
        self.x_Hd_dot = np.zeros_like(self.home)
        self.t = 0.0
        self.tick_count = 0
        # slot: (tick of its last overspeed step, peak handle speed of that event [m/s])
        self._overspeed: dict[str, tuple[int, float]] = {}
        self._ramp: dict[str, tuple[float, float, float]] = {}  # name: (from, to, rate/s)
        self.autoplay = None

    def wait_ready(self) -> None:
        """Ready once constructed (a :class:`app.session_process.SessionProcess` waits
        for its child here)."""

    def _lane_alloc(self, prefix: str) -> Callable[[str, tuple[int, ...]], np.ndarray] | None:
        outer = self._alloc
        if outer is None:
            return None
        return lambda what, shape: outer(f"{prefix}-{what}", shape)

    # ------------------------------------------------------------------------ commands
    def set_handle(
        self, x_Hd: Any, source: str = "api", hold: bool | None = None, owner: str | None = None
    ) -> np.ndarray:
        """Set the human's intended position (``n_human`` finite numbers, plant frame).

        ``hold=True`` says the client keeps updating (drag in progress): silence longer
        than HANDLE_TIMEOUT_S then counts as lost input. ``owner`` names the client that
        drives: one client at a time holds the handle (:meth:`handle_lock`); another
        owner's update raises :class:`HandleBusy` until the holder releases it, lets go
        for HANDLE_TIMEOUT_S or disconnects. Raises ConfigError (and changes nothing) on
        a bad value."""
        try:
            x = np.asarray(x_Hd, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ConfigError(f"needs {self.info.n_human} numbers", key="x_Hd") from None
        if x.size != self.info.n_human:
            raise ConfigError(f"needs {self.info.n_human} numbers, got {x.size}", key="x_Hd")
        if not np.all(np.isfinite(x)):
            raise ConfigError("must be finite (no NaN or inf)", key="x_Hd")
        if np.any(np.abs(x - self.home) > 10.0):
            raise ConfigError("more than 10 m (or rad) from the start position", key="x_Hd")
        with self.lock:
            now = time.monotonic()
            holder = self._current_owner(now)
            if owner is not None and holder is not None and holder != owner:
                raise HandleBusy(
                    f"the handle is held by {holder}; wait until it is released", key="x_Hd"
                )
            if owner is not None:
                self.handle_owner = owner
            self.handle = x
            self.handle_source = source
            self.last_handle_wall = now
            if hold is not None:
                self.holding = hold
            if source != "autoplay":
                self.autoplay = None
        return x

    def _current_owner(self, now: float) -> str | None:
        """The client holding the handle: while it holds (drag) or for HANDLE_TIMEOUT_S
        after its last update."""
        if self.handle_owner is None:
            return None
        silent = now - self.last_handle_wall
        if (not self.holding and silent > HANDLE_TIMEOUT_S) or silent > HOLD_RELEASE_S:
            self.handle_owner = None
            self.holding = False
        return self.handle_owner

    def release_handle(self, owner: str) -> bool:
        """``owner`` lets go (drag end, disconnect). True if it held the handle."""
        with self.lock:
            if self.handle_owner != owner:
                return False
            self.handle_owner = None
            self.holding = False
            return True

    def handle_lock(self) -> HandleLock:
        """Who is driving: the owner (None: nobody) and whether it holds the handle."""
        with self.lock:
            return {"owner": self._current_owner(time.monotonic()), "holding": self.holding}

    def pause(self) -> None:
        with self.lock:
            self.paused = True

    def resume(self) -> None:
        with self.lock:
            self.paused = False

    def reset(self) -> None:
        """Both lanes back to rest at home; estimator, filters, θ̂ and metrics cleared.
        Cheap (no model is rebuilt), so the physics thread barely notices."""
        with self.lock:
            if self._ramp or self.params != self.target_params:
                self._build(self.robot, self.target_params)
                return
            q0 = (
                np.asarray(self.scenario.spec.plant.q0, float)
                if self.scenario.spec.plant.q0 is not None
                else None
            )
            for lane in self.lanes.values():  # old rows stay; readers stop at tick_count
                lane.reset(q0)
            self.handle = self.home.copy()
            self.x_Hd = self.home.copy()
            self.x_Hd_dot[:] = 0.0
            self.t = 0.0
            self.tick_count = 0
            self._overspeed = {}
            self.autoplay = None
            self.resets += 1

    def update_params(self, update: ParamsUpdate | dict[str, Any]) -> LiveParams:
        """Validate a partial update against :class:`LiveParams`; ramp continuous values,
        rebuild for structural ones. Raises ConfigError naming the field; on error the
        running state is unchanged."""
        from pydantic import ValidationError

        try:
            upd = (
                update if isinstance(update, ParamsUpdate) else ParamsUpdate.model_validate(update)
            )
            changes = upd.model_dump(exclude_none=True)
            merged = self.target_params.model_dump() | changes
            if "robot" in changes and changes["robot"] != self.robot:
                base = load_scenario(self.scenario_dir / BASE_SCENARIO[changes["robot"]])
                defaults = params_from_scenario(changes["robot"], base).model_dump()
                merged = defaults | self._kept_lanes(base) | changes
            new = LiveParams.model_validate(merged)
        except ValidationError as exc:
            err = exc.errors()[0]
            key = ".".join(str(p) for p in err["loc"]) or "params"
            raise ConfigError(f"{err['msg']} (got {err.get('input')!r})", key=key) from None
        with self.lock:
            if any(getattr(new, k) != getattr(self.params, k) for k in STRUCTURAL) or (
                "robot" in changes
            ):
                self._build(new.robot, new)
                self.message = "rebuilt both lanes (structural change: restarted at rest)"
                return new
            self.target_params = new
            ramp = max(new.ramp_s, 1e-9)
            for k in CONTINUOUS:
                a, b = getattr(self.params, k), getattr(new, k)
                if a != b:
                    self._ramp[k] = (a, b, abs(b - a) / ramp)
            self.message = f"ramping {', '.join(sorted(self._ramp)) or 'nothing'}"
        return new

    def _kept_lanes(self, base: Scenario) -> dict[str, str]:
        """On a robot switch the arms keep their lanes, where ``base`` (the other robot's
        base scenario) has them; otherwise they take its defaults."""
        names = base.lane_names()
        cur = self.target_params
        return {k: getattr(cur, k) for k in ("left_lane", "right_lane") if getattr(cur, k) in names}

    def scenario_names(self) -> list[str]:
        return sorted(p.stem for p in self.scenario_dir.glob("*.toml"))

    def play_scenario(self, name: str) -> PlayStarted:
        """Autoplay: the scenario's intention x_Hd(t) drives the handle (relative to the
        current home). Switches robot if the scenario needs the other one."""
        if name not in self.scenario_names():
            raise ConfigError(f"no such scenario; one of {self.scenario_names()}", key="scenario")
        sc = load_scenario(self.scenario_dir / f"{name}.toml")
        robot = sc.spec.plant.kind
        if robot != self.robot:
            base = load_scenario(self.scenario_dir / BASE_SCENARIO[robot])
            params = params_from_scenario(robot, base).model_copy(update=self._kept_lanes(base))
            with self.lock:
                self._build(robot, params)
        # the path is computed outside the lock: physics keeps ticking meanwhile
        t = np.arange(0.0, sc.duration, self.dt)
        path = sc.intention(tuple(float(v) for v in self.home)).sample(t)
        with self.lock:
            if robot == self.robot:
                self.reset()
            self.autoplay = {"name": name, "start_tick": self.tick_count, "path": path}
        return {"scenario": name, "robot": robot, "duration_s": sc.duration}

    def start_recording(self) -> str:
        """Start streaming x_Hd(t) to a journal in ``recordings_dir``
        (:mod:`app.recording_store`: on disk within 0.25 s, recovered after a crash)."""
        header = ["t", *(f"x_Hd_{a}" for a in axis_names(self.info.n_human))]
        with self.lock:
            if self.recording is not None:
                raise ConfigError(
                    f"recording {self.recording.id} is running; stop it first", key="record"
                )
            rid = new_id()
            try:
                journal = RecordingJournal(Path(self.recordings_dir), rid, header)
            except OSError as exc:
                raise ConfigError(
                    f"cannot write to {self.recordings_dir}: {exc.strerror or exc}", key="record"
                ) from None
            self.recording = Recording(rid, journal.final, time.time(), journal=journal)
        return rid

    def stop_recording(self, status: str = COMPLETE) -> Recording:
        """Publish the running recording as ``<id>.csv`` (atomic rename)."""
        with self.lock:
            rec = self.recording
            if rec is None:
                raise ConfigError("no recording is running", key="record")
            self.recording = None
        try:
            rec.samples = rec.journal.close(status)
        except OSError as exc:
            raise ConfigError(str(exc), key="record") from None
        rec.status = status
        self.recordings[rec.id] = rec.path
        return rec

    def close(self) -> None:
        """The session ends (server shutdown, parent gone): a running recording is
        published as ended early."""
        if self.recording is not None:
            try:
                self.stop_recording(ENDED_EARLY)
            except ConfigError:
                pass  # stopped meanwhile, or unwritable: the journal stays for recovery

    # ------------------------------------------------------------------------ physics
    def tick(self) -> None:
        """One dt of both lanes (called by the physics thread)."""
        with self.lock:
            if self.paused:
                return
            if self._ramp:
                self._advance_ramps()
            k = self.tick_count % self.capacity
            if self.autoplay is not None:
                path = self.autoplay["path"]
                i = self.tick_count - self.autoplay["start_tick"]
                if i < path.shape[0]:
                    self.handle = path[i]
                    self.handle_source = "autoplay"
                else:
                    self.autoplay = None
            if self.autoplay is not None:  # scripted intentions are smooth already
                self.x_Hd = np.array(self.handle, dtype=float)
                self.x_Hd_dot[:] = 0.0
            else:
                w = INTENT_OMEGA
                acc = w * w * (self.handle - self.x_Hd) - 2.0 * w * self.x_Hd_dot
                self.x_Hd_dot += self.dt * acc
                self.x_Hd = self.x_Hd + self.dt * self.x_Hd_dot
            x_Hd = self.x_Hd
            self.stale = self.holding and (
                time.monotonic() - self.last_handle_wall > HANDLE_TIMEOUT_S
            )
            rate = self.dt / FADE_S
            self.presence = (
                max(0.0, self.presence - rate) if self.stale else min(1.0, self.presence + rate)
            )
            for slot, lane in self.lanes.items():
                flags = lane.step(self.t, x_Hd, k, presence=self.presence)
                if self.stale:
                    lane.rows[k, lane.cols[F_FLAGS]] = float(flags | FLAG_STALE_INPUT)
                if flags & FLAG_OVERSPEED:
                    self._note_overspeed(slot, lane, k)
            if self.recording is not None:
                self.recording.journal.append((self.t, *map(float, x_Hd)))
            self.tick_count += 1
            self.t += self.dt

    def _note_overspeed(self, slot: str, lane: Lane, k: int) -> None:
        """Remember an overspeed step of ``slot`` (row ``k``) for the warning, which
        stays shown :data:`OVERSPEED_SHOWN_S` after the event's last step."""
        speed = float(np.linalg.norm(lane.rows[k, lane.layout.slices()["xd"]]))
        last = self._overspeed.get(slot)
        recent = last is not None and self.tick_count - last[0] <= self._shown_ticks()
        peak = max(speed, last[1]) if recent and last is not None else speed
        self._overspeed[slot] = (self.tick_count, peak)

    def _shown_ticks(self) -> int:
        return round(OVERSPEED_SHOWN_S / self.dt)

    def _advance_ramps(self) -> None:
        done = []
        values = self.params.model_dump()
        for k, (_a, b, rate) in self._ramp.items():
            cur = values[k]
            step = rate * self.dt
            cur = b if abs(b - cur) <= step else cur + math.copysign(step, b - cur)
            values[k] = cur
            if cur == b:
                done.append(k)
        for k in done:
            del self._ramp[k]
        p = LiveParams.model_construct(**values)
        self.params = p
        nh = self.info.n_human
        imp = ImpedanceParams((p.M_d,) * nh, (p.C_d,) * nh, (p.G_d,) * nh)
        for lane in self.lanes.values():
            lane.set_limb_gains(p.C_H, p.G_H)
            lane.set_impedance(imp)
            lane.set_adaptation(p.alpha, p.dead_zone)

    # ------------------------------------------------------------------------ readers
    def latest(self) -> LatestSnapshot:
        """The newest telemetry record of each lane, as plain JSON-able data."""
        with self.lock:
            out: LatestSnapshot = {
                "t": self.t,
                "tick": self.tick_count,
                "robot": self.robot,
                "paused": self.paused,
                "handle": [float(v) for v in self.handle],
                "x_Hd": [float(v) for v in self.x_Hd],
                "holding": self.holding,
                "handle_owner": self.handle_owner,
                "stale_input": self.stale,
                "human_presence": self.presence,
                "handle_source": self.handle_source,
                "home": [float(v) for v in self.home],
                "units": {"force": self.info.force_unit, "position": self.info.position_unit},
                "autoplay": self.autoplay["name"] if self.autoplay else None,
                "recording": self.recording.id if self.recording else None,
                "slots": {slot: ls.as_dict() for slot, ls in self.slots.items()},
                "lanes": {},
            }
            if self.tick_count == 0:
                return out
            k = (self.tick_count - 1) % self.capacity
            out["warnings"] = self._warnings()
            for name, lane in self.lanes.items():
                row = lane.rows[k]
                rec: LaneRecord = {}
                for fname, sl in lane.layout.slices().items():
                    vals = row[sl]
                    rec[fname] = [None if not math.isfinite(v) else float(v) for v in vals]
                flags = int(row[lane.layout.slices()["flags"]][0])
                rec["flag_names"] = flag_names(flags)
                out["lanes"][name] = rec
            return out

    def _warnings(self) -> list[str]:
        """Oscillation and windup warnings over the last second (with the intention over
        the last OSCILLATION_HOLD_S), overspeed events of the last
        :data:`OVERSPEED_SHOWN_S` (metrics.live_warnings)."""
        n = min(self.tick_count, round(1.0 / self.dt), self.capacity)
        if n < 2:
            return []
        idx = np.arange(self.tick_count - n, self.tick_count) % self.capacity
        n_hold = min(self.tick_count, round(OSCILLATION_HOLD_S / self.dt), self.capacity)
        hold = np.arange(self.tick_count - n_hold, self.tick_count) % self.capacity
        first = next(iter(self.lanes.values()))  # every lane steps with the same x_Hd
        x_Hd = first.rows[hold, first.layout.slices()["x_Hd"]]  # only these columns
        lanes = {}
        for name, lane in self.lanes.items():
            sl = lane.layout.slices()
            rows = lane.rows[idx]
            leash = lane.config.assist.leash if lane.config.rest == "intent_robust" else None
            lanes[name] = LiveWindow(
                lane.name,
                lane.config.rest,
                rows[:, sl["tau"]],
                rows[:, sl["x"]],
                rows[:, sl["x_hat"]],
                rows[:, sl["f"]],
                rows[:, sl["flags"]].ravel(),
                leash or 0.0,
            )
        shown = self._shown_ticks()
        overspeed = {
            slot: peak
            for slot, (tick, peak) in self._overspeed.items()
            if self.tick_count - tick <= shown
        }
        windup = 0.5 if self.robot == "panda" else 1.0  # [m] / [rad] far beyond any reach
        unit = f"{self.info.position_unit}/s"
        return live_warnings(lanes, x_Hd, self.dt, windup, overspeed, unit)

    def ramping(self) -> list[str]:
        """Names of the parameters being ramped in right now."""
        with self.lock:
            return sorted(self._ramp)

    def viz_model(self) -> Any:
        """The MuJoCo model the 3D view draws the Panda from (read-only use)."""
        return self.lanes["fixed"].plant.model


def _apply_params(data: dict[str, Any], p: LiveParams) -> dict[str, Any]:
    """Write the live parameters into a scenario table (every human axis alike)."""
    n = len(data["limb"]["G_H"])
    data["limb"]["G_H"] = [p.G_H] * n
    data["limb"]["C_H"] = [p.C_H] * n
    data["limb"]["M_H"] = [p.M_H] * n
    data["limb"]["delay"] = p.delay
    data["limb"]["delayed_fraction"] = LIVE_DELAYED_FRACTION
    # no sensor tare live: a reset may come while the person moves the handle, and the
    # demo's sensor has no offset to remove
    data.setdefault("assist", {})["tare_s"] = 0.0
    data["impedance"] = {"M_d": [p.M_d] * n, "C_d": [p.C_d] * n, "G_d": [p.G_d] * n}
    est = data.setdefault("estimator", {})
    est.pop("alpha_per_sample", None)
    est["alpha"] = p.alpha
    est["dead_zone"] = p.dead_zone
    if est.get("p") != p.p:
        est["p"] = p.p
        if est.get("centers") == "grid":  # a grid fixes p; other p use the paper's centres
            est["centers"] = "paper"
    data.setdefault("controller", {})["kind"] = p.inner_loop
    if p.teaching_mode and data.get("plant", {}).get("kind") == "panda":
        data.setdefault("safety", {})["max_speed"] = TEACHING_REFERENCE_SPEED
        data["safety"]["speed_alarm"] = TEACHING_SPEED
    return data
