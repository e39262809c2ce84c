"""End to end: the real demo server, a real (headless) browser.

1. The page shows both arms and both lane panels.
2. Moving the handle through the REST API moves both arms; during a sustained motion the
   plots and /api/state show the intent lane needing less human force.
3. Dragging the gizmo with the mouse moves the handle (source "browser").
"""

from __future__ import annotations

import json
import time
from typing import Any

import numpy as np
import pytest
from playwright.sync_api import TimeoutError as PlaywrightTimeout

from ..helpers import http_get, http_send
from .pages import VIEW_TIMEOUT_MS, wait_for_view

pytestmark = pytest.mark.browser


def _open(new_page: Any, url: str) -> Any:
    page = new_page(1600, 900)
    page.goto(url)
    return wait_for_view(page, "Fixed-rest impedance", "Robust intention estimation")


def test_page_shows_both_arms_and_panels(server, new_page, artifacts) -> None:  # type: ignore[no-untyped-def]
    page = _open(new_page, server.view)
    assert page.get_by_text("Human force f").count() >= 2  # a force chart in each lane panel
    shot = artifacts / "e2e_page.png"
    page.screenshot(path=str(shot), timeout=VIEW_TIMEOUT_MS)
    # the 3D canvas drew something (not a blank frame): many distinct colours
    from PIL import Image

    img = np.asarray(Image.open(shot).convert("RGB"))[:, 400:1100]
    assert len(np.unique(img.reshape(-1, 3)[::37], axis=0)) > 200
    page.close()


def test_rest_handle_moves_both_arms_and_intent_needs_less_force(
    server, new_page, artifacts
) -> None:  # type: ignore[no-untyped-def]
    page = _open(new_page, server.view)
    http_send(server.api + "/api/params", "PUT", {"right_lane": "intent"})  # the paper's claim
    try:
        _sweep_and_compare(server, page, artifacts)
    finally:  # the module's server serves the next tests with its default lanes
        http_send(server.api + "/api/params", "PUT", {"right_lane": "intent_robust"})
        page.close()


def _sweep_and_compare(server: Any, page: Any, artifacts: Any) -> None:
    http_send(server.api + "/api/reset", "POST")
    time.sleep(0.5)
    s0 = http_get(server.api + "/api/state")
    home = np.array(s0["home"])
    x0 = {n: np.array(s0["lanes"][n]["x"]) for n in ("fixed", "intent")}
    # a sustained motion: the handle swept sideways and back, 20 updates per second
    t0 = time.monotonic()
    moved = dict.fromkeys(x0, 0.0)  # the largest displacement of each arm during the sweep
    i = 0
    while time.monotonic() - t0 < 6.0:
        ph = time.monotonic() - t0
        target = home + np.array([0.0, 0.15 * np.sin(2 * np.pi * ph / 3.0), 0.0])
        http_send(server.api + "/api/handle", "PUT", {"x_Hd": target.tolist()})
        if i % 5 == 0:
            lanes = http_get(server.api + "/api/state")["lanes"]
            for n in x0:
                d = float(np.linalg.norm(np.array(lanes[n]["x"]) - x0[n]))
                moved[n] = max(moved[n], d)
        i += 1
        time.sleep(0.05)
    time.sleep(1.5)  # the running metrics are refreshed once a second
    s1 = http_get(server.api + "/api/state")
    page.screenshot(path=str(artifacts / "e2e_rest_motion.png"), timeout=VIEW_TIMEOUT_MS)
    for n in ("fixed", "intent"):
        assert moved[n] > 0.01, (n, moved)  # both arms followed the handle
    m = s1["metrics"]
    print("metrics during the sweep:", json.dumps(m))
    assert m["intent"]["rms_force"] < 0.5 * m["fixed"]["rms_force"]
    assert m["intent"]["peak_abs_force"] < 0.5 * m["fixed"]["peak_abs_force"]


def test_the_lane_picker_puts_the_papers_policy_on_the_right_arm(
    server, new_page, artifacts
) -> None:  # type: ignore[no-untyped-def]
    """The GUI's lane picker: open the (collapsed) folder, choose the paper's lane for the
    right arm; the server runs it, and the right panel and 3D label say so."""
    page = _open(new_page, server.view)
    try:
        folder = page.get_by_text("Arms' lanes & the human").filter(visible=True)
        folder.first.click(timeout=VIEW_TIMEOUT_MS)  # slow to settle on a loaded machine
        box = page.get_by_label("Right arm")
        box.first.click(timeout=VIEW_TIMEOUT_MS)
        page.get_by_role("option", name="intent", exact=True).click()
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if http_get(server.api + "/api/lanes")["slots"]["intent"]["name"] == "intent":
                break
            time.sleep(0.2)
        assert http_get(server.api + "/api/lanes")["slots"]["intent"]["name"] == "intent"
        paper = page.get_by_text("Intention estimation (paper)", exact=True).filter(visible=True)
        paper.first.wait_for(timeout=VIEW_TIMEOUT_MS)
        page.get_by_text("M_H (hand)").first.wait_for(timeout=10_000)  # the human's fields
        page.wait_for_timeout(3000)
        page.screenshot(path=str(artifacts / "e2e_lane_picker.png"), timeout=VIEW_TIMEOUT_MS)
    finally:
        http_send(server.api + "/api/params", "PUT", {"right_lane": "intent_robust"})
        page.close()


def _gizmo_pixels(png: str) -> np.ndarray:
    """Pixels of the handle gizmo's green (y) translation arrow as rendered (drei
    PivotControls' axis colour #20df80, shaded: ~(120, 216, 155)), searched in the 3D
    view between the two side panels."""
    from PIL import Image

    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    x_lo, x_hi = 420, 1180  # the canvas between the docked panels at 1600 px width
    target = np.array([120, 216, 155])
    mask = np.abs(img[:, x_lo:x_hi] - target).sum(axis=2) < 30
    ys, xs = np.nonzero(mask)
    return np.column_stack([xs + x_lo, ys])


def test_dragging_the_gizmo_moves_the_handle(server, new_page, artifacts) -> None:  # type: ignore[no-untyped-def]
    http_send(server.api + "/api/reset", "POST")
    page = _open(new_page, server.view)
    before = artifacts / "e2e_drag_before.png"
    page.screenshot(path=str(before), timeout=VIEW_TIMEOUT_MS)
    pts = _gizmo_pixels(str(before))
    assert len(pts) > 20, "the handle gizmo's arrow is not visible"
    # the arrow's pixels: start on them, move along the arrow's screen direction
    c = pts.mean(axis=0)
    near = pts[np.linalg.norm(pts - c, axis=1) < 60]
    _u, _, vt = np.linalg.svd(near - near.mean(axis=0), full_matrices=False)
    d = vt[0] / np.linalg.norm(vt[0])
    start = near[np.argmin(np.linalg.norm(near - near.mean(axis=0), axis=1))]
    h0 = np.array(http_get(server.api + "/api/state")["handle"])
    page.mouse.move(float(start[0]), float(start[1]))
    page.mouse.down()
    for k in range(1, 16):
        p = start + d * 6.0 * k
        page.mouse.move(float(p[0]), float(p[1]))
        page.wait_for_timeout(120)
    page.wait_for_timeout(500)
    state = http_get(server.api + "/api/state")
    page.screenshot(path=str(artifacts / "e2e_drag_during.png"), timeout=VIEW_TIMEOUT_MS)
    page.mouse.up()
    h1 = np.array(state["handle"])
    print("handle moved by", h1 - h0, "source", state["handle_source"])
    assert state["handle_source"] == "browser"
    assert np.linalg.norm(h1 - h0) > 0.02  # [m]
    page.close()


def test_teaching_mode_warns_when_a_stiff_human_overpowers_the_arm(
    server, new_page, artifacts
) -> None:  # type: ignore[no-untyped-def]
    """Teaching mode with the GUI's stiffest human: a handle 0.35 m ahead makes the limb
    pull with its 140 N cap, more than the Panda's wrist joints can resist (57 N along x
    at home, docs/design.md "Teaching mode"). The arms are dragged past 0.25 m/s, and the
    3D view must say so in red, long enough to be read."""
    before = http_get(server.api + "/api/params")
    page = _open(new_page, server.view)
    try:
        http_send(server.api + "/api/params", "PUT", {"teaching_mode": True})
        http_send(server.api + "/api/params", "PUT", {"G_H": 5000.0, "C_H": 200.0})
        time.sleep(1.5)  # the stiffness ramps in over 0.5 s
        home = np.array(http_get(server.api + "/api/state")["home"])
        alarm = page.get_by_text("past the speed alarm", exact=False).filter(visible=True)
        deadline = time.monotonic() + 90
        far = True
        while True:  # drag away and back until the view shows it (a slow machine's view
            # may take longer to update than one drag's warning is shown)
            target = home + (np.array([0.35, 0.0, 0.0]) if far else 0.0)
            http_send(server.api + "/api/handle", "PUT", {"x_Hd": target.tolist()})
            far = not far
            try:
                alarm.first.wait_for(timeout=5000)
                break
            except PlaywrightTimeout:
                if time.monotonic() > deadline:
                    raise
        state = http_get(server.api + "/api/state")
        assert any("past the speed alarm" in w for w in state["warnings"]), state["warnings"]
        page.screenshot(path=str(artifacts / "e2e_overspeed.png"), timeout=VIEW_TIMEOUT_MS)
    finally:
        restore = {k: before["params"][k] for k in ("teaching_mode", "G_H", "C_H")}
        http_send(server.api + "/api/params", "PUT", restore)
        http_send(server.api + "/api/reset", "POST")
        page.close()
