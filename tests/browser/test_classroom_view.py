"""Classroom mode in a real browser: a student sees their own pair of arms and panels
while another client holds the second seat; a third client is told the room is full.
(The second student is a headless viser client, tests/viser_client.py: two
software-rendered WebGL pages do not both fit on two cores.)"""

from __future__ import annotations

import json
import urllib.request

import pytest

from ..helpers import wait_for
from ..viser_client import ViserClient
from .pages import VIEW_TIMEOUT_MS, wait_for_view

# [ms] a page opened, or shot, while another seat's physics runs on the same two cores
SEATED_TIMEOUT_MS = 2 * VIEW_TIMEOUT_MS

pytestmark = pytest.mark.browser


def _room(server) -> dict:  # type: ignore[no-untyped-def]
    with urllib.request.urlopen(server.api + "/api/classroom", timeout=10) as r:
        return json.loads(r.read())


def test_each_student_gets_own_arms_and_a_full_room_says_so(
    classroom_server, new_page, artifacts
) -> None:  # type: ignore[no-untyped-def]
    page = new_page(1600, 900)
    page.goto(classroom_server.view)
    wait_for_view(page, "Fixed-rest impedance", "Robust intention estimation", settle_ms=5000)
    # the screenshot before the second seat starts (Playwright waits for a rendered frame).
    # Until the view dropped viser's environment map (app.scene._light), prefiltering it
    # froze a software-rendered page for 8-11 s after the seat's arms arrived, and the
    # first view or screenshot took 69-231 s on an idle machine here and over 180 s in CI
    page.screenshot(path=str(artifacts / "classroom_seat.png"), timeout=SEATED_TIMEOUT_MS)
    other = ViserClient(f"ws://127.0.0.1:{classroom_server.port}")
    try:
        wait_for(
            lambda: sum("realtime" in c for c in _room(classroom_server)["clients"]) == 2,
            timeout=120,
            what="both seats running",
        )
        assert page.get_by_text("Human force f").count() >= 2  # this student's panels
        room = _room(classroom_server)
        assert room["taken"] == 2
        assert len({c["realtime"]["pid"] for c in room["clients"]}) == 2
        page.close()  # frees seat 1 ...
        wait_for(lambda: _room(classroom_server)["taken"] == 1, what="seat 1 freed")
        third = new_page(1200, 700)
        third.goto(classroom_server.view)  # ... which the next student takes
        wait_for_view(third, "Fixed-rest impedance", settle_ms=0, timeout_ms=SEATED_TIMEOUT_MS)
        fourth = new_page(1200, 700)
        fourth.goto(classroom_server.view)
        fourth.get_by_text("The classroom is full").first.wait_for(timeout=SEATED_TIMEOUT_MS)
        fourth.screenshot(path=str(artifacts / "classroom_full.png"), timeout=SEATED_TIMEOUT_MS)
        assert _room(classroom_server)["turned_away"] >= 1
    finally:
        other.close()
