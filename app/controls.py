"""The demo's controls and status: viser's main panel, docked left at full height.

Laid out for a 1366×768 screen (issue #14, item 1): the status line, the comparison and
a small visual key on top, then Pause / Reset / Reset view, the robot, and the parameter
inputs expanded, so they are usable without scrolling; autoplay and recording below.
A rejected value is shown under the field that caused it and beside Apply, not at the
top of the panel.

Nothing here goes stale (item 5): every 20 Hz :meth:`ControlPanel.update` reads what the
server is doing (``session.latest()``): an autoplay started elsewhere (REST API, another
client) selects its scenario in the dropdown and says so; an ended autoplay replaces its
"playing …" message; informational messages fade after ``MESSAGE_TTL_S``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import viser

from hri_core.errors import ConfigError

from .display import fmt
from .live_protocol import LatestSnapshot, LiveSessionLike, StatsSnapshot
from .panels import WINDOW_S, LaneHistory, lane_text, step_for
from .viz_assets import HEX

# viser 1.1.1 declares GuiInputHandle.value's setter apart from its getter, so mypy takes
# the property for read-only: each assignment of a handle's value carries an ignore.
MESSAGE_TTL_S = 20.0  # [s] an informational message stays this long
# (field, label, hint, unit panda, unit wrist)
PARAM_FIELDS: tuple[tuple[str, str, str, str, str], ...] = (
    ("G_H", "G_H (human)", "the human limb's stiffness (eq. 8)", "N/m", "N·m/rad"),
    ("C_H", "C_H (human)", "the human limb's damping (eq. 8)", "N·s/m", "N·m·s/rad"),
    ("M_d", "M_d (target)", "target inertia of the impedance model (eq. 7)", "kg", "kg·m²"),
    ("C_d", "C_d (target)", "target damping of the impedance model (eq. 7)", "N·s/m", "N·m·s/rad"),
    ("G_d", "G_d (target)", "target stiffness (eq. 7); 0 as in the paper", "N/m",
     "N·m/rad"),
    ("alpha", "α adaptation", "the estimator's adaptation rate (eq. 18), per second", "m/(N·s)",
     "rad/(N·m·s)"),
    ("p", "p RBF nodes", "network size (structural: restarts both lanes)", "", ""),
    ("dead_zone", "dead zone |f|", "adaptation pauses below this force (Remark 5)", "N",
     "N·m"),
)  # fmt: skip
# the human's structural values, in the (collapsed) lanes & human folder
HUMAN_FIELDS: tuple[tuple[str, str, str, str, str], ...] = (
    ("M_H", "M_H (hand)", "the hand's mass, carried by the arm (restarts both arms)", "kg",
     "kg·m²"),
    ("delay", "delay (human)", "reflex delay of the human's response, 0-0.15 (restarts both "
     "arms)", "s", "s"),
)  # fmt: skip
NUMERIC = tuple(f[0] for f in (*PARAM_FIELDS, *HUMAN_FIELDS))
SLOT_KEYS = {"fixed": "left_lane", "intent": "right_lane"}  # arm slot -> LiveParams field


def _dot(color: str, hollow: bool = False) -> str:
    style = f"border:2px solid {color};" if hollow else f"background:{color};"
    return (
        f"<span style='display:inline-block;width:9px;height:9px;border-radius:50%;{style}"
        "vertical-align:middle'></span>"
    )


def visual_key(robot: str) -> str:
    """The scene's symbols as a small key (swatches, one line each)."""
    full = "20 N" if robot == "panda" else "0.5 N·m"
    ramp = (
        "<span style='display:inline-block;width:34px;height:6px;vertical-align:middle;"
        "background:linear-gradient(90deg,#2ecc71,#f1c40f,#e74c3c)'></span>"
    )
    return (
        f"<small>{_dot(HEX['human'])} intention x_Hd &nbsp; {_dot(HEX['human'], True)} "
        f"handle goal &nbsp; {_dot(HEX['estimate'])} estimate x̂_Hd<br>"
        f"<span style='color:{HEX['human']}'>┄</span> one handle → both arms' x_Hd &nbsp; "
        f"spring/arrow: force 0 {ramp} {full}</small>"
    )


def trade_off_text(slots: Any) -> str:
    """The trade-off between the two lanes shown, in a few words (``slots``: the
    session's LaneSlot per arm)."""
    parts = []
    for slot, side in (("fixed", "Left"), ("intent", "Right")):
        title, _sub, _blurb, trade = lane_text(slots[slot])
        parts.append(f"**{side}: {title}**: {trade}.")
    return (
        "<small>"
        + " ".join(parts)
        + " Less damping or more assistance saves effort, at a price in steadiness "
        "(tremor passed on) and precision (overshoot).</small>"
    )


def scenario_descriptions(folder: Path, names: list[str]) -> dict[str, str]:
    """Each scenario's ``description`` (as the API lists them); "" if unreadable."""
    from hri_core.scenario import load_scenario_data

    out: dict[str, str] = {}
    for n in names:
        try:
            out[n] = str(load_scenario_data(folder / f"{n}.toml").get("description", ""))
        except ConfigError:
            out[n] = ""
    return out


class ControlPanel:
    """Controls and status in viser's main control panel (see module docstring).
    ``on_reset_view(client)`` frames both arms for that client (None: every client)."""

    def __init__(
        self,
        server: viser.ViserServer,
        session: LiveSessionLike,
        stats: Callable[[], StatsSnapshot],
        on_robot_change: Callable[[], None],
        hist: Callable[[], dict[str, LaneHistory]],
        on_reset_view: Callable[[Any], None] | None = None,
    ) -> None:
        self.server = server
        self.session = session
        self.stats = stats
        self.on_robot_change = on_robot_change
        self.hist = hist
        self.on_reset_view = on_reset_view
        self._last_recording: tuple[str, bytes] | None = None
        self._prev_stats: tuple[float, int, int, int] | None = None
        self._late_recent = 0.0
        self._resync_recent = 0
        self._synced: dict[str, Any] = {}
        self._params_ref: Any = None
        self._msg_until = math.inf  # wall time the current message expires
        self._msg_autoplay: str | None = None  # the message says "playing <this>"
        self._seen_autoplay: str | None = None
        gui = server.gui
        gui.set_panel_label("HRI intent · Li & Ge 2014")

        self.status_md = gui.add_markdown("starting…")
        self.compare_md = gui.add_markdown("")
        self.key_md = gui.add_markdown(visual_key(session.robot))
        self.msg_md = gui.add_markdown("")
        self.btn_pause = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
        self.btn_reset = gui.add_button("Reset", icon=viser.Icon.REFRESH, color="gray")
        self.btn_view = gui.add_button(
            "Reset view", icon=viser.Icon.FOCUS_CENTERED, color="gray",
            hint="frame both arms and their labels again",
        )  # fmt: skip
        self.robot_dd = gui.add_dropdown(
            "Robot", ("panda", "wrist"), initial_value=session.robot,
            hint="panda: 7-DOF Franka (3 human axes); wrist: the paper's 1-DOF wrist",
        )  # fmt: skip

        with gui.add_folder("Parameters", expand_by_default=True):
            p = session.target_params
            self.inputs: dict[str, Any] = {}
            self.field_msg: dict[str, Any] = {}
            for key, label, hint, _u1, _u2 in PARAM_FIELDS:
                val = getattr(p, key)
                h: viser.GuiNumberHandle[int] | viser.GuiNumberHandle[float]
                if key == "p":
                    h = gui.add_number(label, int(val), step=1, hint=hint)
                else:
                    h = gui.add_number(label, float(val), step=step_for(float(val)), hint=hint)
                    h.precision = 6  # typed values keep their digits (step sets the spinner)
                self.inputs[key] = h
                self.field_msg[key] = gui.add_markdown("", visible=False)
            self.inner_dd = gui.add_dropdown(
                "Inner loop", ("adaptive", "model_based"), initial_value=p.inner_loop,
                hint="adaptive robust controller (eq. 28-29) or computed torque with the model",
            )  # fmt: skip
            self.field_msg["inner_loop"] = gui.add_markdown("", visible=False)
            self.teach_cb = gui.add_checkbox(
                "Teaching mode", p.teaching_mode,
                hint="Panda: bound the handle speed to 0.25 m/s (ISO/TS 15066 reduced speed)",
            )  # fmt: skip
            self.btn_apply = gui.add_button("Apply", icon=viser.Icon.CHECK)
            self.apply_md = gui.add_markdown("", visible=False)  # the outcome, beside Apply
            self.btn_revert = gui.add_button("Revert to running values", color="gray")
            self.units_md = gui.add_markdown("")

        # Collapsed by default: expanded, it would push Apply below a 1366×768 window.
        with gui.add_folder("Arms' lanes & the human", expand_by_default=False):
            lane_names = tuple(session.lane_catalogue) or ("fixed",)
            self.lane_dd: dict[str, Any] = {}
            for slot, label, hint in (
                ("fixed", "Left arm", "the lane the left-hand arm runs"),
                ("intent", "Right arm", "the lane the right-hand arm runs"),
            ):
                self.lane_dd[slot] = gui.add_dropdown(
                    label, lane_names, initial_value=session.slots[slot].name, hint=hint
                )
                self.field_msg[SLOT_KEYS[slot]] = gui.add_markdown("", visible=False)
            self.trade_md = gui.add_markdown(trade_off_text(session.slots))
            for key, label, hint, _u1, _u2 in HUMAN_FIELDS:
                val = float(getattr(p, key))
                h = gui.add_number(label, val, step=step_for(val), hint=hint)
                h.precision = 6
                self.inputs[key] = h
                self.field_msg[key] = gui.add_markdown("", visible=False)
            self.btn_apply_human = gui.add_button("Apply hand mass and delay", color="gray")

        with gui.add_folder("Autoplay a scenario", expand_by_default=True):
            names = list(session.scenario_names())
            self.descriptions = scenario_descriptions(Path(session.scenario_dir), names)
            options = tuple(names) or ("(none)",)
            self.scenario_dd = gui.add_dropdown(
                "Scenario", options, initial_value=options[0],
                hint="the scenario's intention x_Hd(t) drives the handle",
            )  # fmt: skip
            self.scenario_md = gui.add_markdown(self._describe(options[0]))
            self.btn_play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY)
            self.btn_stop_auto = gui.add_button("Stop autoplay", color="gray")

        with gui.add_folder("Record the human's intention", expand_by_default=True):
            self.btn_rec = gui.add_button("Record", icon=viser.Icon.PLAYER_RECORD, color="red")
            self.btn_rec_stop = gui.add_button(
                "Stop & download CSV", icon=viser.Icon.DOWNLOAD, disabled=True
            )
            self.btn_dl = gui.add_button("Download last recording", disabled=True, color="gray")
        self._sync_params(force=True)

        self.btn_pause.on_click(self._pause_clicked)
        self.btn_reset.on_click(lambda _e: self._guard(self._reset))
        self.btn_view.on_click(lambda e: self._reset_view(e.client))
        self.robot_dd.on_update(self._robot_selected)
        self.scenario_dd.on_update(
            lambda _e: setattr(self.scenario_md, "content", self._describe(self.scenario_dd.value))
        )
        self.btn_play.on_click(lambda _e: self._guard(self._play))
        self.btn_stop_auto.on_click(lambda _e: self._guard(self._stop_autoplay))
        self.btn_rec.on_click(lambda _e: self._guard(self._record))
        self.btn_rec_stop.on_click(lambda e: self._guard(lambda: self._stop_record(e.client)))
        self.btn_dl.on_click(lambda e: self._guard(lambda: self._download(e.client)))
        self.btn_apply.on_click(lambda _e: self._guard(self._apply))
        self.btn_apply_human.on_click(lambda _e: self._guard(self._apply))
        for slot, dd in self.lane_dd.items():
            dd.on_update(lambda e, slot=slot: self._lane_selected(slot, e))
        self.btn_revert.on_click(lambda _e: self._guard(self._revert))

    def _describe(self, name: str) -> str:
        text = self.descriptions.get(name, "")
        return f"<small>{text}</small>" if text else ""

    # ---------------------------------------------------------------- messages
    def info(self, text: str, ttl: float = MESSAGE_TTL_S) -> None:
        self.msg_md.content = f"ℹ️ {text}" if text else ""
        self._msg_until = time.monotonic() + ttl
        self._msg_autoplay = None

    def error(self, text: str) -> None:
        if len(text) > 320:
            text = text[:320] + "…"
        self.msg_md.content = f"<span style='color:#c0392b'>**⚠ {text}**</span>"
        self._msg_until = time.monotonic() + 3 * MESSAGE_TTL_S
        self._msg_autoplay = None

    def _clear_field_messages(self) -> None:
        for md in (*self.field_msg.values(), self.apply_md):
            if md.visible:
                md.visible = False
                md.content = ""

    def _field_error(self, exc: ConfigError) -> None:
        """Show a rejected value's message under its field and beside Apply."""
        self._clear_field_messages()
        key = (exc.key or "").split(".")[0]
        text = str(exc)
        red = "<span style='color:#c0392b'><small>**⚠ {}**</small></span>"
        if key in self.field_msg:
            self.field_msg[key].content = red.format(text)
            self.field_msg[key].visible = True
        self.apply_md.content = red.format(f"nothing was changed: {text}")
        self.apply_md.visible = True
        self.info("")  # the message stands by the field, not at the top

    def _guard(self, fn: Callable[[], Any]) -> None:
        try:
            fn()
        except ConfigError as exc:
            self.error(str(exc))

    # ---------------------------------------------------------------- callbacks
    def _pause_clicked(self, _e: Any) -> None:
        if self.session.paused:
            self.session.resume()
            self.info("resumed")
        else:
            self.session.pause()
            self.info("paused")
        self._sync_pause()

    def _sync_pause(self) -> None:
        paused = bool(self.session.paused)
        label = "Resume" if paused else "Pause"
        if self.btn_pause.label != label:
            self.btn_pause.label = label
            self.btn_pause.icon = viser.Icon.PLAYER_PLAY if paused else viser.Icon.PLAYER_PAUSE

    def _reset(self) -> None:
        self.session.reset()
        self.info("both lanes reset to rest at the start position")

    def _reset_view(self, client: Any) -> None:
        if self.on_reset_view is not None:
            self.on_reset_view(client)

    def _robot_selected(self, e: Any) -> None:
        if e.client_id is None:  # our own sync, not the user
            return
        robot = self.robot_dd.value
        if robot == self.session.robot:
            return
        try:
            self.session.update_params({"robot": robot})
        except ConfigError as exc:
            self.error(str(exc))
            self.robot_dd.value = self.session.robot  # type: ignore[misc]  # viser: see the top
            return
        self.on_robot_change()
        self._sync_params(force=True)
        self.info(f"switched to the {robot}; both lanes restarted at rest")

    def _lane_selected(self, slot: str, e: Any) -> None:
        if e.client_id is None:  # our own sync, not the user
            return
        name = self.lane_dd[slot].value
        if name == self.session.slots[slot].name:
            return
        self._clear_field_messages()
        try:
            self.session.update_params({SLOT_KEYS[slot]: name})
        except ConfigError as exc:
            self.lane_dd[slot].value = self.session.slots[slot].name
            self._field_error(exc)
            return
        self.on_robot_change()  # the view redraws both arms and their panels
        self._sync_params(force=True)
        side = "left" if slot == "fixed" else "right"
        self.info(f"the {side} arm now runs {name}; both arms restarted at rest")

    def _play(self) -> None:
        name = self.scenario_dd.value
        robot_before = self.session.robot
        out = self.session.play_scenario(name)
        if self.session.robot != robot_before:
            self.on_robot_change()
        self._sync_params(force=True)
        self.info(
            f"playing {out['scenario']} ({out['duration_s']:.0f} s, {out['robot']})", math.inf
        )
        self._msg_autoplay = out["scenario"]
        self._seen_autoplay = out["scenario"]

    def _stop_autoplay(self) -> None:
        lat = self.session.latest()
        if lat.get("autoplay") is None:
            self.info("no autoplay is running")
            return
        self.session.set_handle(lat["x_Hd"], source="browser")  # any handle input stops it
        self._seen_autoplay = None
        self.info("autoplay stopped; the handle holds the current intention")

    def _record(self) -> None:
        if self.session.recording is not None:
            self.info("already recording")
            return
        rid = self.session.start_recording()
        self.btn_rec_stop.disabled = False
        self.btn_rec.disabled = True
        self.info(f"recording x_Hd(t) as {rid}", math.inf)

    def _stop_record(self, client: Any) -> None:
        rec = self.session.stop_recording()
        self.btn_rec_stop.disabled = True
        self.btn_rec.disabled = False
        data = rec.path.read_bytes()
        self._last_recording = (rec.path.name, data)
        self.btn_dl.disabled = False
        self._download(client)
        self.info(
            f"saved {rec.path} ({rec.samples} samples); replay with `hri run --replay {rec.path}`"
        )

    def _download(self, client: Any) -> None:
        if self._last_recording is None:
            self.info("nothing recorded yet")
            return
        name, data = self._last_recording
        target = client if client is not None else self.server
        target.send_file_download(name, data, save_immediately=True)

    def _revert(self) -> None:
        self._clear_field_messages()
        self._sync_params(force=True)

    def _apply(self) -> None:
        cur = self.session.target_params
        changes: dict[str, Any] = {}
        for key in NUMERIC:
            v = self.inputs[key].value
            if v != getattr(cur, key):
                changes[key] = v
        if self.inner_dd.value != cur.inner_loop:
            changes["inner_loop"] = self.inner_dd.value
        if bool(self.teach_cb.value) != bool(getattr(cur, "teaching_mode", False)):
            changes["teaching_mode"] = bool(self.teach_cb.value)
        self._clear_field_messages()
        if not changes:
            self.info("nothing changed")
            return
        try:
            self.session.update_params(changes)
        except ConfigError as exc:
            self._sync_params(force=True)  # state unchanged: show what is running
            self._field_error(exc)
            return
        self._sync_params(force=True)
        self.info(f"applied {', '.join(sorted(changes))}: {self.session.message}")

    # ---------------------------------------------------------------- syncing
    def _sync_params(self, force: bool = False) -> None:
        """GUI values ← session.target_params; without ``force`` only for inputs the user
        has not edited since the last sync."""
        p = self.session.target_params
        if not force and p == self._params_ref:
            return
        self._params_ref = p
        for key in NUMERIC:
            h = self.inputs[key]
            new = int(getattr(p, key)) if key == "p" else float(getattr(p, key))
            if force or h.value == self._synced.get(key, h.value):
                h.value = new
                if key != "p":
                    h.step = step_for(new)
            self._synced[key] = new
        if force or self.inner_dd.value == self._synced.get("inner_loop", self.inner_dd.value):
            self.inner_dd.value = p.inner_loop  # type: ignore[misc]  # viser: see the top
        self._synced["inner_loop"] = p.inner_loop
        teach = bool(getattr(p, "teaching_mode", False))
        if force or self.teach_cb.value == self._synced.get("teaching_mode", teach):
            self.teach_cb.value = teach  # type: ignore[misc]  # viser: see the top
        self._synced["teaching_mode"] = teach
        self._sync_lanes()
        panda = self.session.robot == "panda"
        units = ", ".join(
            f"{k}: {u1 if panda else u2}"
            for k, _l, _h, u1, u2 in (*PARAM_FIELDS, *HUMAN_FIELDS)
            if u1
        )
        self.units_md.content = (
            f"<small>Units ({self.session.robot}): {units}. Values are checked on the server; "
            "continuous ones ramp in over 0.5 s; p, the inner loop, teaching mode, the "
            "lanes, M_H and the delay restart both arms."
            "</small>"
        )
        key = visual_key(self.session.robot)
        if self.key_md.content != key:
            self.key_md.content = key

    def _sync_lanes(self) -> None:
        """Lane dropdowns and the trade-off text ← what the arms run."""
        s = self.session
        names = tuple(s.lane_catalogue)
        slots = s.slots
        for slot, dd in self.lane_dd.items():
            if names and tuple(dd.options) != names:
                dd.options = names
            if dd.value != slots[slot].name:
                dd.value = slots[slot].name
        text = trade_off_text(slots)
        if self.trade_md.content != text:
            self.trade_md.content = text

    def _sync_autoplay(self, lat: LatestSnapshot) -> None:
        """The dropdown and the message follow the server's autoplay, whoever started it."""
        now_playing = lat.get("autoplay")
        if now_playing and now_playing != self._seen_autoplay:  # started elsewhere
            if now_playing in self.descriptions and self.scenario_dd.value != now_playing:
                self.scenario_dd.value = now_playing  # type: ignore[misc]  # viser: see the top
                self.scenario_md.content = self._describe(now_playing)
            self.info(f"playing {now_playing} (started through the API or another view)", math.inf)
            self._msg_autoplay = now_playing
        self._seen_autoplay = now_playing
        if self._msg_autoplay and self._msg_autoplay != now_playing:
            self.info(f"autoplay of {self._msg_autoplay} ended; the handle is yours again")
        if time.monotonic() > self._msg_until and self.msg_md.content:
            self.msg_md.content = ""
            self._msg_until = math.inf

    def update(self, lat: LatestSnapshot) -> None:
        """Status line, flags, button states (called by the 20 Hz panel refresh) from
        ``lat`` = ``session.latest()``."""
        s = self.session
        self._sync_pause()
        if self.robot_dd.value != s.robot:
            self.robot_dd.value = s.robot  # type: ignore[misc]  # viser: see the top
        self._sync_params()
        self._sync_autoplay(lat)
        rec_running = s.recording is not None
        self.btn_rec.disabled = rec_running
        self.btn_rec_stop.disabled = not rec_running

        st = self.stats() or {}
        now = time.monotonic()
        ticks, late = int(st.get("ticks", 0)), int(st.get("late_ticks", 0))
        resyncs = int(st.get("resyncs", 0))
        if self._prev_stats is not None:
            t0, k0, l0, r0 = self._prev_stats
            if now - t0 >= 1.0:
                dk = ticks - k0
                self._late_recent = (late - l0) / dk if dk > 0 else 0.0
                self._resync_recent = resyncs - r0
                self._prev_stats = (now, ticks, late, resyncs)
        else:
            self._prev_stats = (now, ticks, late, resyncs)
            self._resync_recent = 0
        rtf = float(st.get("real_time_factor", 0.0))
        parts = [
            f"**t = {lat['t']:.1f} s** · RTF **{rtf:.2f}** · late "
            f"{100 * self._late_recent:.1f} % ({100 * float(st.get('late_fraction', 0)):.2f} % "
            f"all) · tick {float(st.get('tick_time_us_median', 0)):.0f} µs"
        ]
        behind = (
            bool(st.get("behind"))
            or (not lat["paused"] and 0.0 < rtf < 0.95)
            or self._late_recent > 0.05
            or self._resync_recent > 0
        )
        if st.get("alive") is False:
            parts.append(
                "<span style='color:#c0392b'>**⚠ the physics process is not running**</span>"
            )
        elif lat["paused"]:
            parts.append("⏸ **paused**")
        elif behind:
            parts.append(
                "<span style='color:#c0392b'>**⚠ physics is falling behind real time**</span>"
            )
        if st.get("restarts"):
            parts.append(f"physics process restarted {int(st['restarts'])}×")
        src = lat.get("handle_source", "none")
        extra = f"autoplay **{lat['autoplay']}**" if lat.get("autoplay") else f"handle: {src}"
        if lat.get("handle_owner"):
            extra += f" (held by {lat['handle_owner']})"
        if lat.get("recording"):
            extra += " · ⏺ recording"
        flags = []
        slots = lat.get("slots", {})
        for slot in ("fixed", "intent"):
            rec = lat["lanes"].get(slot)
            text = ", ".join(rec["flag_names"]) if rec and rec["flag_names"] else "ok"
            color = "#c0392b" if text != "ok" else "#27ae60"
            name = slots.get(slot, {}).get("name", slot)
            flags.append(f"{name} <span style='color:{color}'>{text}</span>")
        parts.append(extra + " · " + " · ".join(flags))
        for warning in lat.get("warnings", []):
            parts.append(f"<span style='color:#c0392b'>**⚠ {warning}**</span>")
        status = "  \n".join(parts)
        if self.status_md.content != status:
            self.status_md.content = status

        hist = self.hist()
        if "fixed" in hist and "intent" in hist:
            mf, mi = hist["fixed"].metrics(), hist["intent"].metrics()
            fu = s.info.force_unit
            noise = 0.01 * (20.0 if s.info.force_unit == "N" else 0.5)  # 1 % of full scale
            if mf["rms_force"] > noise and mf["seconds"] > 0.5:
                red = 100.0 * (1.0 - mi["rms_force"] / mf["rms_force"])
                wred = (
                    100.0 * (1.0 - mi["human_work"] / mf["human_work"])
                    if mf["human_work"] > 1e-12
                    else float("nan")
                )
                left, right = (s.slots[k].name for k in ("fixed", "intent"))
                text = (
                    f"**Human effort, last {min(mf['seconds'], WINDOW_S):.0f} s**, right "
                    f"arm ({right}) vs left ({left}): RMS ‖f‖ {fmt(mi['rms_force'], fu)} vs "
                    f"{fmt(mf['rms_force'], fu)} (**{-red:+.0f} %**)"
                    + (f"; human work **{-wred:+.0f} %**" if math.isfinite(wred) else "")
                )
            else:
                text = (
                    "*Drag the purple handle or play a scenario, and compare the human's "
                    "effort in the two lanes.*"
                )
            if self.compare_md.content != text:
                self.compare_md.content = text
