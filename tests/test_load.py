"""Behaviour under load (issue #17): a short run of benchmarks/bench_load.py against a
real ``hri serve`` (10 WebSocket subscribers, 50 requests/s, 20 s, plus one subscriber
that never reads), and the pieces that keep the server bounded. Behaviour only: no 5xx,
no queue that grows for a slow client, physics still ticking. No timing is asserted."""

from __future__ import annotations

import asyncio
from pathlib import Path
from typing import Any

from fastapi.testclient import TestClient
from starlette.testclient import WebSocketDenialResponse

from app.api import create_api
from app.guard import Guard
from app.session import LiveSession

from .helpers import load_benchmark, run_async


def test_short_load_run_no_5xx_no_backlog_physics_ticking() -> None:
    bench = load_benchmark("bench_load")
    r = bench.run(subscribers=10, rate=50.0, seconds=20.0, stalled=1, warmup=2.0, stalled_wait=40.0)
    print(bench.HEAD)
    print(bench.row(r))
    assert r["http_5xx"] == 0, r["status"]
    assert r["transport_errors"] == {}
    assert r["status"].get(200, 0) > 100  # the REST clients were served
    assert r["ws_closed_early"] == 0 and r["ws_refused"] == 0
    assert r["ws_received_min"] > 0  # every subscriber got messages
    # the subscriber that never reads was dropped (within 40 s more), not buffered for
    assert r["server"]["ws_dropped_slow"] >= 1
    assert r["ticks"] > 0 and r["physics_alive"] and r["physics_restarts"] == 0


def test_state_document_is_built_once_for_many_readers(tmp_path: Path) -> None:
    s = LiveSession("wrist", recordings_dir=tmp_path)
    for _ in range(50):
        s.tick()
    app = create_api(s, latest_max_age_s=60.0)  # every read below within one age
    client = TestClient(app)
    bodies = {client.get("/api/state").text for _ in range(30)}
    with client.websocket_connect("/ws/telemetry?hz=60") as ws:
        msgs = [ws.receive_json() for _ in range(3)]
    assert len(bodies) == 1 and app.state.snapshots.builds == 1
    assert [m["seq"] for m in msgs] == sorted(m["seq"] for m in msgs)
    assert all(m["tick"] == 50 for m in msgs)


def test_subscribers_beyond_the_bound_get_503(tmp_path: Path) -> None:
    client = TestClient(
        create_api(LiveSession("wrist", recordings_dir=tmp_path), max_subscribers=2)
    )
    with (
        client.websocket_connect("/ws/telemetry") as a,
        client.websocket_connect("/ws/telemetry") as b,
    ):
        a.receive_json()
        b.receive_json()
        try:
            with client.websocket_connect("/ws/telemetry"):
                raise AssertionError("a third subscriber was accepted")
        except WebSocketDenialResponse as exc:
            assert exc.status_code == 503 and "busy" in exc.text
        assert client.get("/api/health").json()["server"]["ws_refused_busy"] == 1
    with client.websocket_connect("/ws/telemetry") as c:  # room again
        assert "lanes" in c.receive_json()


def test_requests_beyond_the_bound_get_503_at_once() -> None:
    """Guard: with ``max_in_flight`` requests in progress the next is refused with 503
    and Retry-After, without waiting; health passes; once one ends, requests pass."""
    release = asyncio.Event()

    async def slow_app(scope: Any, receive: Any, send: Any) -> None:
        await release.wait()
        await send({"type": "http.response.start", "status": 200, "headers": []})
        await send({"type": "http.response.body", "body": b"ok"})

    async def scenario() -> list[Any]:
        guard = Guard(slow_app, token=None, max_in_flight=2)

        async def call(path: str) -> list[dict[str, Any]]:
            sent: list[dict[str, Any]] = []

            async def send(m: dict[str, Any]) -> None:
                sent.append(m)

            async def receive() -> dict[str, Any]:
                return {"type": "http.request", "body": b""}

            await guard({"type": "http", "path": path, "headers": []}, receive, send)
            return sent

        held = [asyncio.create_task(call("/api/state")) for _ in range(2)]
        await asyncio.sleep(0.05)
        refused = await asyncio.wait_for(call("/api/state"), 5.0)  # at once
        health = asyncio.create_task(call("/api/health"))
        await asyncio.sleep(0.05)
        in_flight = guard.stats["http_in_flight"]
        release.set()
        done = await asyncio.gather(*held, health)
        after = await call("/api/state")
        return [refused, done, after, in_flight, guard.stats]

    refused, done, after, in_flight, stats = run_async(scenario())
    assert refused[0]["status"] == 503
    headers = dict(refused[0]["headers"])
    assert headers[b"retry-after"] == b"1" and b"busy" in refused[1]["body"]
    assert all(d[0]["status"] == 200 for d in done)  # the held ones and health
    assert in_flight == 2 and after[0]["status"] == 200
    assert stats["http_refused_busy"] == 1 and stats["http_in_flight"] == 0
