"""The browser demo's 3D scene and the glue to its panels: :class:`DemoView`.

Layout (scene world frame, z up): the "fixed" lane's arm stands at y = -0.55 m (left as
seen from the default camera), the "intent" lane's at y = +0.55 m, both facing +x; each
arm's plant frame is the world frame shifted by that offset. One draggable handle sits
between them: its displacement d from its start pose is the human's intended
displacement, and both lanes get the same target x_Hd = home + d (plant frame), drawn at
the same place relative to each arm.

- Panda: the handle is a translation gizmo (no rotations: the human axes are the TCP
  position), 0.2 m above the start position of the TCPs, centred between the arms.
- Wrist: the handle is a single rotation ring about the hinge axis, carrying a purple
  copy of the plate: turning the ring by θ asks for a wrist angle home + θ, and the ring's
  plate shows it, turning about the same (-y) axis and in the same sense as the plates.
  A rotation is what a wrist does, so it beats mapping a slide to an angle.

Per arm: a purple sphere at the target x_Hd, a faint wire sphere at the handle's goal
(x_Hd follows the goal smoothly, see ``INTENT_OMEGA`` in session.py), a zig-zag spring
from the target to the TCP coloured green → yellow → red by the human force (0..20 N
Panda, 0..0.5 N·m wrist), an arrow of the force at the TCP, and on the intent arm an
amber ghost sphere at the estimate x̂_Hd.

Browser drags go to ``session.set_handle(..., source="browser", hold=True,
owner="browser:<client id>")``: one client drives at a time (another gets HandleBusy,
shown in the controls, and its gizmo snaps back to the server's handle), and the drag
ends with ``release_handle``. A browser sends nothing while the mouse holds the gizmo
still, so the hold is renewed from :meth:`update_scene` while that client stays
connected; a closed tab or a lost connection lets the simulated human let go
(``HANDLE_TIMEOUT_S`` in session.py). Server-side moves (REST, autoplay) fire no
``on_update``: :meth:`update_scene` moves the gizmo to ``latest()["handle"]`` whenever no
drag is in progress.

Threads: :meth:`update_scene` (~60 Hz) and :meth:`update_panels` (~20 Hz) may run on
other threads than viser's callbacks; one re-entrant lock serialises this object. Each
update reads the session once (``latest()`` ~70 µs, or an incremental ``telemetry``);
nothing here touches the lanes' MuJoCo data (the Panda is posed with a private MjData).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any, Literal

import numpy as np
import viser
import viser.transforms as vtf

from hri_core.errors import ConfigError

from . import viz_assets as va
from .controls import ControlPanel
from .framing import FILL, frame
from .live_protocol import LaneRecord, LatestSnapshot, LiveSessionLike, StatsSnapshot
from .panels import LaneHistory, LanePanel, SessionHistories, lane_key, lane_text

PANEL_W = 390  # [px] width of the two docked columns
LANE_Y = {"fixed": -0.55, "intent": 0.55}  # [m] base of each arm, scene y
PANDA_HANDLE_LIFT = 0.2  # [m] handle above the TCPs' start height
FORCE_FULL = {"panda": 20.0, "wrist": 0.5}  # [N], [N·m]: red at this magnitude
ARROW_GAIN = {"panda": 0.04, "wrist": 0.6}  # [m per N], [m per N·m]
ARROW_MAX = 0.6  # [m]
DRAG_MAX_STILL_S = 30.0  # [s] a drag with no browser event for this long is let go
# wrist drawing (the plant's plate is 0.1 m; drawn larger so it reads at arm scale)
WRIST_HINGE_Z = 0.45  # [m]
WRIST_PLATE = (0.30, 0.10, 0.02)  # [m] length (along the lever), width, thickness
WRIST_AXIS = (0.0, -1.0, 0.0)  # the URDF's joint axis: q > 0 lifts the plate's tip
# The camera looks from this side (camera minus target, any length) ...
VIEW_DIRECTION = {"panda": (1.4, -0.45, 0.5), "wrist": (0.9, -1.1, 0.45)}
# ... and frames this box [m] (scene frame): both arms on their plinths, their reach
# with the handle moved ±0.4 m, and the lane labels above them (issue #14, item 3).
FRAME_BOX = {
    "panda": ((-0.3, -0.95, 0.0), (0.8, 0.95, 1.3)),
    "wrist": ((-0.25, -0.8, 0.0), (0.45, 0.8, 1.0)),
}
DEFAULT_ASPECT = 578 / 768  # the 3D canvas between the side panels at 1366×768
# In a window narrower than about 576 CSS px (a phone held upright) viser lays its
# controls over the 3D view: a 266 px wide panel at the right from PHONE_PANEL_TOP of the
# height down (measured in headless Chromium at 375×667, 390×660, 540×800 and 575×800,
# December 2026; 590 px wide: the desktop layout). The camera report gives the canvas's
# drawing-buffer size (CSS px × the device's pixel ratio × viser's adaptive factor), not
# the window's CSS width, so the rule is by shape: a canvas narrower than
# PORTRAIT_ASPECT (phones upright: 0.45-0.59 in a browser, below the bars) frames the
# arms in its top TOP_WINDOW, the band whose fill (app.framing.FILL) ends at the
# panel's top; so does a narrow desktop canvas (beside both columns: 0.2-0.35), where
# the arms move up at the same size. The camera is tilted, not moved, so the arms are
# seen from the same side; the price is size on the squarer canvases (the scene with
# its raised titles, against a full-canvas framing's width; tests/test_framing.py):
# 0.72-1.0 at aspect 0.46-0.56, 0.69-0.78 at 0.59. Canvases from 0.6 (800×600 with the
# lane column on its rail: 0.61) are framed as before.
PORTRAIT_ASPECT = 0.6
PHONE_PANEL_TOP = 0.4  # viser's phone panel's top edge, from the canvas's top / height
TOP_WINDOW = PHONE_PANEL_TOP * 2.0 / (1.0 + FILL)  # 0.42
TITLE_HEIGHT = 0.12  # [m] a raised title's text above its anchor, at a phone's scale
FRAME_SETTLE_S = 4.0  # [s] after connecting, the view is framed again on every report
OURS_KEPT = 8  # camera positions remembered per client (our recent framings)
MAX_AUTO_REFRAMES = 6  # per client, while settling (a resize under our view: always)
# A 3D canvas narrower than this aspect (width / height) between the two docked columns
# cannot show the two lane labels side by side (1152×864: 0.43, the labels overlap;
# 1280×720: 0.69, they do not), so the lane column is minimized to its rail for such a
# window; it is expanded again for a window whose canvas, with the rail, is at least
# EXPAND_ASPECT (1366×768: 1.22). Aspect, not pixels: a camera report's pixel size is
# the drawing buffer's, scaled by the device's pixel ratio and viser's adaptive DPR.
NARROW_ASPECT = 0.55
EXPAND_ASPECT = 1.0
# The two lane titles, side by side, need about 350 px of canvas width (December 2026,
# headless Chromium: "Fixed-rest impedance" 155 px, "Robust intention estimation" 195 px);
# 800×600 with the lane column on its rail (canvas aspect 0.61) and a portrait tablet,
# 768×1024 (0.33), have about 340 px, and the titles overlapped. While any client's canvas
# is narrower than STACK_ASPECT, the right-hand lane's title and subtitle are raised by
# LABEL_STACK [m] above the left-hand one's, so they cannot overlap at any width; they
# come down again when every canvas is at least UNSTACK_ASPECT (1366×768: 0.75, 1280×720:
# 0.68, side by side). Raised labels read well at any width, so a narrow client decides
# for every client of a server.
STACK_ASPECT = 0.66
UNSTACK_ASPECT = 0.72
# Stacked above their arms, the titles still run off a canvas narrower than about 300 px
# (1024×768 with both columns open: 237 px; a 640 px half-screen window: ~220 px), where
# the arms stand less than 100 px apart: while any canvas is narrower than CENTER_WIDTH
# [px], the stacked labels move LABEL_INWARD of the way from their arms to the scene's
# centre line, back again once every canvas is at least UNCENTER_WIDTH [px] wide.
CENTER_WIDTH = 300
UNCENTER_WIDTH = 330
LABEL_INWARD = 0.8
# Centred, a title still runs off a canvas narrower than itself (a 600 px window: ~165 px;
# "Robust intention estimation" is 195 px at its font scale): there the lane labels'
# fonts shrink so that the widest label, estimated at LABEL_PX_PER_CHAR [px] per
# character at font scale 1 (headless Chromium, December 2026: 5.4-5.7), takes at most
# LABEL_FIT of the thinnest canvas; not below MIN_LABEL_SCALE of their size, in steps of
# LABEL_SCALE_STEP, and they grow back only once LABEL_REGROW times less width would
# still allow it (so a resize by a few pixels, or viser's adaptive resolution stepping,
# does not rewrite every label back and forth). The widths are drawing-buffer pixels
# (see PORTRAIT_ASPECT): on a screen with a pixel ratio of 2 the labels centre and
# shrink only in canvases half as wide in CSS px as these thresholds say.
LABEL_PX_PER_CHAR = 5.8
LABEL_FIT = 0.9
MIN_LABEL_SCALE = 0.5
LABEL_SCALE_STEP = 0.05
LABEL_REGROW = 1.05
LABEL_Z = {"panda": 1.12, "wrist": 0.85}  # [m] the lane labels' anchor above the plinth
LABEL_STACK = {"panda": 0.4, "wrist": 0.34}  # [m] the right-hand lane's, raised by this
# each lane's labels: (node name, anchor, font scale)
LANE_LABEL_STYLE: tuple[tuple[str, Literal["bottom-center", "top-center"], float], ...] = (
    ("title", "bottom-center", 1.35),
    ("subtitle", "top-center", 0.9),
)
# one lane's drawing state: q, x, x_Hd, x̂_Hd (None in the fixed lane), f
_LaneState = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None, np.ndarray]


def label_height(robot: str, lane: str, stacked: bool) -> float:
    """[m] Height above its plinth of ``lane``'s label anchor (the title above it, the
    subtitle below); ``stacked``: the right-hand lane's raised (:data:`STACK_ASPECT`)."""
    raised = stacked and lane == "intent"
    return LABEL_Z[robot] + (LABEL_STACK[robot] if raised else 0.0)


def label_position(
    robot: str, lane: str, stacked: bool, centered: bool
) -> tuple[float, float, float]:
    """[m] ``lane``'s label anchor in its arm's frame: above the plinth
    (:func:`label_height`), or, ``centered``, stacked and moved toward the scene's centre
    line (:data:`CENTER_WIDTH`)."""
    y = -LANE_Y[lane] * LABEL_INWARD if centered else 0.0
    return (0.0, y, label_height(robot, lane, stacked or centered))


def label_scale(width: float, labels: Sequence[tuple[str, float]]) -> float:
    """Factor on the lane labels' font scales for a canvas ``width`` [px] wide, given the
    labels as ``(text, font scale)``: 1 where the widest fits in :data:`LABEL_FIT` of it,
    else the largest multiple of :data:`LABEL_SCALE_STEP` that fits, at least
    :data:`MIN_LABEL_SCALE` (an unknown width, ``inf``: 1)."""
    widest = max((len(text) * LABEL_PX_PER_CHAR * scale for text, scale in labels), default=0.0)
    if widest <= 0.0 or not width * LABEL_FIT < widest:
        return 1.0
    steps = math.floor(width * LABEL_FIT / widest / LABEL_SCALE_STEP + 1e-9)
    return max(MIN_LABEL_SCALE, min(1.0, steps * LABEL_SCALE_STEP))


def frame_points(robot: str) -> np.ndarray:
    """The 8 corners of ``FRAME_BOX[robot]``."""
    lo, hi = (np.asarray(v, dtype=float) for v in FRAME_BOX[robot])
    return np.array([[(lo, hi)[i >> k & 1][k] for k in range(3)] for i in range(8)])


def _light(scene: Any) -> None:
    """Light the scene without an environment map. viser's default image-based lighting
    prefilters its HDRI on the GPU when the first lit mesh appears; in a browser without
    a GPU (software WebGL, SwiftShader) that was one GPU task of 8-11 s that froze the
    page and held back the 3D view's labels (measured in headless Chromium 156, December
    2026). A hemisphere light with viser's default lights looks the same here."""
    scene.configure_environment_map(hdri=None)
    scene.add_light_hemisphere(
        "/lights/sky", sky_color=(255, 255, 255), ground_color=(110, 110, 120), intensity=2.0
    )


def view_rows(aspect: float) -> tuple[float, float]:
    """The band of a canvas of ``aspect`` (width/height) that the arms are framed in, as
    ``rows`` of :func:`app.framing.frame` (-1 its bottom, 1 its top): its top
    :data:`TOP_WINDOW` on a portrait canvas (:data:`PORTRAIT_ASPECT`), else all of it."""
    if aspect < PORTRAIT_ASPECT:
        return (1.0 - 2.0 * TOP_WINDOW, 1.0)
    return (-1.0, 1.0)


def framed_points(robot: str, aspect: float) -> np.ndarray:
    """(N, 3) [m] what a canvas of ``aspect`` frames: ``FRAME_BOX``'s corners, and on a
    portrait canvas (:func:`view_rows`), narrower than STACK_ASPECT so its labels are
    stacked, the raised titles above the box too (their anchors and TITLE_HEIGHT)."""
    pts = frame_points(robot)
    if view_rows(aspect) == (-1.0, 1.0):
        return pts
    top = label_height(robot, "intent", True) + TITLE_HEIGHT
    return np.vstack([pts, [[0.0, LANE_Y[lane], top] for lane in LANE_Y]])


def camera_for(robot: str, fov_v: float, aspect: float) -> tuple[np.ndarray, np.ndarray]:
    """``(position, look_at)`` framing both arms of ``robot`` (:func:`framed_points`) on
    a canvas of ``aspect``, in its :func:`view_rows`."""
    direction = np.asarray(VIEW_DIRECTION[robot])
    pts = framed_points(robot, aspect)
    return frame(pts, direction, fov_v, aspect, rows=view_rows(aspect))


def _f(v: Any) -> np.ndarray | None:
    """A list from ``latest()`` (None for non-finite) → array, or None if incomplete."""
    if v is None or any(e is None for e in v):
        return None
    return np.asarray(v, dtype=float)


class _Arms:
    """Scene nodes of both lanes' arms and overlays. Everything that moves is shared
    between the two lanes (a batched mesh with one instance per lane, one line-segment
    set for both springs), so a frame is ~25 property writes for the Panda, not ~60: at
    ~30-50 µs per write in viser 1.1.1 that is the cost that matters."""

    LANES = ("fixed", "intent")

    def __init__(self, view: DemoView) -> None:
        self.view = view
        sc = view.server.scene
        robot = view.robot
        self.robot = robot
        self.offsets = np.array([[0.0, LANE_Y[lane], 0.0] for lane in self.LANES])
        accents = np.array([va.FIXED, va.INTENT], dtype=np.uint8)
        slots = view.session.slots
        self.labels: dict[str, list[Any]] = {}  # per lane: its title and subtitle
        self.stacked: bool = view._labels_stacked  # stack_labels
        self.centered: bool = view._labels_centered
        texts = {lane: lane_text(slots[lane]) for lane in self.LANES}
        self.texts: list[tuple[str, float]] = [  # every lane label: (text, font scale)
            (text, scale)
            for lane in self.LANES
            for text, (_n, _a, scale) in zip(texts[lane][:2], LANE_LABEL_STYLE, strict=True)
        ]
        self.scale = label_scale(view.thinnest_width(), self.texts)  # stack_labels
        for lane, off, acc in zip(self.LANES, self.offsets, accents, strict=True):
            title, subtitle, _blurb, _trade = texts[lane]
            root = f"/demo/{lane}"
            sc.add_frame(root, show_axes=False, position=off)
            at = label_position(robot, lane, self.stacked, self.centered)
            self.labels[lane] = [  # the title above the anchor, the subtitle below it
                sc.add_label(
                    f"{root}/{name}",
                    text,
                    position=at,
                    anchor=anchor,
                    font_screen_scale=scale * self.scale,
                )
                for (name, anchor, scale), text in zip(
                    LANE_LABEL_STYLE, (title, subtitle), strict=True
                )
            ]
            sc.add_cylinder(
                f"{root}/plinth",
                radius=0.22,
                height=0.02,
                color=(int(acc[0]), int(acc[1]), int(acc[2])),
                position=(0.0, 0.0, -0.011),
                cast_shadow=False,
            )
            if robot == "wrist":
                hz = WRIST_HINGE_Z
                sc.add_cylinder(
                    f"{root}/post",
                    radius=0.03,
                    height=hz,
                    color=va.ARM_JOINT,
                    position=(-0.06, 0.0, hz / 2),
                )
                sc.add_box(
                    f"{root}/arm",
                    color=va.ARM_JOINT,
                    dimensions=(0.08, 0.05, 0.04),
                    position=(-0.03, 0.0, hz),
                )
                sc.add_cylinder(
                    f"{root}/hinge",
                    radius=0.028,
                    height=0.14,
                    color=(int(acc[0]), int(acc[1]), int(acc[2])),
                    wxyz=va.quat_about_axis((1, 0, 0), math.pi / 2),
                    position=(0.0, 0.0, hz),
                )
        ident = np.tile(np.array([1.0, 0.0, 0.0, 0.0]), (2, 1))
        self.links: list[tuple[int, Any]] = []
        self.posers: list[va.PandaPoser] = []
        if robot == "panda":
            model = view.session.viz_model()
            self.posers = [va.PandaPoser(model) for _ in self.LANES]
            for i, bm in enumerate(view.panda_meshes):
                h = sc.add_batched_meshes_simple(
                    f"/demo/link{bm.body_id}",
                    bm.vertices,
                    bm.faces,
                    batched_wxyzs=ident,
                    batched_positions=self.offsets,
                    batched_colors=va.ARM_BODY if i % 2 == 0 or i == 7 else va.ARM_JOINT,
                    lod="off",
                )
                if bm.body_id != 0:
                    self.links.append((bm.body_id, h))
            r = 0.022
        else:
            L, W, T = WRIST_PLATE
            v, f = va.box_mesh(np.array([L / 2, W / 2, T / 2]))
            v = v + np.array([L / 2 + 0.02, 0.0, 0.0])  # pivot at the hinge
            hinge = self.offsets + np.array([0.0, 0.0, WRIST_HINGE_Z])
            self.plates = sc.add_batched_meshes_simple(
                "/demo/plates", v, f, batched_wxyzs=ident, batched_positions=hinge,
                batched_colors=va.ARM_BODY, flat_shading=True, lod="off",
            )  # fmt: skip
            v2, f2 = va.box_mesh(np.array([L / 2, W * 0.45, T * 0.3]))
            v2 = v2 + np.array([L / 2 + 0.02, 0.0, 0.0])
            self.target_plates = sc.add_batched_meshes_simple(
                "/demo/target_plates", v2, f2, batched_wxyzs=ident, batched_positions=hinge,
                batched_colors=va.HUMAN, opacity=0.3, flat_shading=True, lod="off",
                cast_shadow=False,
            )  # fmt: skip
            r = 0.018
        sv, sf = va.icosphere(r, 2)
        self.targets = sc.add_batched_meshes_simple(
            "/demo/targets", sv, sf, batched_wxyzs=ident, batched_positions=self.offsets,
            batched_colors=va.HUMAN, lod="off",
        )  # fmt: skip
        gv, gf = va.icosphere(r * 1.3, 1)
        self.goals = sc.add_batched_meshes_simple(
            "/demo/goals", gv, gf, batched_wxyzs=ident, batched_positions=self.offsets,
            batched_colors=va.HUMAN, wireframe=True, lod="off", cast_shadow=False,
        )  # fmt: skip
        tv, tf = va.icosphere(r * 0.7, 1)
        self.tcps = sc.add_batched_meshes_simple(
            "/demo/tcps", tv, tf, batched_wxyzs=ident, batched_positions=self.offsets,
            batched_colors=accents, lod="off",
        )  # fmt: skip
        self.zig = va.Zigzag(amplitude=0.015 if robot == "panda" else 0.012)
        nseg = self.zig.n_segments
        self.spring_pts = np.zeros((2 * nseg, 2, 3), dtype=np.float32)
        self.spring_col = np.zeros((2 * nseg, 2, 3), dtype=np.uint8)
        self.spring_col[:] = va.GREEN.astype(np.uint8)
        self.springs = sc.add_line_segments(
            "/demo/springs",
            self.spring_pts,
            self.spring_col,
            thickness=0.006 if robot == "panda" else 0.005,
        )
        # the one handle drives both arms: a faint line from it to each arm's target x_Hd
        self.link_pts = np.zeros((2, 2, 3), dtype=np.float32)
        self.links_to_targets = sc.add_line_segments(
            "/demo/handle_links",
            self.link_pts,
            np.array(va.HUMAN, dtype=np.uint8),
            thickness=0.003 if robot == "panda" else 0.0025,
        )
        self.arrows = [
            sc.add_arrows(
                f"/demo/force_{lane}",
                np.zeros((1, 2, 3)),
                np.array(va.GREEN, dtype=np.uint8),
                shaft_radius=0.008,
                head_radius=0.02,
                head_length=0.045,
                visible=False,
            )
            for lane in self.LANES
        ]
        self.ghost = sc.add_icosphere(
            "/demo/estimate",
            radius=r * 1.9,
            color=va.ESTIMATE,
            opacity=0.4,
            subdivisions=3,
            cast_shadow=False,
            position=self.offsets[1],
        )
        sc.add_label(
            "/demo/estimate/label",
            "x̂_Hd",
            position=(0.0, 0.0, r * 2.2),
            anchor="bottom-center",
            font_screen_scale=0.75,
        )
        self.r = r
        self._last: dict[tuple[int, str], np.ndarray] = {}  # last value written per property

    # ---------------------------------------------------------------- geometry
    def stack_labels(self, stacked: bool, centered: bool, width: float) -> None:
        """Raise the right-hand lane's labels above the left-hand one's (see
        :data:`STACK_ASPECT`), or bring them down beside it; ``centered``: stacked and
        moved toward the centre line (:data:`CENTER_WIDTH`); their fonts scaled for a
        canvas ``width`` [px] wide (:func:`label_scale`; larger again only from
        :data:`LABEL_REGROW` times the width that allows it)."""
        scale = label_scale(width, self.texts)
        if scale > self.scale:
            scale = max(self.scale, label_scale(width / LABEL_REGROW, self.texts))
        if (scale, stacked, centered) == (self.scale, self.stacked, self.centered):
            return  # (every camera report of every client comes here)
        with self.view.server.atomic():
            if scale != self.scale:
                self.scale = scale
                for handles in self.labels.values():
                    for h, (_n, _a, base) in zip(handles, LANE_LABEL_STYLE, strict=True):
                        h.font_screen_scale = base * scale
            if (stacked, centered) != (self.stacked, self.centered):
                self.stacked, self.centered = stacked, centered
                for lane, handles in self.labels.items():
                    for h in handles:
                        h.position = label_position(self.robot, lane, stacked, centered)

    @staticmethod
    def wrist_point(angle: float) -> np.ndarray:
        """Plate tip (arm frame of the drawing, hinge at WRIST_HINGE_Z) at a wrist angle."""
        L = WRIST_PLATE[0] + 0.02
        return np.array([L * math.cos(angle), 0.0, WRIST_HINGE_Z + L * math.sin(angle)])

    def _lane_state(self, lat: LatestSnapshot, rec: LaneRecord | None) -> _LaneState | None:
        home = np.asarray(lat["home"], dtype=float)
        if rec is None:  # no step since the last reset: the rest pose
            q_home = np.asarray(self.view.session.info.q_home, dtype=float)
            return q_home, home, home, home, np.zeros_like(home)
        q, x, x_Hd, f = _f(rec["q"]), _f(rec["x"]), _f(rec["x_Hd"]), _f(rec["f"])
        x_hat = _f(rec["x_hat"])
        info = self.view.session.info
        if q is None or x is None or q.size != info.nq or x.size != info.n_human:
            return None
        return (
            q,
            x,
            x if x_Hd is None else x_Hd,
            x_hat,  # None in the fixed lane
            np.zeros_like(x) if f is None else f,
        )

    def update(self, lat: LatestSnapshot) -> None:
        """Compute everything first, then write (the caller holds ``server.atomic()``)."""
        robot = self.robot
        handle = _f(lat["handle"])
        states = [self._lane_state(lat, lat["lanes"].get(lane)) for lane in self.LANES]
        if any(st is None for st in states):
            return
        tcp = np.zeros((2, 3))
        tgt = np.zeros((2, 3))
        goal = np.zeros((2, 3))
        arrows = []
        est = None
        nseg = self.zig.n_segments
        link_pos = link_quat = None
        plate_q = tgt_q = None
        if robot == "panda":
            poses = [p.pose(st[0]) for p, st in zip(self.posers, states, strict=True)]  # type: ignore[index]
            (pf, qf), (pi, qi) = poses
            link_pos = [np.stack([pf[b], pi[b]]) + self.offsets for b, _ in self.links]
            link_quat = [np.stack([qf[b], qi[b]]) for b, _ in self.links]
        else:
            plate_q = np.zeros((2, 4))
            tgt_q = np.zeros((2, 4))
        for i, st in enumerate(states):
            assert st is not None
            _q, x, x_Hd, x_hat, f = st
            off = self.offsets[i]
            if robot == "panda":
                p_tcp, p_tgt = x, x_Hd
                p_goal = handle if handle is not None and handle.shape == x.shape else x_Hd
                p_est = x_hat
                fvec = f * ARROW_GAIN[robot]
            else:
                a = float(x[0])
                p_tcp = self.wrist_point(a)
                p_tgt = self.wrist_point(float(x_Hd[0]))
                g = handle if handle is not None and handle.shape == x.shape else x_Hd
                p_goal = self.wrist_point(float(g[0]))
                p_est = self.wrist_point(float(x_hat[0])) if x_hat is not None else None
                tangent = np.array([-math.sin(a), 0.0, math.cos(a)])  # d(tip)/dq direction
                fvec = tangent * float(f[0]) * ARROW_GAIN[robot]
                assert plate_q is not None and tgt_q is not None
                plate_q[i] = va.quat_about_axis(WRIST_AXIS, a)
                tgt_q[i] = va.quat_about_axis(WRIST_AXIS, float(x_Hd[0]))
            tcp[i] = p_tcp + off
            tgt[i] = p_tgt + off
            goal[i] = p_goal + off
            n = float(np.linalg.norm(fvec))
            if n > ARROW_MAX:
                fvec = fvec * (ARROW_MAX / n)
                n = ARROW_MAX
            color = va.force_color(float(np.linalg.norm(f)), FORCE_FULL[robot])
            self.spring_pts[i * nseg : (i + 1) * nseg] = self.zig(tgt[i], tcp[i])
            self.spring_col[i * nseg : (i + 1) * nseg] = color
            arrows.append((n, np.array([[tcp[i], tcp[i] + fvec]], dtype=np.float32), color))
            if i == 1 and p_est is not None:
                est = p_est + off
        # ---- writes (each viser property write costs ~30-50 µs even when the value is
        # unchanged, so unchanged values are filtered here first: 0.05 mm, 1e-4 in a
        # quaternion, the same colour)
        put = self._put
        if link_pos is not None and link_quat is not None:
            for (_b, h), pos, quat in zip(self.links, link_pos, link_quat, strict=True):
                put(h, "batched_positions", pos.astype(np.float32), 5e-5)
                put(h, "batched_wxyzs", quat.astype(np.float32), 1e-4)
        if plate_q is not None and tgt_q is not None:
            put(self.plates, "batched_wxyzs", plate_q.astype(np.float32), 1e-4)
            put(self.target_plates, "batched_wxyzs", tgt_q.astype(np.float32), 1e-4)
        put(self.tcps, "batched_positions", tcp.astype(np.float32), 5e-5)
        put(self.targets, "batched_positions", tgt.astype(np.float32), 5e-5)
        put(self.goals, "batched_positions", goal.astype(np.float32), 5e-5)
        if handle is not None:
            hp = self.view.handle_world(handle)
            if hp is not None:
                self.link_pts[:, 0] = hp
                self.link_pts[:, 1] = tgt
                put(self.links_to_targets, "points", self.link_pts, 5e-5)
        put(self.springs, "points", self.spring_pts, 5e-5)
        put(self.springs, "colors", self.spring_col, 0.5)
        for h, (n, pts, color) in zip(self.arrows, arrows, strict=True):
            if n > 2e-3:
                put(h, "points", pts, 5e-5)
                put(h, "colors", np.array(color, dtype=np.uint8), 0.5)
                h.visible = True
            else:
                h.visible = False
        if est is not None:
            put(self.ghost, "position", est, 5e-5)
            self.ghost.visible = True
        else:
            self.ghost.visible = False

    def _put(self, h: Any, attr: str, value: np.ndarray, tol: float) -> None:
        """``setattr(h, attr, value)`` unless within ``tol`` (max abs) of the last write."""
        key = (id(h), attr)
        last = self._last.get(key)
        if (
            last is not None
            and last.shape == value.shape
            and float(np.max(np.abs(value.astype(np.float64) - last))) <= tol
        ):
            return
        self._last[key] = value.astype(np.float64)
        setattr(h, attr, value)


class DemoView:
    """3D scene + panels of the live demo (see module docstring).

    - ``update_scene()``: pose the arms and overlays from ``session.latest()``; make the
      handle follow server-side moves (API, autoplay). Call at ~60 Hz.
    - ``update_panels()``: charts, metrics, status line (``stats()`` is
      ``PhysicsThread.stats.as_dict``). Call at ~20 Hz.
    - ``rebuild()``: after ``session.robot`` changed (also done automatically when an
      update notices the change, e.g. an API client played a wrist scenario).
    """

    def __init__(
        self,
        server: viser.ViserServer,
        session: LiveSessionLike,
        stats: Callable[[], StatsSnapshot],
    ) -> None:
        self.server = server
        self.session = session
        self.stats = stats
        self._lock = threading.RLock()
        self.robot: str = ""
        self.lane_key: tuple[str, ...] = ()  # the lanes drawn, left then right
        self.arms: _Arms | None = None
        self.lane_panels: dict[str, LanePanel] = {}
        self.histories = SessionHistories(session)
        self.panda_meshes: list[va.BodyMesh] = []
        self._gizmo: Any = None
        self._root: Any = None
        self._gizmo_origin = np.zeros(3)
        self._gizmo_value: np.ndarray | None = None  # handle value the gizmo shows
        self._drag: tuple[str, int, float] | None = None  # (owner, client id, last event)
        self._keepalive_wall = 0.0
        self._wrist_angle = 0.0
        self._lat: LatestSnapshot | None = None  # last latest() (reused by the status line)
        self._lat_wall = 0.0
        self._last_tick = -1
        # client id: (aspect of our last framing, first framing time)
        self._framed: dict[int, tuple[float, float]] = {}
        self._reframes: dict[int, int] = {}  # automatic reframes so far, per client
        # per client, what _fit_lane_column did for it ("expand", "minimize")
        self._fitted: dict[int, set[str]] = {}
        self._aspects: dict[int, float] = {}  # per client, its canvas's latest aspect
        self._labels_stacked = False  # _fit_labels
        self._widths: dict[int, float] = {}  # per client, its canvas's latest width [px]
        self._labels_centered = False  # _fit_labels
        # the camera positions we set lately, per client, the latest last: a report that
        # still carries one of them (sent before our last framing reached the browser) is
        # not the user's
        self._ours: dict[int, list[np.ndarray]] = {}
        server.on_client_disconnect(self._client_left)
        server.scene.set_up_direction("+z")
        _light(server.scene)
        server.scene.add_grid(
            "/floor",
            width=4.0,
            height=3.0,
            cell_size=0.1,
            section_size=0.5,
            plane_opacity=0.0,
            position=(0.3, 0.0, 0.0),
        )
        self.controls = ControlPanel(
            server,
            session,
            stats,
            on_robot_change=self._ensure_robot,
            hist=lambda: self.histories.hist,
            on_reset_view=lambda c: self.reset_view(c, by_user=True),
        )
        server.gui.main_panel.dock_left()
        server.gui.main_panel.set_width(PANEL_W)
        on_connect = getattr(server, "on_client_connect", None)
        if on_connect is not None:  # a classroom seat's view is built after its connect
            on_connect(lambda client: self.reset_view(client))
        self.rebuild()

    # ------------------------------------------------------------------ building
    def rebuild(self) -> None:
        """(Re)create everything that depends on the robot: arms, handle, lane panels."""
        with self._lock:
            s = self.session
            robot = s.robot
            if robot == "panda" and not self.panda_meshes:
                self.panda_meshes = va.body_meshes(s.viz_model())
            sc = self.server.scene
            if self._root is not None:
                self._root.remove()  # and every child: arms, overlays, handle
            self.arms = None
            self._gizmo = None
            self.robot = robot
            self.lane_key = lane_key(s.slots)
            self._root = sc.add_frame("/demo", show_axes=False)
            with self.server.atomic():
                self.arms = _Arms(self)
                self._build_handle()
            for p in self.lane_panels.values():
                p.remove()
            # Two columns: the controls at full height on the left (parameters usable
            # without scrolling at 1366×768), the fixed lane over the intent lane on the
            # right (the two lanes' charts one above the other, same time axis).
            fixed = LanePanel(self.server, s, "fixed", width=PANEL_W)
            intent = LanePanel(self.server, s, "intent", fixed.panel)
            self.lane_panels = {"fixed": fixed, "intent": intent}
            self._fitted.clear()  # new panels open expanded: fit them again
            self.histories.lanes_ref = None  # restart the chart windows
            pos, look = camera_for(robot, math.radians(75.0), DEFAULT_ASPECT)
            self.server.initial_camera.position = tuple(pos)
            self.server.initial_camera.look_at = tuple(look)
            self.reset_view(None)
            self._last_tick = -1

    def reset_view(self, client: Any, by_user: bool = False) -> None:
        """Frame both arms and their labels for ``client`` (None: every client), from
        the size of its 3D canvas ("Reset view"; also on connect and on a rebuild)."""
        clients = [client] if client is not None else list(self.server.get_clients().values())
        for c in clients:
            if by_user:
                self._reframes[c.client_id] = 0
            cam = c.camera
            try:
                aspect = float(cam.aspect) or DEFAULT_ASPECT
                fov = float(cam.fov) or math.radians(75.0)
            except (AttributeError, TypeError, ValueError):  # no camera report yet
                aspect, fov = DEFAULT_ASPECT, math.radians(75.0)
            pos, look = camera_for(self.robot or self.session.robot, fov, aspect)
            with self.server.atomic():
                cam.up_direction = (0.0, 0.0, 1.0)
                cam.position = tuple(pos)  # (viser shifts look_at with the position)
                cam.look_at = tuple(look)
            known = self._framed.get(c.client_id)
            ours = self._ours.setdefault(c.client_id, [])
            if known is None:
                cam.on_update(self._camera_moved)
                ours.append(np.asarray(self.server.initial_camera.position, dtype=float))
            ours[:] = [p for p in ours if not np.allclose(p, pos, atol=1e-3)]
            ours.append(np.asarray(pos, dtype=float))  # once, and last: the latest
            del ours[:-OURS_KEPT]
            since = known[1] if known is not None else time.monotonic()
            self._framed[c.client_id] = (aspect, since)

    def _camera_moved(self, cam: Any) -> None:
        """Frame again when the canvas changed shape (window resized, panels docked
        after the first report) while the view is still ours, and during the first
        seconds after connecting (the browser's first reports: initial camera, layout)."""
        cid = cam.client.client_id
        framed = self._framed.get(cid)
        if framed is None:
            return
        aspect0, since = framed
        try:
            aspect = float(cam.aspect)
        except (TypeError, ValueError, ZeroDivisionError):
            return
        self._fit_lane_column(cam.client, aspect)
        try:
            width: float | None = float(cam.image_width)
        except (AttributeError, TypeError, ValueError):
            width = None
        self._fit_labels(cid, aspect, width)
        seen = np.asarray(cam.position, dtype=float)
        ours = self._ours[cid]  # set with _framed; never empty
        moved = not any(np.allclose(seen, p, atol=1e-3) for p in ours)
        reshaped = abs(aspect - aspect0) > 0.03 * aspect0
        # one of our older framings: it reached the browser after a newer one (a loaded
        # browser applies its messages late), or the report left before the newer one
        # arrived. viser sends a camera position only when it differs from the last
        # report, so a reframe that matched a stale report was never sent: send it now.
        stale = not moved and not np.allclose(seen, ours[-1], atol=1e-3)
        settling = time.monotonic() - since < FRAME_SETTLE_S
        if (reshaped or stale) and not moved:  # the view is still ours: always, however
            # often the canvas changes (a slow browser docks its panels one by one, for
            # up to a minute after connecting; a budget spent on those left the view
            # mis-framed)
            self.reset_view(cam.client)
        elif settling and (reshaped or moved):
            n = self._reframes.get(cid, 0)
            if n < MAX_AUTO_REFRAMES:  # bounded: a client that keeps moving is the user
                self._reframes[cid] = n + 1
                self.reset_view(cam.client)

    def _fit_lane_column(self, client: Any, aspect: float) -> None:
        """Minimize the lane column for a window too narrow for it (canvas aspect below
        :data:`NARROW_ASPECT`) and expand it for a wide one (:data:`EXPAND_ASPECT`), each
        at most once per client and never an expand after a minimize: after that the
        user's own minimize or expand wins. A report sent before the panels docked shows
        the whole window and may expand; the report after docking then minimizes. The
        column's state is shared by every client of this server (viser places server
        panels for all), so only a client alone on it changes it; a classroom seat's
        panels are its own."""
        if not self.lane_panels or not math.isfinite(aspect):
            return
        if len(self.server.get_clients()) != 1:
            return
        done = self._fitted.setdefault(client.client_id, set())
        if "minimize" in done:
            return
        column = self.lane_panels["fixed"].panel  # minimize acts on its whole column
        try:  # (no lock of ours: a rebuild may have just removed this panel)
            if aspect < NARROW_ASPECT:
                column.minimize()
                done.add("minimize")
            elif aspect >= EXPAND_ASPECT and "expand" not in done:
                column.expand()
                done.add("expand")
        except RuntimeError:  # removed: the rebuild's panels are fitted on the next report
            pass

    def _fit_labels(self, client_id: int, aspect: float | None, width: float | None = None) -> None:
        """Record ``client_id``'s canvas aspect and width [px] (aspect None: it left) and
        stack the lane labels while any canvas is narrower than :data:`STACK_ASPECT`;
        unstack them once every canvas is at least :data:`UNSTACK_ASPECT` (in between
        they stay as they are). Likewise move them toward the centre line while any
        canvas is less than :data:`CENTER_WIDTH` px wide, back from
        :data:`UNCENTER_WIDTH`, and shrink their fonts for the thinnest canvas
        (:func:`label_scale`)."""
        with self._lock:
            if aspect is None:
                self._aspects.pop(client_id, None)
                self._widths.pop(client_id, None)
            else:
                if math.isfinite(aspect) and aspect > 0.0:
                    self._aspects[client_id] = aspect
                if width is not None and math.isfinite(width) and width > 0.0:
                    self._widths[client_id] = width
            narrowest = min(self._aspects.values(), default=math.inf)
            if narrowest < STACK_ASPECT:
                self._labels_stacked = True
            elif narrowest >= UNSTACK_ASPECT:
                self._labels_stacked = False
            thinnest = self.thinnest_width()
            if thinnest < CENTER_WIDTH:
                self._labels_centered = True
            elif thinnest >= UNCENTER_WIDTH:
                self._labels_centered = False
            if self.arms is not None:  # (a rebuild holds the lock: these labels are live)
                self.arms.stack_labels(self._labels_stacked, self._labels_centered, thinnest)

    def thinnest_width(self) -> float:
        """[px] The narrowest canvas any client reported (``inf``: none)."""
        return min(self._widths.values(), default=math.inf)

    def handle_world(self, handle: np.ndarray) -> np.ndarray | None:
        """Scene position of the handle the human holds (the gizmo's knob for the Panda,
        the tip of the purple plate for the wrist)."""
        home = np.asarray(self.session.home, dtype=float)
        if handle.shape != home.shape:
            return None
        if self.robot == "panda":
            return self._gizmo_origin + (handle - home)
        return _Arms.wrist_point(float(handle[0] - home[0]))

    def _stale(self) -> bool:
        """The session runs another robot or other lanes than the ones drawn."""
        s = self.session
        return s.robot != self.robot or lane_key(s.slots) != self.lane_key

    def _ensure_robot(self) -> None:
        """Rebuild if the session's robot or lanes are not the ones drawn (GUI callbacks:
        the update thread may have noticed the change first)."""
        with self._lock:
            if self._stale():
                self.rebuild()

    def _build_handle(self) -> None:
        sc = self.server.scene
        home = np.asarray(self.session.home, dtype=float)
        self._drag = None
        self._gizmo_value = home.copy()
        if self.robot == "panda":
            self._gizmo_origin = np.array([home[0], 0.0, home[2] + PANDA_HANDLE_LIFT])
            g = sc.add_transform_controls(
                "/demo/handle",
                scale=0.22,
                disable_rotations=True,
                depth_test=False,
                position=self._gizmo_origin,
            )
            sc.add_icosphere("/demo/handle/knob", radius=0.03, color=va.HUMAN, subdivisions=3)
            sc.add_label(
                "/demo/handle/label",
                "human hand: drag me",
                position=(0.0, 0.0, 0.06),
                anchor="bottom-center",
                font_screen_scale=0.9,
            )
        else:
            self._gizmo_origin = np.array([0.0, 0.0, WRIST_HINGE_Z])
            self._wrist_angle = 0.0
            # Only the ring about y: drei's PivotControls draws the ring about axis k
            # when the other two axes are active.
            g = sc.add_transform_controls(
                "/demo/handle",
                scale=0.3,
                active_axes=(True, False, True),
                disable_axes=True,
                disable_sliders=True,
                depth_test=False,
                position=self._gizmo_origin,
            )
            L, W, T = WRIST_PLATE
            sc.add_box(
                "/demo/handle/hand",
                color=va.HUMAN,
                dimensions=(L * 0.7, W * 0.8, T),
                position=(L * 0.35 + 0.03, 0.0, 0.0),
            )
            sc.add_cylinder(
                "/demo/handle/axle",
                radius=0.02,
                height=0.12,
                color=va.HUMAN,
                wxyz=va.quat_about_axis((1, 0, 0), math.pi / 2),
            )
            sc.add_label(
                "/demo/handle/label",
                "human hand: turn the ring",
                position=(0.0, 0.0, 0.12),
                anchor="bottom-center",
                font_screen_scale=0.9,
            )
        g.on_update(self._on_gizmo)
        self._gizmo = g

    # ------------------------------------------------------------------ handle
    def _gizmo_to_handle(self, g: Any) -> np.ndarray:
        home = np.asarray(self.session.home, dtype=float)
        if self.robot == "panda":
            return home + (np.asarray(g.position, dtype=float) - self._gizmo_origin)
        R = vtf.SO3(np.asarray(g.wxyz, dtype=float)).as_matrix()
        raw = math.atan2(R[2, 0], R[0, 0])  # plate direction (cos θ, 0, sin θ)
        d = (raw - self._wrist_angle + math.pi) % (2 * math.pi) - math.pi
        self._wrist_angle += d  # continuous across ±π
        return home + np.array([self._wrist_angle])

    def _handle_to_gizmo(self, handle: np.ndarray) -> None:
        home = np.asarray(self.session.home, dtype=float)
        g = self._gizmo
        if g is None:
            return
        if self.robot == "panda":
            g.position = self._gizmo_origin + (handle - home)
        else:
            self._wrist_angle = float(handle[0] - home[0])
            g.wxyz = va.quat_about_axis(WRIST_AXIS, self._wrist_angle)

    async def _on_gizmo(self, event: Any) -> None:
        """Browser drag. ``async`` so viser runs it on its event loop in phase order
        (threadpool callbacks may run out of order: a late "update" after the "end" would
        leave the handle held). Takes no lock of ours; the session's lock is short."""
        g = event.target
        if g is not self._gizmo:  # a gizmo removed by a rebuild
            return
        end = getattr(event, "phase", "update") == "end"
        owner = f"browser:{event.client_id}"
        value = self._gizmo_to_handle(g)  # the newest pose the browser sent
        try:
            # hold=True while dragging: should the browser fall silent (closed tab, lost
            # connection) the simulated human lets go (session.HANDLE_TIMEOUT_S); one
            # client drives at a time (HandleBusy for the others).
            self.session.set_handle(value, source="browser", hold=not end, owner=owner)
        except ConfigError as exc:  # includes HandleBusy
            self._drag = None  # the server's handle wins: update_scene moves the gizmo back
            self._gizmo_value = None
            self.controls.error(str(exc))
            return
        self._gizmo_value = value
        if end:
            self._drag = None
            self.session.release_handle(owner)
        else:
            self._drag = (owner, event.client_id, time.monotonic())

    def _keep_drag_alive(self) -> None:
        """A browser sends nothing while the mouse holds the gizmo still; while that
        client is still connected (and not silent for more than DRAG_MAX_STILL_S) its
        hold is renewed here, so holding still is not mistaken for lost contact."""
        drag = self._drag
        if drag is None:
            return
        owner, client_id, t_event = drag
        now = time.monotonic()
        if client_id not in self.server.get_clients() or now - t_event > DRAG_MAX_STILL_S:
            self._drag = None
            self.session.release_handle(owner)
            return
        if self._gizmo_value is not None and now - self._keepalive_wall > 0.1:
            self._keepalive_wall = now
            try:
                self.session.set_handle(self._gizmo_value, "browser", hold=True, owner=owner)
            except ConfigError:
                self._drag = None

    def _client_left(self, client: Any) -> None:
        self._framed.pop(client.client_id, None)
        self._ours.pop(client.client_id, None)
        self._reframes.pop(client.client_id, None)
        self._fitted.pop(client.client_id, None)
        self._fit_labels(client.client_id, None)
        drag = self._drag
        if drag is not None and drag[1] == client.client_id:
            self._drag = None
            self.session.release_handle(drag[0])

    # ------------------------------------------------------------------ updates
    def update_scene(self) -> None:
        lat = self.session.latest()
        with self._lock:
            drawn = lat["robot"] == self.robot and lane_key(lat.get("slots", {})) == self.lane_key
            if not drawn:
                if self._stale():  # else: read before a rebuild
                    self.rebuild()
                return
            self._lat, self._lat_wall = lat, time.monotonic()
            self._keep_drag_alive()
            tick = int(lat["tick"])
            handle = _f(lat["handle"])
            follow = (
                handle is not None
                and self._drag is None
                and (
                    self._gizmo_value is None
                    or handle.shape != self._gizmo_value.shape
                    or float(np.max(np.abs(handle - self._gizmo_value))) > 1e-9
                )
            )
            if tick == self._last_tick and not follow:
                return  # paused and nothing moved
            self._last_tick = tick
            with self.server.atomic():
                if self.arms is not None:
                    self.arms.update(lat)
                if follow and handle is not None:
                    self._handle_to_gizmo(handle)
                    self._gizmo_value = handle

    def update_panels(self) -> None:
        with self._lock:
            if self._stale():
                self.rebuild()
            self.histories.poll()
            hist: dict[str, LaneHistory] = self.histories.hist
            with self.server.atomic():
                for name, panel in self.lane_panels.items():
                    h = hist.get(name)
                    if h is not None and panel.nq == h.sl["tau"].stop - h.sl["tau"].start:
                        panel.update(h)
                lat = self._lat if time.monotonic() - self._lat_wall < 0.1 else None
                if lat is None or lat["robot"] != self.robot:
                    lat = self.session.latest()
                self.controls.update(lat)
