"""The browser demo's GUI: one dockable panel of live charts per lane and the controls.

Live charts read telemetry incrementally. ``LiveSession.telemetry(15)`` copies 15 000
rows per lane under the session lock (~15 ms measured: a late 1 kHz tick every call), so
:class:`LaneHistory` asks only for the rows that arrived since the previous refresh
(~50 rows at 20 Hz, ~25 µs under the lock) and keeps its own decimated window: one
sampled row per bin of ``dec`` steps (300 points per series over 15 s) plus per-bin sums
from *every* step, so the running metrics (peak |f|, RMS f, human work) are exact over
the window, not computed from the decimated samples. A rebuilt session (reset, new
robot, structural parameter, autoplay start) is detected by the identity of
``session.lanes`` and clears the window.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import viser

from hri_core.errors import ConfigError
from hri_core.telemetry_layout import Layout

from .viz_assets import HEX

WINDOW_S = 15.0  # [s] shown in the charts and used for the running metrics
N_POINTS = 300  # samples per series (15 s at 20 Hz); ~2.4 MB/s to each browser (Panda)
CHART_H = 150  # [px]
LANE_TITLES = {"fixed": "Fixed-rest impedance", "intent": "Intention estimation"}
LANE_BLURB = {
    "fixed": "Rest position x_d = x₀ (where the hand started): the robot is a load; "
    "the human must pull it all the way.",
    "intent": "Rest position x_d = x̂_Hd, the RBF network's estimate of the human's "
    "intention (eq. 11-18), tracked by the adaptive controller (eq. 28-29).",
}


# ======================================================================================
# decimated telemetry window
# ======================================================================================


def _yield_gil() -> None:
    """Let a waiting thread (the 1 kHz physics thread) take Python's GIL now rather than
    at the end of the interpreter's switch interval: chart updates are long stretches of
    Python work, and physics ticks late behind them otherwise (benchmarks/bench_live.py)."""
    time.sleep(0)


class LaneHistory:
    """Decimated rolling window of one lane's telemetry rows (see module docstring).

    ``rows``: (≤ cap, layout.width) one sampled row (the last) per bin of ``dec`` steps;
    ``agg``: (≤ cap, 7) per-bin sums over all steps: n_ok, max‖f‖, Σ‖f‖², Σ|f·ẋ|·dt,
    Σ‖x − x_Hd‖², Σ‖x̂_Hd − x_Hd‖², n_est.
    """

    def __init__(
        self, layout: Layout, dt: float, window_s: float = WINDOW_S, n_points: int = N_POINTS
    ) -> None:
        self.sl = layout.slices()
        self.width = layout.width
        self.dt = dt
        self.window_s = window_s
        self.dec = max(1, round(window_s / (n_points * dt)))
        self.cap = math.ceil(window_s / (self.dec * dt)) + 1
        self.clear()

    def clear(self) -> None:
        self.rows = np.zeros((0, self.width))
        self.agg = np.zeros((0, 7))
        self._partial = np.zeros((0, self.width))
        self.last_t = -math.inf
        self.version = 0  # bumped whenever sampled rows are added

    def push(self, rows: np.ndarray) -> int:
        """Append telemetry rows (oldest first); rows at or before ``last_t`` are skipped.
        Returns the number of new rows."""
        if rows.shape[0] == 0:
            return 0
        t = rows[:, self.sl["t"]][:, 0]
        rows = rows[t > self.last_t + 0.5 * self.dt]
        if rows.shape[0] == 0:
            return 0
        self.last_t = float(rows[-1, self.sl["t"].start])
        buf = np.concatenate([self._partial, rows]) if self._partial.shape[0] else rows
        nb = buf.shape[0] // self.dec
        if nb:
            full = buf[: nb * self.dec].reshape(nb, self.dec, self.width)
            self._partial = buf[nb * self.dec :].copy()
            sampled = np.nan_to_num(full[:, -1, :], nan=0.0, posinf=0.0, neginf=0.0)
            self.rows = np.concatenate([self.rows, sampled])[-self.cap :]
            self.version += 1
            self.agg = np.concatenate([self.agg, self._aggregate(full)])[-self.cap :]
        else:
            self._partial = buf.copy()
        return rows.shape[0]

    def _aggregate(self, full: np.ndarray) -> np.ndarray:
        sl = self.sl
        f, x, xd = full[..., sl["f"]], full[..., sl["x"]], full[..., sl["xd"]]
        x_Hd, x_hat = full[..., sl["x_Hd"]], full[..., sl["x_hat"]]
        ok = np.isfinite(f).all(-1) & np.isfinite(x).all(-1) & np.isfinite(xd).all(-1)
        with np.errstate(invalid="ignore"):
            fn2 = np.where(ok, np.sum(f * f, -1), 0.0)
            power = np.where(ok, np.abs(np.sum(f * xd, -1)), 0.0)
            e2 = np.where(ok & np.isfinite(x_Hd).all(-1), np.sum((x - x_Hd) ** 2, -1), 0.0)
            est_ok = np.isfinite(x_hat).all(-1) & np.isfinite(x_Hd).all(-1)
            est2 = np.where(est_ok, np.sum((x_hat - x_Hd) ** 2, -1), 0.0)
        out = np.empty((full.shape[0], 7))
        out[:, 0] = ok.sum(1)
        out[:, 1] = np.sqrt(fn2.max(1))
        out[:, 2] = fn2.sum(1)
        out[:, 3] = power.sum(1) * self.dt
        out[:, 4] = e2.sum(1)
        out[:, 5] = est2.sum(1)
        out[:, 6] = est_ok.sum(1)
        return out

    def field(self, name: str) -> np.ndarray:
        """(n, width) sampled values of a field ((n,) for t); non-finite stored as 0."""
        col = self.rows[:, self.sl[name]]
        return col[:, 0] if name == "t" else col

    def metrics(self) -> dict[str, float | None]:
        a = self.agg
        n = float(a[:, 0].sum()) if a.size else 0.0
        nest = float(a[:, 6].sum()) if a.size else 0.0
        return {
            "peak_abs_force": float(a[:, 1].max()) if n else 0.0,
            "rms_force": math.sqrt(a[:, 2].sum() / n) if n else 0.0,
            "human_work": float(a[:, 3].sum()) if n else 0.0,
            "tracking_rmse": math.sqrt(a[:, 4].sum() / n) if n else 0.0,
            "estimation_rmse": math.sqrt(a[:, 5].sum() / nest) if nest else None,
            "seconds": n * self.dt,
        }


class SessionHistories:
    """Both lanes' :class:`LaneHistory`, fed incrementally from ``session.telemetry``."""

    def __init__(self, session: Any) -> None:
        self.session = session
        self.lanes_ref: Any = None
        self.hist: dict[str, LaneHistory] = {}

    def poll(self) -> bool:
        """Fetch new rows; returns True if the window was cleared (session rebuilt)."""
        s = self.session
        lanes = s.lanes
        cleared = False
        if lanes is not self.lanes_ref:
            self.lanes_ref = lanes
            self.hist = {name: LaneHistory(lane.layout, s.dt) for name, lane in lanes.items()}
            cleared = True
        last = max((h.last_t for h in self.hist.values()), default=-math.inf)
        now = float(s.t)
        if now < last - 1e-9:  # time went backwards without a rebuild we saw: start over
            for h in self.hist.values():
                h.clear()
            last = -math.inf
            cleared = True
        span = WINDOW_S if not math.isfinite(last) else min(WINDOW_S, now - last + 5 * s.dt)
        if span <= 0:
            return cleared
        tel = s.telemetry(span)
        if s.lanes is not self.lanes_ref:  # rebuilt between our two reads: next poll
            return cleared
        for name, lt in tel.items():
            if name in self.hist:
                self.hist[name].push(lt.rows)
        return cleared


# ======================================================================================
# a lane's panel of charts
# ======================================================================================
def _series(label: str, color: str, width: float = 1.5, dash: list[int] | None = None) -> dict:
    s: dict[str, Any] = {"label": label, "stroke": color, "width": width}
    if dash:
        s["dash"] = dash
    return s


_T_SERIES = {"label": "t [s]"}
_SCALES = {"x": {"time": False, "auto": True}, "y": {"auto": True}}
_AXES = ({"size": 28}, {"size": 56})


def _step(v: float) -> float:
    """Spinner step: a tenth of the value's decade (0.1 for 1..9.9, 10 for 100..999)."""
    a = abs(v)
    return 10.0 ** (math.floor(math.log10(a)) - 1) if a > 0 and math.isfinite(a) else 0.01


def _fmt(v: float | None, unit: str, digits: int = 3) -> str:
    if v is None or not math.isfinite(v):
        return "–"
    return f"{v:.{digits}g} {unit}"


class LanePanel:
    """A dockable panel (viser ``gui.add_panel``) with one lane's charts and metrics."""

    def __init__(
        self, server: viser.ViserServer, session: Any, lane: str, dock_below: Any = None
    ) -> None:
        self.server = server
        self.lane = lane
        self._drawn: tuple[Any, int] = (None, -1)
        info = session.info
        self.nh, self.nq = info.n_human, info.nq
        self.fu, self.pu = info.force_unit, info.position_unit
        axes = ("x", "y", "z")[: self.nh] if self.nh > 1 else ("q",)
        self.axes = axes
        gui = server.gui
        self.panel = gui.add_panel()
        accent = HEX[lane]
        tab = self.panel.add_tab(LANE_TITLES[lane], viser.Icon.CHART_LINE)
        # Place the panel before it gets charts: a uPlot chart measures its width when it
        # mounts, and one mounted before its panel moved into a split stayed ~0 px wide
        # (seen in headless Chromium under load).
        if dock_below is not None:
            self.panel.dock_below(dock_below)
        with tab:
            gui.add_markdown(f"<span style='color:{accent}'>■</span> {LANE_BLURB[lane]}")
            self.metrics_md = gui.add_markdown("*waiting for data…*")
            empty = np.zeros(2)
            # human force
            if self.nh > 1:
                fser = [_series(f"f_{a}", c) for a, c in zip(axes, HEX["axes"], strict=False)]
                fser.append(_series("‖f‖", HEX["norm"], 2.0))
            else:
                fser = [_series("f", HEX["norm"], 2.0)]
            self.force_plot = gui.add_uplot(
                (empty,) * (len(fser) + 1),
                (_T_SERIES, *fser),
                title=f"Human force f [{self.fu}]",
                scales=_SCALES,
                axes=_AXES,
                height=CHART_H,
            )
            # intention, estimate and handle per axis
            self.pos_plots = []
            for i, a in enumerate(axes):
                ser = [_series("x_Hd", HEX["human"], 2.0), _series("x", accent, 1.5)]
                if lane == "intent":
                    ser.append(_series("x̂_Hd", HEX["estimate"], 1.5, [6, 4]))
                name = f"{a} [{self.pu}]" if self.nh > 1 else f"angle q [{self.pu}]"
                self.pos_plots.append(
                    gui.add_uplot(
                        (empty,) * (len(ser) + 1),
                        (_T_SERIES, *ser),
                        title=f"Intention vs handle: {name}",
                        scales=_SCALES,
                        axes=_AXES,
                        height=CHART_H,
                    )
                )
                del i
            tser = [_series(f"τ{j + 1}", HEX["joints"][j % 7], 1.2) for j in range(self.nq)]
            self.tau_plot = gui.add_uplot(
                (empty,) * (self.nq + 1),
                (_T_SERIES, *tser),
                title="Joint torques τ [N·m]",
                scales=_SCALES,
                axes=_AXES,
                height=CHART_H,
            )
            self.theta_plot = self.w_plot = None
            if lane == "intent":
                thser = [_series(f"θ̂{j + 1}", HEX["theta"][j], 1.5) for j in range(4)]
                self.theta_plot = gui.add_uplot(
                    (empty,) * 5,
                    (_T_SERIES, *thser),
                    title="Adaptive estimates θ̂_j (eq. 29)",
                    scales=_SCALES,
                    axes=_AXES,
                    height=CHART_H,
                )
                wser = [
                    _series(f"‖Ŵ‖ {a}", c, 1.5) for a, c in zip(axes, HEX["axes"], strict=False)
                ]
                self.w_plot = gui.add_uplot(
                    (empty,) * (self.nh + 1),
                    (_T_SERIES, *wser),
                    title="RBF weight norm ‖Ŵ_i‖ (eq. 17-18)",
                    scales=_SCALES,
                    axes=_AXES,
                    height=CHART_H,
                )

    def remove(self) -> None:
        self.panel.remove()

    def update(self, h: LaneHistory) -> None:
        """Push the charts; yields the GIL between charts (see :func:`_yield_gil`)."""
        if h.rows.shape[0] < 2 or (h is self._drawn[0] and h.version == self._drawn[1]):
            return  # nothing new (paused): send nothing
        self._drawn = (h, h.version)
        t = h.field("t")
        f = h.field("f")
        if self.nh > 1:
            fdata = (t, *f.T, np.linalg.norm(f, axis=1))
        else:
            fdata = (t, f[:, 0])
        self.force_plot.data = fdata
        _yield_gil()
        x_Hd, x = h.field("x_Hd"), h.field("x")
        x_hat = h.field("x_hat") if self.lane == "intent" else None
        for i, p in enumerate(self.pos_plots):
            cols = [x_Hd[:, i], x[:, i]]
            if x_hat is not None:
                cols.append(x_hat[:, i])
            p.data = (t, *cols)
            _yield_gil()
        self.tau_plot.data = (t, *h.field("tau").T)
        _yield_gil()
        if self.theta_plot is not None:
            self.theta_plot.data = (t, *h.field("theta").T)
        if self.w_plot is not None:
            self.w_plot.data = (t, *h.field("W_norm").T)
        m = h.metrics()
        pu = self.pu
        lines = [
            f"**Last {m['seconds']:.1f} s** · peak ‖f‖ **{_fmt(m['peak_abs_force'], self.fu)}**"
            f" · RMS ‖f‖ **{_fmt(m['rms_force'], self.fu)}**",
            f"human work ∫|f·ẋ|dt **{_fmt(m['human_work'], 'J')}**"
            f" · RMS ‖x − x_Hd‖ {_fmt(m['tracking_rmse'], pu)}",
        ]
        if self.lane == "intent":
            th = h.rows[-1, h.sl["theta"]]
            wn = h.rows[-1, h.sl["W_norm"]]
            lines.append(
                f"RMS ‖x̂_Hd − x_Hd‖ {_fmt(m['estimation_rmse'], pu)}"
                f" · θ̂ = [{', '.join(f'{v:.3g}' for v in th)}]"
                f" · ‖Ŵ‖ = [{', '.join(f'{v:.3g}' for v in wn)}]"
            )
        self.metrics_md.content = "  \n".join(lines)


# ======================================================================================
# controls
# ======================================================================================
# (field, label, hint, unit panda, unit wrist)
PARAM_FIELDS: tuple[tuple[str, str, str, str, str], ...] = (
    ("G_H", "G_H human stiffness", "limb stiffness (eq. 8)", "N/m", "N·m/rad"),
    ("C_H", "C_H human damping", "limb damping (eq. 8)", "N·s/m", "N·m·s/rad"),
    ("M_d", "M_d target inertia", "target impedance (eq. 7)", "kg", "kg·m²"),
    ("C_d", "C_d target damping", "target impedance (eq. 7)", "N·s/m", "N·m·s/rad"),
    ("G_d", "G_d target stiffness", "target impedance (eq. 7); 0 as in the paper", "N/m",
     "N·m/rad"),
    ("alpha", "α adaptation rate", "estimator rate (eq. 18), per second", "m/(N·s)",
     "rad/(N·m·s)"),
    ("p", "p RBF nodes", "network size (structural: restarts both lanes)", "", ""),
    ("dead_zone", "dead zone |f|", "adaptation pauses below this force (Remark 5)", "N",
     "N·m"),
)  # fmt: skip
NUMERIC = tuple(f[0] for f in PARAM_FIELDS)
LEGEND = (
    "<small>**Scene:** <span style='color:#8e44ad'>●</span> x_Hd, the human's intended "
    "position (wire sphere: where the handle is; x_Hd follows it smoothly) · "
    "<span style='color:#f39c12'>●</span> x̂_Hd, the robot's estimate (intent lane) · "
    "spring and arrow: the human's force on the handle, green → yellow → red "
    "(0 → 20 N Panda, 0 → 0.5 N·m wrist) · small sphere: the handle (TCP).</small>"
)


class ControlPanel:
    """Controls and status in viser's main control panel."""

    def __init__(
        self,
        server: viser.ViserServer,
        session: Any,
        stats: Callable[[], dict],
        on_robot_change: Callable[[], None],
        hist: Callable[[], dict[str, LaneHistory]],
    ) -> None:
        self.server = server
        self.session = session
        self.stats = stats
        self.on_robot_change = on_robot_change
        self.hist = hist
        self._last_recording: tuple[str, bytes] | None = None
        self._prev_stats: tuple[float, int, int, int] | None = None
        self._late_recent = 0.0
        self._synced: dict[str, Any] = {}
        self._params_ref: Any = None
        gui = server.gui
        gui.set_panel_label("HRI intent · Li & Ge 2014")

        # status, comparison and legend: their own panel (docked by DemoView)
        self.status_panel = gui.add_panel()
        with self.status_panel.add_tab("Status", viser.Icon.ACTIVITY):
            self.status_md = gui.add_markdown("starting…")
            self.compare_md = gui.add_markdown("")
            gui.add_markdown(LEGEND)

        self.msg_md = gui.add_markdown("")
        self.btn_pause = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
        self.btn_reset = gui.add_button("Reset", icon=viser.Icon.REFRESH, color="gray")
        self.robot_dd = gui.add_dropdown(
            "Robot", ("panda", "wrist"), initial_value=session.robot,
            hint="panda: 7-DOF Franka (3 human axes); wrist: the paper's 1-DOF wrist",
        )  # fmt: skip

        with gui.add_folder("Autoplay a scenario", expand_by_default=True):
            names = tuple(session.scenario_names()) or ("(none)",)
            self.scenario_dd = gui.add_dropdown("Scenario", names, initial_value=names[0])
            self.btn_play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY)
            self.btn_stop_auto = gui.add_button("Stop autoplay", color="gray")

        with gui.add_folder("Record the human's intention", expand_by_default=True):
            self.btn_rec = gui.add_button("Record", icon=viser.Icon.PLAYER_RECORD, color="red")
            self.btn_rec_stop = gui.add_button(
                "Stop & download CSV", icon=viser.Icon.DOWNLOAD, disabled=True
            )
            self.btn_dl = gui.add_button("Download last recording", disabled=True, color="gray")

        with gui.add_folder("Parameters", expand_by_default=False):
            p = session.target_params
            self.inputs: dict[str, Any] = {}
            for key, label, hint, _u1, _u2 in PARAM_FIELDS:
                val = getattr(p, key)
                if key == "p":
                    self.inputs[key] = gui.add_number(label, int(val), step=1, hint=hint)
                else:
                    h = gui.add_number(label, float(val), step=_step(float(val)), hint=hint)
                    h.precision = 6  # typed values keep their digits (step sets the spinner)
                    self.inputs[key] = h
            self.inner_dd = gui.add_dropdown(
                "Inner loop", ("adaptive", "model_based"), initial_value=p.inner_loop,
                hint="adaptive robust controller (eq. 28-29) or computed torque with the model",
            )  # fmt: skip
            self.teach_cb = gui.add_checkbox(
                "Teaching mode", p.teaching_mode,
                hint="Panda: bound the handle speed to 0.25 m/s (ISO/TS 15066 reduced speed)",
            )  # fmt: skip
            self.units_md = gui.add_markdown("")
            self.btn_apply = gui.add_button("Apply", icon=viser.Icon.CHECK)
            self.btn_revert = gui.add_button("Revert to running values", color="gray")
        self._sync_params(force=True)

        self.btn_pause.on_click(self._pause_clicked)
        self.btn_reset.on_click(lambda _e: self._guard(self._reset))
        self.robot_dd.on_update(self._robot_selected)
        self.btn_play.on_click(lambda _e: self._guard(self._play))
        self.btn_stop_auto.on_click(lambda _e: self._guard(self._stop_autoplay))
        self.btn_rec.on_click(lambda _e: self._guard(self._record))
        self.btn_rec_stop.on_click(lambda e: self._guard(lambda: self._stop_record(e.client)))
        self.btn_dl.on_click(lambda e: self._guard(lambda: self._download(e.client)))
        self.btn_apply.on_click(lambda _e: self._guard(self._apply))
        self.btn_revert.on_click(lambda _e: self._guard(lambda: self._sync_params(force=True)))

    # ---------------------------------------------------------------- messages
    def info(self, text: str) -> None:
        self.msg_md.content = f"ℹ️ {text}" if text else ""

    def error(self, text: str) -> None:
        if len(text) > 320:
            text = text[:320] + "…"
        self.msg_md.content = f"<span style='color:#c0392b'>**⚠ {text}**</span>"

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
            self.robot_dd.value = self.session.robot
            return
        self.on_robot_change()
        self._sync_params(force=True)
        self.info(f"switched to the {robot}; both lanes restarted at rest")

    def _play(self) -> None:
        name = self.scenario_dd.value
        robot_before = self.session.robot
        out = self.session.play_scenario(name)
        if self.session.robot != robot_before:
            self.on_robot_change()
        self._sync_params(force=True)
        self.info(f"playing {out['scenario']} ({out['duration_s']:.0f} s, {out['robot']})")

    def _stop_autoplay(self) -> None:
        lat = self.session.latest()
        if lat.get("autoplay") is None:
            self.info("no autoplay is running")
            return
        self.session.set_handle(lat["x_Hd"], source="browser")  # any handle input stops it
        self.info("autoplay stopped; the handle holds the current intention")

    def _record(self) -> None:
        if self.session.recording is not None:
            self.info("already recording")
            return
        rid = self.session.start_recording()
        self.btn_rec_stop.disabled = False
        self.btn_rec.disabled = True
        self.info(f"recording x_Hd(t) as {rid}")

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
        if not changes:
            self.info("nothing changed")
            return
        try:
            self.session.update_params(changes)
        except ConfigError as exc:
            self._sync_params(force=True)  # state unchanged: show what is running
            self.error(f"nothing was changed: {exc}")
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
                    h.step = _step(new)
            self._synced[key] = new
        if force or self.inner_dd.value == self._synced.get("inner_loop", self.inner_dd.value):
            self.inner_dd.value = p.inner_loop
        self._synced["inner_loop"] = p.inner_loop
        teach = bool(getattr(p, "teaching_mode", False))
        if force or self.teach_cb.value == self._synced.get("teaching_mode", teach):
            self.teach_cb.value = teach
        self._synced["teaching_mode"] = teach
        panda = self.session.robot == "panda"
        units = ", ".join(f"{k}: {u1 if panda else u2}" for k, _l, _h, u1, u2 in PARAM_FIELDS if u1)
        self.units_md.content = (
            f"<small>Units ({self.session.robot}): {units}. Values are checked on the server; "
            "continuous ones ramp in over 0.5 s; p, the inner loop and teaching mode "
            "restart both lanes."
            "</small>"
        )

    def update(self, lat: dict[str, Any]) -> None:
        """Status line, flags, button states (called by the 20 Hz panel refresh) from
        ``lat`` = ``session.latest()``."""
        s = self.session
        self._sync_pause()
        if self.robot_dd.value != s.robot:
            self.robot_dd.value = s.robot
        self._sync_params()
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
            f"**t = {lat['t']:.1f} s** · RTF **{rtf:.2f}** · late ticks "
            f"{100 * self._late_recent:.1f} % (last s), "
            f"{100 * float(st.get('late_fraction', 0)):.2f} % total · "
            f"tick {float(st.get('tick_time_us_median', 0)):.0f} µs"
        ]
        behind = (
            bool(st.get("behind"))
            or (not lat["paused"] and 0.0 < rtf < 0.95)
            or self._late_recent > 0.05
            or getattr(self, "_resync_recent", 0) > 0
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
        parts.append(extra)
        for name in ("fixed", "intent"):
            rec = lat["lanes"].get(name)
            flags = ", ".join(rec["flag_names"]) if rec and rec["flag_names"] else "ok"
            color = "#c0392b" if flags != "ok" else "#27ae60"
            parts.append(f"{LANE_TITLES[name]}: <span style='color:{color}'>{flags}</span>")
        self.status_md.content = "  \n".join(parts)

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
                self.compare_md.content = (
                    f"**Human effort, last {min(mf['seconds'], WINDOW_S):.0f} s**, intention "
                    f"estimation vs fixed rest: RMS ‖f‖ {_fmt(mi['rms_force'], fu)} vs "
                    f"{_fmt(mf['rms_force'], fu)} (**{-red:+.0f} %**)"
                    + (f"; human work **{-wred:+.0f} %**" if math.isfinite(wred) else "")
                )
            else:
                self.compare_md.content = (
                    "*Drag the purple handle (or play a scenario) and compare how hard the "
                    "human has to pull in each lane.*"
                )
