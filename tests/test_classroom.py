"""Classroom mode (app/classroom.py): each viser client gets its own pair of arms in its
own physics process; a full classroom turns the next client away; a disconnect frees the
seat. Driven by headless viser clients (tests/viser_client.py) against the real server."""

from __future__ import annotations

import json
import urllib.request
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from app.server import start_demo

from .browser.chromium import free_port
from .helpers import load_benchmark, wait_for
from .viser_client import ViserClient


def _classroom(demo: Any) -> dict[str, Any]:
    with urllib.request.urlopen(demo.urls["home"] + "api/classroom", timeout=10) as r:
        return json.loads(r.read())


@pytest.fixture(scope="module")
def demo() -> Iterator[Any]:
    d = start_demo("127.0.0.1", free_port(), free_port(), "wrist", classroom=2)
    yield d
    d.stop()


def test_each_client_gets_its_own_arms_and_a_full_room_says_so(demo) -> None:  # type: ignore[no-untyped-def]
    url = f"ws://127.0.0.1:{demo.viser_server.get_port()}"
    a, b = ViserClient(url), ViserClient(url)
    try:
        wait_for(
            lambda: sum(1 for c in _classroom(demo)["clients"] if "realtime" in c) == 2,
            what="two seats running",
        )
        room = _classroom(demo)
        print("classroom:", json.dumps(room)[:400])
        assert room["taken"] == 2 and room["seats"] == 2
        pids = {c["realtime"]["pid"] for c in room["clients"]}
        assert len(pids) == 2, "one physics process per seat"
        assert demo.physics.session.pid not in pids, "and not the shared session's"
        assert all(c["realtime"]["alive"] for c in room["clients"])

        # a third client is turned away, and is told so
        c = ViserClient(url)
        wait_for(lambda: _classroom(demo)["turned_away"] == 1, what="the third client refused")
        c.close()

        # turning seat A's handle (the wrist's ring) moves A's arm only
        seats = demo.classroom.seats
        id_a, id_b = sorted(seats)  # client ids are handed out in connection order
        seat_a, seat_b = seats[id_a].session, seats[id_b].session
        wait_for(lambda: a.received > 10 and b.received > 10, what="scenes sent to both")
        b_before = seat_b.latest()["handle"]
        owner = str(id_a)  # a client-scoped node answers to its client's id
        a.send(
            {"type": "TransformControlsDragStartMessage", "name": "/demo/handle", "owner": owner}
        )
        for k in range(1, 6):
            ang = 0.05 * k  # about the hinge (y)
            a.send(
                {
                    "type": "TransformControlsUpdateMessage",
                    "name": "/demo/handle",
                    "wxyz": [float(np.cos(ang / 2)), 0.0, float(np.sin(ang / 2)), 0.0],
                    "position": [0.0, 0.0, 0.0],
                    "owner": owner,
                }
            )

        def turned() -> bool:
            lat = seat_a.latest()
            return lat["handle_source"] == "browser" and abs(lat["handle"][0]) > 0.2

        wait_for(turned, what="seat A's handle turned by the last update (0.25 rad)")
        assert seat_b.latest()["handle"] == b_before
        assert seat_b.latest()["handle_source"] != "browser"
    finally:
        a.close()
        b.close()
    wait_for(lambda: _classroom(demo)["taken"] == 0, what="seats freed on disconnect")
    wait_for(lambda: not seat_a.alive() and not seat_b.alive(), what="seat processes stopped")


def test_classroom_benchmark_runs_two_sessions_side_by_side() -> None:
    """Smoke run of benchmarks/bench_classroom.py (the figure itself is a benchmark)."""
    res = load_benchmark("bench_classroom").run(2, 2.0)
    print("classroom smoke:", res)
    assert res["sessions"] == 2 and len(res["sim_over_wall_each"]) == 2
    assert all(r > 0.5 for r in res["sim_over_wall_each"])  # both physics processes ran
