"""What a first-time user sees (issue #14, items 1, 3, 4): at 1366×768, after the
handle moved 0.4 m, both arms and both lane labels are on screen (viser draws the labels
into the canvas: they are found as text pixels at their projected anchors), the
parameter inputs are reachable without scrolling inside a panel, and an invalid value
shows its message beside the field. At 1920×1080 the arms are on screen too.
Screenshots in test-artifacts/first_view_*.png.

The handle is moved through the REST API (PUT /api/handle): dragging the gizmo with the
mouse is fragile under SwiftShader. The arms are found in the screenshot by projecting
their positions with the framing the server computes for this canvas
(app.scene.camera_for) and looking for each arm's plinth colour there."""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
import pytest

from app.controls import PARAM_FIELDS
from app.framing import project
from app.scene import LANE_Y, camera_for, label_position
from app.viz_assets import FIXED, INTENT

from ..helpers import http_get, http_send
from .pages import VIEW_TIMEOUT_MS, wait_for_view

pytestmark = pytest.mark.browser


def _open(new_page: Any, url: str, width: int, height: int) -> Any:
    page = new_page(width, height)
    page.goto(url)
    return wait_for_view(page, "Robust intention estimation")  # and the first framing


SETTLE_TIMEOUT_S = 60.0  # [s] how long a layout may take to settle on a loaded machine


def _settled(page: Any, shot: Any, check: Any, timeout_s: float = SETTLE_TIMEOUT_S) -> Any:
    """Screenshot to ``shot`` and run ``check(str(shot))`` until it passes, once a
    second for up to ``timeout_s`` [s]; then the last failure is raised. The server
    refits the framing and the labels when the browser reports its canvas, and a loaded
    browser applies those messages late: a fixed wait was sometimes too short (the
    labels were still at their previous place)."""
    t0 = time.monotonic()
    while True:
        page.screenshot(path=str(shot), timeout=VIEW_TIMEOUT_MS)
        try:
            return check(str(shot))
        except AssertionError:
            if time.monotonic() - t0 > timeout_s:
                raise
        page.wait_for_timeout(1000)


def _view_canvas(page: Any) -> dict[str, float]:
    """The 3D view's canvas: the largest one (the others are the charts)."""
    boxes = page.evaluate(
        "() => [...document.querySelectorAll('canvas')].map(c => {"
        " const r = c.getBoundingClientRect(); return [r.x, r.y, r.width, r.height]; })"
    )
    x, y, w, h = max(boxes, key=lambda b: b[2] * b[3])
    return {"x": x, "y": y, "width": w, "height": h}


def _inside(box: dict[str, float], outer: dict[str, float]) -> bool:
    return (
        box["x"] >= outer["x"] - 1
        and box["y"] >= outer["y"] - 1
        and box["x"] + box["width"] <= outer["x"] + outer["width"] + 1
        and box["y"] + box["height"] <= outer["y"] + outer["height"] + 1
    )


def _text_pixels_above(img: np.ndarray, px: np.ndarray) -> int:
    """Dark (text) pixels in the box just above a label's anchor: viser draws the lane
    labels (title above the anchor, subtitle below) into the WebGL canvas itself."""
    h, w, _ = img.shape
    x0, y0 = int(px[0]), int(px[1])
    sub = img[max(0, y0 - 28) : min(h, y0 + 22), max(0, x0 - 70) : min(w, x0 + 70)].astype(int)
    return int(np.count_nonzero(sub.sum(axis=2) < 200))


def _arm_pixels_near(img: np.ndarray, px: np.ndarray, color: tuple[int, ...], r: int) -> int:
    """Pixels within ``r`` px of ``px`` whose hue matches ``color`` (any shading)."""
    h, w, _ = img.shape
    x0, y0 = int(px[0]), int(px[1])
    sub = img[max(0, y0 - r) : min(h, y0 + r), max(0, x0 - r) : min(w, x0 + r)].astype(float)
    c = np.asarray(color, dtype=float)
    # same direction in RGB space (shading scales it), and clearly coloured
    norm = np.linalg.norm(sub, axis=2) * np.linalg.norm(c) + 1e-9
    cos = (sub @ c) / norm
    sat = sub.max(axis=2) - sub.min(axis=2)
    return int(np.count_nonzero((cos > 0.97) & (sat > 40)))


def _check_arms_on_screen(
    page: Any,
    server: Any,
    png: str,
    stacked: bool = False,
    centered: bool = False,
    min_text: int = 40,
) -> dict[str, Any]:
    """Both arms and both lane labels where the server's framing puts them; ``stacked``:
    the right-hand lane's labels raised (app.scene.STACK_ASPECT); ``centered``: stacked
    and moved toward the centre line (app.scene.CENTER_WIDTH). A plinth must show 100
    pixels of its accent in a view at least 500 px wide, fewer in proportion to its area
    in a narrower one (a 240 px view draws it at a quarter of the area)."""
    from PIL import Image

    canvas = _view_canvas(page)
    state = http_get(server.api + "/api/state")
    robot = state["robot"]
    pos, look = camera_for(robot, math.radians(75.0), canvas["width"] / canvas["height"])
    img = np.asarray(Image.open(png).convert("RGB"))
    found: dict[str, Any] = {}
    for lane, accent in (("fixed", FIXED), ("intent", INTENT)):
        off = np.array([0.0, LANE_Y[lane], 0.0])
        tcp = np.asarray(state["lanes"][lane]["x"], dtype=float) + off
        label = off + np.array(label_position(robot, lane, stacked, centered))
        pts = np.array([off, tcp, label])  # plinth, handle, label anchor
        px = project(pts, pos, look, math.radians(75.0), canvas["width"], canvas["height"])
        px = px + np.array([canvas["x"], canvas["y"]])
        for name, p in zip(("plinth", "tcp", "label"), px, strict=True):
            assert np.all(np.isfinite(p)), (lane, name)
            assert canvas["x"] <= p[0] <= canvas["x"] + canvas["width"], (lane, name, p)
            assert canvas["y"] <= p[1] <= canvas["y"] + canvas["height"], (lane, name, p)
        n = _arm_pixels_near(img, px[0], accent, 30)
        text = _text_pixels_above(img, px[2])
        found[lane] = {"plinth_px": px[0].round().tolist(), "accent_pixels": n,
                       "tcp_px": px[1].round().tolist(),
                       "label_px": px[2].round().tolist(), "label_text_pixels": text}  # fmt: skip
        need = 100 * min(1.0, canvas["width"] / 500) ** 2
        assert n > need, f"the {lane} arm's plinth is not where the camera puts it: {found}"
        assert text > min_text, f"the {lane} lane's label is not drawn where expected: {found}"
    return found


def _close_toast(page: Any) -> None:
    """viser's 'Software WebGL rendering detected' notice (SwiftShader) covers a corner."""
    close = page.locator(".mantine-Notification-closeButton")
    for i in range(close.count()):
        try:
            close.nth(i).click(timeout=2000)
        except Exception:  # already gone
            pass
    # in a window narrower than the notice, clicking its button scrolled viser's root
    # element sideways (600×720: by 73 px), which a user who closes it sees too
    page.evaluate(
        "() => document.querySelectorAll('*').forEach(e => { if (e.scrollLeft) e.scrollLeft = 0; })"
    )


def _input_for(page: Any, label: str) -> Any:
    """A GUI field by its label (viser writes ``<label for=…>``)."""
    return page.get_by_label(label, exact=True).first


def test_1366x768_after_a_04_m_move(server, new_page, artifacts) -> None:  # type: ignore[no-untyped-def]
    http_send(server.api + "/api/reset", "POST")
    page = _open(new_page, server.view, 1366, 768)
    _close_toast(page)
    home = np.array(http_get(server.api + "/api/state")["home"])
    target = home + np.array([0.0, -0.4, 0.0])  # 0.4 m toward the left (fixed) arm
    for k in range(1, 21):  # a hand's move over ~1 s, not a jump
        http_send(
            server.api + "/api/handle", "PUT", {"x_Hd": (home + (target - home) * k / 20).tolist()}
        )
        time.sleep(0.05)
    page.wait_for_timeout(6000)  # the arms follow; a few frames render
    shot = artifacts / "first_view_1366_moved.png"
    found = _settled(page, shot, lambda png: _check_arms_on_screen(page, server, png))
    print("arms found:", found)
    state = http_get(server.api + "/api/state")
    moved = {
        n: float(np.linalg.norm(np.asarray(state["lanes"][n]["x"]) - home))
        for n in ("fixed", "intent")
    }
    print("arms moved by", moved)
    assert moved["intent"] > 0.2  # the handle really went somewhere far

    # the parameter inputs, Apply included, are on screen without scrolling
    vh = 768
    for _key, label, *_ in PARAM_FIELDS:
        box = _input_for(page, label).bounding_box()
        assert box is not None, label
        assert 0 <= box["y"] and box["y"] + box["height"] <= vh, (label, box)
        assert box["x"] < 394, (label, box)  # in the controls on the left
    apply_box = page.get_by_role("button", name="Apply").bounding_box()
    assert apply_box is not None and apply_box["y"] + apply_box["height"] <= vh, apply_box
    scrolled = page.evaluate("() => [...document.querySelectorAll('*')].some(e => e.scrollTop > 0)")
    assert not scrolled  # nothing had to be scrolled to get there

    # an invalid value: the message appears right under its field, in view
    field = _input_for(page, "C_H (human)")
    field.fill("-5")
    field.press("Enter")
    page.get_by_role("button", name="Apply").click()
    warnings = page.get_by_text("⚠", exact=False).filter(has_text="C_H")
    warnings.first.wait_for(timeout=30_000)
    page.wait_for_timeout(1500)
    page.screenshot(path=str(artifacts / "first_view_1366_invalid.png"), timeout=VIEW_TIMEOUT_MS)
    f_box = _input_for(page, "C_H (human)").bounding_box()
    next_box = _input_for(page, "M_d (target)").bounding_box()
    assert f_box is not None and next_box is not None
    boxes = [b for i in range(warnings.count()) if (b := warnings.nth(i).bounding_box())]
    print("field", f_box, "messages", boxes, "next field", next_box)
    beside = [
        b
        for b in boxes
        if f_box["y"] + f_box["height"] <= b["y"] + 2  # below the field ...
        and b["y"] + b["height"] <= next_box["y"] + 2  # ... before the next one
        and b["y"] + b["height"] <= vh  # and on screen
    ]
    assert beside, "no message under the C_H field"
    assert http_get(server.api + "/api/params")["params"]["C_H"] >= 0  # nothing applied
    page.close()


def test_1920x1080_frames_both_arms(server, new_page, artifacts) -> None:  # type: ignore[no-untyped-def]
    http_send(server.api + "/api/reset", "POST")
    page = _open(new_page, server.view, 1920, 1080)
    _close_toast(page)
    shot = artifacts / "first_view_1920.png"
    found = _settled(page, shot, lambda png: _check_arms_on_screen(page, server, png))
    print("arms found:", found)
    page.close()


def test_1024x768_minimizes_the_lane_column_until_the_user_expands_it(  # type: ignore[no-untyped-def]
    server, new_page, artifacts
) -> None:
    """Between two 390 px columns a 1024 px window leaves a 3D view of ~240 px, where the
    lane labels overlap (app.scene.NARROW_ASPECT): the lane column starts minimized to its
    rail, the view is wide and frames both arms with their labels. Expanded by the user,
    it stays expanded, also after the view is framed again, and the labels, stacked and
    moved inward (app.scene.CENTER_WIDTH), stay inside the narrow view."""
    http_send(server.api + "/api/reset", "POST")
    page = _open(new_page, server.view, 1024, 768)
    _close_toast(page)
    expand = page.get_by_role("button", name="Expand column")
    expand.wait_for(timeout=60_000)  # the camera reports after the panels docked
    page.wait_for_timeout(3000)  # the view is framed again for the wider canvas
    canvas = _view_canvas(page)
    print("canvas with the column minimized:", canvas)
    assert canvas["width"] >= 1024 - 390 - 60, canvas  # the controls and the rail only
    shot = artifacts / "first_view_1024_minimized.png"
    found = _settled(page, shot, lambda png: _check_arms_on_screen(page, server, png))
    print("arms found:", found)
    expand.click()
    page.get_by_text("Human force f [N]", exact=True).filter(visible=True).first.wait_for(
        timeout=30_000
    )
    page.get_by_role("button", name="Reset view").click()  # new camera reports
    page.wait_for_timeout(4000)
    shot = artifacts / "first_view_1024_expanded.png"
    canvas = _view_canvas(page)
    assert canvas["width"] < 400  # still the user's layout: both columns open
    assert page.get_by_role("button", name="Expand column").count() == 0

    # ~240 px: the labels are stacked and moved inward (app.scene.CENTER_WIDTH), so no
    # title runs off the canvas: no text pixel in its outermost columns at their rows
    def inside(png: str) -> None:
        found = _check_arms_on_screen(page, server, png, stacked=True, centered=True)
        _assert_labels_inside(png, canvas, found)

    _settled(page, shot, inside)
    page.close()


def _assert_labels_inside(png: str, canvas: dict[str, float], found: dict[str, Any]) -> None:
    """No text pixel in the canvas's outermost columns at the lane labels' rows (found by
    _check_arms_on_screen): no title or subtitle runs off the view."""
    from PIL import Image

    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    x0, x1 = math.ceil(canvas["x"]) + 1, int(canvas["x"] + canvas["width"]) - 2
    for lane in ("fixed", "intent"):
        y = int(found[lane]["label_px"][1])
        band = img[max(y - 28, 0) : y + 22]
        edges = np.concatenate([band[:, x0 : x0 + 4], band[:, x1 - 4 : x1]], axis=1)
        dark = int(np.count_nonzero(edges.sum(axis=2) < 200))
        print(lane, "label at", found[lane]["label_px"], "text pixels at the edges:", dark)
        assert dark == 0, f"the {lane} lane's label runs off the {canvas['width']:.0f} px canvas"


def test_600x720_shrinks_the_lane_labels_to_the_thin_view(  # type: ignore[no-untyped-def]
    server, new_page, artifacts
) -> None:
    """A 600 px window leaves the 3D view ~165 px between the controls and the lane
    column's rail, narrower than the robust lane's title: the labels are stacked, moved
    inward and drawn smaller (app.scene.label_scale), and none runs off the view."""
    from app.scene import CENTER_WIDTH

    http_send(server.api + "/api/reset", "POST")
    page = _open(new_page, server.view, 600, 720)
    _close_toast(page)
    page.wait_for_timeout(4000)  # the canvas is reported and the labels refitted
    canvas = _view_canvas(page)
    print("canvas:", canvas)
    assert canvas["width"] < min(CENTER_WIDTH, 220), canvas  # the case this test is about
    shot = artifacts / "first_view_600_shrunk.png"

    def inside(png: str) -> None:
        # (the shrunk labels' thinner strokes leave fewer pixels dark enough to count)
        found = _check_arms_on_screen(page, server, png, stacked=True, centered=True, min_text=15)
        _assert_labels_inside(png, canvas, found)

    _settled(page, shot, inside)
    page.close()


def test_800x600_stacks_the_lane_labels(server, new_page, artifacts) -> None:  # type: ignore[no-untyped-def]
    """With the lane column on its rail an 800 px window leaves a 3D view of ~365 px,
    too narrow for the two lane titles side by side (app.scene.STACK_ASPECT): the
    right-hand lane's labels are drawn above the left-hand one's, with a blank row of
    pixels between them, and both arms are framed."""
    from PIL import Image

    http_send(server.api + "/api/reset", "POST")
    page = _open(new_page, server.view, 800, 600)
    _close_toast(page)
    page.get_by_role("button", name="Expand column").wait_for(timeout=60_000)
    page.wait_for_timeout(3000)  # framed again for the canvas beside the rail
    shot = artifacts / "first_view_800_stacked.png"
    found = _settled(page, shot, lambda png: _check_arms_on_screen(page, server, png, stacked=True))
    fixed, intent = (np.asarray(found[lane]["label_px"]) for lane in ("fixed", "intent"))
    img = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    x0 = int(min(fixed[0], intent[0])) - 60
    x1 = int(max(fixed[0], intent[0])) + 60
    # the right-hand subtitle ends ~16 px below its anchor, the left-hand title starts
    # ~24 px above its own: a row between them without a dark (text) pixel
    rows = range(int(intent[1]) + 16, int(fixed[1]) - 22)
    dark = [int(np.count_nonzero(img[y, max(x0, 0) : x1].sum(axis=1) < 200)) for y in rows]
    print("label anchors:", fixed, intent, "dark pixels per row:", dark)
    assert dark and min(dark) == 0, "the lane labels touch or overlap"
    page.close()


def test_a_phone_upright_shows_both_arms_above_vipers_panel(  # type: ignore[no-untyped-def]
    server, new_page, artifacts
) -> None:
    """Below ~576 px viser lays its controls over the 3D view, at the right from 40 % of
    the height down: on a portrait canvas (app.scene.PORTRAIT_ASPECT) the arms are
    framed in the top of the view (app.scene.TOP_WINDOW), so both plinths, hands (TCPs)
    and label anchors are on screen and none of them under that panel."""
    from app.scene import PORTRAIT_ASPECT

    http_send(server.api + "/api/reset", "POST")
    page = _open(new_page, server.view, 390, 660)
    _close_toast(page)
    page.wait_for_timeout(4000)  # framed again for the reported canvas
    canvas = _view_canvas(page)
    print("canvas:", canvas)
    assert canvas["width"] == pytest.approx(390, abs=2)  # the phone layout: the whole window
    assert canvas["width"] / canvas["height"] < PORTRAIT_ASPECT
    panel = page.evaluate(
        "() => [...document.querySelectorAll('.mantine-Paper-root')]"
        ".filter(e => getComputedStyle(e).position === 'fixed')"
        ".map(e => { const r = e.getBoundingClientRect(); return [r.x, r.y, r.width, r.height]; })"
        ".sort((a, b) => b[2] * b[3] - a[2] * a[3])[0]"
    )
    print("viser's panel:", panel)
    assert panel is not None and panel[1] > 0.3 * canvas["height"], panel
    shot = artifacts / "first_view_390_phone.png"
    found = _settled(page, shot, lambda png: _check_arms_on_screen(page, server, png, stacked=True))
    x, y, w, h = panel
    for lane, at in found.items():
        for name in ("plinth_px", "tcp_px", "label_px"):
            px, py = at[name]
            assert not (x <= px <= x + w and y <= py <= y + h), (lane, name, at, panel)
    page.close()
