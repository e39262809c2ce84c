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
from typing import Any, TypedDict

import numpy as np
import viser
from viser import uplot

from hri_core.telemetry_layout import Layout

from .display import clean, fmt, fmt_list, y_scale
from .live_protocol import LiveSessionLike
from .viz_assets import HEX, LANE_HEX

WINDOW_S = 15.0  # [s] shown in the charts and used for the running metrics
N_POINTS = 300  # samples per series (15 s at 20 Hz); ~2.4 MB/s to each browser (Panda)
CHART_H = 150  # [px]
LAG_REFETCH_S = 1.0  # [s] a window this far behind the session clock is fetched anew
# How the demo presents a lane, by its rest policy: title, the 3D view's subtitle, the
# chart tab's blurb, and the trade-off in a few words (for the lane picker).
REST_TEXT: dict[str, tuple[str, str, str, str]] = {
    "fixed": (
        "Fixed-rest impedance",
        "rest = start position x₀",
        "Rest position x_d = x₀ (where the hand started): the robot is a load; the human "
        "must pull it all the way.",
        "steady (its damping C_d filters tremor), but the human pulls the whole load",
    ),
    "intent": (
        "Intention estimation (paper)",
        "rest = estimate x̂_Hd",
        "Rest position x_d = x̂_Hd, the RBF network's estimate of the human's intention "
        "(eq. 11-18) as printed, tracked by the adaptive controller (eq. 28-29).",
        "least effort near the humans it was tuned for; chatters with stiff, heavy or noisy humans",
    ),
    "intent_robust": (
        "Robust intention estimation",
        "rest = passive point moved by x̂_Hd",
        "The network's rate drives a passive rest point (a virtual mass on a damper, "
        "leashed to the handle; docs/robust_intent.md), tracked by the adaptive "
        "controller (eq. 28-29); on the Panda the arm's own model feeds its inertia "
        "forward.",
        "much less effort for any passive human; follows fast motions more slowly",
    ),
    "variable_admittance": (
        "Variable admittance",
        "rest = x₀, damping follows the motion",
        "Rest position x_d = x₀; the damping C of (7) falls while the human accelerates "
        "and rises while they decelerate (Duchaine & Gosselin 2007; Lecours et al. 2012; "
        "docs/baselines.md).",
        "lighter to start a motion, steady when stopping; between fixed and intent",
    ),
}


def lane_text(slot: Any) -> tuple[str, str, str, str]:
    """(title, subtitle, blurb, trade-off) of the lane an arm runs (an
    :class:`app.live_reader.LaneSlot`); a lane configured from a policy (``set``
    overrides) carries its own name in the title."""
    title, subtitle, blurb, trade = REST_TEXT.get(
        slot.rest, (slot.name, f"rest policy {slot.rest}", slot.description, slot.description)
    )
    if slot.name != slot.rest:
        title = f"{title} · {slot.name}"
        if slot.description:
            blurb = f"{blurb} This lane: {slot.description}."
    return title, subtitle, blurb, trade


def lane_key(slots: Any) -> tuple[str, ...]:
    """The lanes the arms run, left then right (``slots``: LaneSlot or dict values)."""
    return tuple(v["name"] if isinstance(v, dict) else v.name for v in slots.values())


def estimating(slot: Any) -> bool:
    """The lane's rest point comes from an intention estimate (x̂_Hd, Ŵ are its own)."""
    return str(slot.rest).startswith("intent")


# ======================================================================================
# decimated telemetry window
# ======================================================================================


def _yield_gil() -> None:
    """Let a waiting thread (the 1 kHz physics thread) take Python's GIL now rather than
    at the end of the interpreter's switch interval: chart updates are long stretches of
    Python work, and physics ticks late behind them otherwise (benchmarks/bench_live.py)."""
    time.sleep(0)


class WindowMetrics(TypedDict):
    """:meth:`LaneHistory.metrics`: effort and errors over the charts' window (SI)."""

    peak_abs_force: float  # [N] or [N·m]
    rms_force: float
    human_work: float  # [J]
    tracking_rmse: float  # [m] or [rad]
    estimation_rmse: float | None  # None: the lane has no estimate (fixed rest)
    seconds: float  # [s] the window's length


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

    def metrics(self) -> WindowMetrics:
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

    def __init__(self, session: LiveSessionLike) -> None:
        self.session = session
        self.lanes_ref: Any = None
        self.hist: dict[str, LaneHistory] = {}
        self.resets_seen = getattr(session, "resets", 0)

    def poll(self) -> bool:
        """Fetch new rows; returns True if the window was cleared (session rebuilt)."""
        s = self.session
        lanes = s.lanes
        cleared = False
        if lanes is not self.lanes_ref:
            self.lanes_ref = lanes
            self.hist = {name: LaneHistory(lane.layout, s.dt) for name, lane in lanes.items()}
            cleared = True
        resets = getattr(s, "resets", 0)
        if resets != self.resets_seen:  # a cheap reset (t back to 0): a fresh window
            self.resets_seen = resets
            for h in self.hist.values():
                h.clear()
            cleared = True
        last = max((h.last_t for h in self.hist.values()), default=-math.inf)
        now = float(s.t)
        # Time went backwards without a rebuild we saw, or the window lags the session's
        # clock (missed rows: the charts would show another time than the status line):
        # start over from the session's own window.
        if now < last - 1e-9 or (math.isfinite(last) and now - last > LAG_REFETCH_S):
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
def _series(
    label: str, color: str, width: float = 1.5, dash: tuple[float, ...] | None = None
) -> uplot.Series:
    s: uplot.Series = {"label": label, "stroke": color, "width": width}
    if dash:
        s["dash"] = dash
    return s


_T_SERIES: uplot.Series = {"label": "t [s]"}
_X_SCALE: uplot.Scale = {"time": False, "auto": True}


def _scales(unit: str, center: float = 0.0) -> dict[str, uplot.Scale]:
    """x: seconds; y: autoscaled, never narrower than the unit's minimum span."""
    return {"x": _X_SCALE, "y": y_scale(unit, center)}


_AXES: tuple[uplot.Axis, ...] = ({"size": 28}, {"size": 56})


def step_for(v: float) -> float:
    """Spinner step: a tenth of the value's decade (0.1 for 1..9.9, 10 for 100..999)."""
    a = abs(v)
    return 10.0 ** (math.floor(math.log10(a)) - 1) if a > 0 and math.isfinite(a) else 0.01


class LanePanel:
    """A dockable panel (viser ``gui.add_panel``) with one lane's charts and metrics."""

    def __init__(
        self,
        server: viser.ViserServer,
        session: LiveSessionLike,
        lane: str,
        dock_below: Any = None,
        width: float | None = None,
    ) -> None:
        self.server = server
        self.lane = lane
        self._drawn: tuple[Any, int] = (None, -1)
        info = session.info
        self.nh, self.nq = info.n_human, info.nq
        self.fu, self.pu = info.force_unit, info.position_unit
        axes = ("x", "y", "z")[: self.nh] if self.nh > 1 else ("q",)
        home = np.asarray(session.home, dtype=float)  # the position charts centre here
        self.axes = axes
        gui = server.gui
        self.panel = gui.add_panel()
        accent = LANE_HEX[lane]
        slot = session.slots[lane]
        title, _sub, blurb, _trade = lane_text(slot)
        self.estimating = estimating(slot)
        tab = self.panel.add_tab(title, viser.Icon.CHART_LINE)
        # Place the panel before it gets charts: a uPlot chart measures its width when it
        # mounts, and one mounted before its panel moved into a split stayed ~0 px wide
        # (seen in headless Chromium under load).
        if dock_below is not None:
            self.panel.dock_below(dock_below)
        else:  # the first of the right-hand column
            self.panel.dock_right()
            if width is not None:
                self.panel.set_width(width)
        with tab:
            gui.add_markdown(f"<span style='color:{accent}'>■</span> {blurb}")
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
                scales=_scales(self.fu),
                axes=_AXES,
                height=CHART_H,
            )
            # intention, estimate and handle per axis
            self.pos_plots = []
            for i, a in enumerate(axes):
                ser = [_series("x_Hd", HEX["human"], 2.0), _series("x", accent, 1.5)]
                if self.estimating:
                    ser.append(_series("x̂_Hd", HEX["estimate"], 1.5, (6, 4)))
                name = f"{a} [{self.pu}]" if self.nh > 1 else f"angle q [{self.pu}]"
                self.pos_plots.append(
                    gui.add_uplot(
                        (empty,) * (len(ser) + 1),
                        (_T_SERIES, *ser),
                        title=f"Intention vs handle: {name}",
                        scales=_scales(self.pu, float(home[i])),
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
                scales=_scales("N·m"),
                axes=_AXES,
                height=CHART_H,
            )
            self.theta_plot = self.w_plot = None
            if self.estimating:
                thser = [_series(f"θ̂{j + 1}", HEX["theta"][j], 1.5) for j in range(4)]
                self.theta_plot = gui.add_uplot(
                    (empty,) * 5,
                    (_T_SERIES, *thser),
                    title="Adaptive estimates θ̂_j (eq. 29)",
                    scales=_scales(""),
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
                    scales=_scales(""),
                    axes=_AXES,
                    height=CHART_H,
                )

    def remove(self) -> None:
        self.panel.remove()

    def _push(self, plot: Any, t: np.ndarray, cols: list[np.ndarray], unit: str) -> None:
        """Chart data, with residues below the display threshold as 0 (the chart's
        y-scale keeps its minimum span by itself: :func:`app.display.y_scale`)."""
        plot.data = (t, *(clean(c, unit) for c in cols))

    def update(self, h: LaneHistory) -> None:
        """Push the charts; yields the GIL between charts (see :func:`_yield_gil`)."""
        if h.rows.shape[0] < 2 or (h is self._drawn[0] and h.version == self._drawn[1]):
            return  # nothing new (paused): send nothing
        self._drawn = (h, h.version)
        t = h.field("t")
        f = h.field("f")
        fu, pu = self.fu, self.pu
        fcols = [*f.T, np.linalg.norm(f, axis=1)] if self.nh > 1 else [f[:, 0]]
        self._push(self.force_plot, t, fcols, fu)
        _yield_gil()
        x_Hd, x = h.field("x_Hd"), h.field("x")
        x_hat = h.field("x_hat") if self.estimating else None
        for i, p in enumerate(self.pos_plots):
            cols = [x_Hd[:, i], x[:, i]]
            if x_hat is not None:
                cols.append(x_hat[:, i])
            self._push(p, t, cols, pu)
            _yield_gil()
        self._push(self.tau_plot, t, list(h.field("tau").T), "N·m")
        _yield_gil()
        if self.theta_plot is not None:
            self._push(self.theta_plot, t, list(h.field("theta").T), "")
        if self.w_plot is not None:
            self._push(self.w_plot, t, list(h.field("W_norm").T), "")
        m = h.metrics()
        lines = [
            f"**Last {m['seconds']:.1f} s** · peak ‖f‖ **{fmt(m['peak_abs_force'], fu)}**"
            f" · RMS ‖f‖ **{fmt(m['rms_force'], fu)}**",
            f"human work ∫|f·ẋ|dt **{fmt(m['human_work'], 'J')}**"
            f" · RMS ‖x − x_Hd‖ {fmt(m['tracking_rmse'], pu)}",
        ]
        if self.estimating:
            th = h.rows[-1, h.sl["theta"]]
            wn = h.rows[-1, h.sl["W_norm"]]
            lines.append(
                f"RMS ‖x̂_Hd − x_Hd‖ {fmt(m['estimation_rmse'], pu)}"
                f" · θ̂ = {fmt_list(th)} · ‖Ŵ‖ = {fmt_list(wn)}"
            )
        self.metrics_md.content = "  \n".join(lines)
