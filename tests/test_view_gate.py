"""The token gate in front of viser (app/view_gate.py), against a real viser server."""

from __future__ import annotations

import asyncio
import contextlib
import io
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from typing import Any

import pytest
import viser
from websockets.asyncio.client import connect
from websockets.exceptions import InvalidStatus

from app.view_gate import COOKIE, ViewGate

from .browser.chromium import free_port
from .helpers import run_async

TOKEN = "gate-test-token"


@pytest.fixture(scope="module")
def gate() -> Iterator[tuple[ViewGate, Any]]:
    with contextlib.redirect_stdout(io.StringIO()):
        vs = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    vs.scene.add_frame("/marker")
    g = ViewGate("127.0.0.1", free_port(), vs.get_port(), TOKEN)
    g.start()
    yield g, vs
    g.stop()
    vs.stop()


def get(url: str, headers: dict[str, str] | None = None) -> tuple[int, Any, bytes]:
    try:
        with urllib.request.urlopen(urllib.request.Request(url, headers=headers or {})) as r:
            return r.status, r.headers, r.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.headers, exc.read()


def test_no_or_wrong_token_is_401_with_help(gate) -> None:  # type: ignore[no-untyped-def]
    g, _ = gate
    for url in (f"http://127.0.0.1:{g.port}/", f"http://127.0.0.1:{g.port}/?token=nope"):
        status, headers, body = get(url)
        assert status == 401 and b"?token=" in body
        assert "Set-Cookie" not in headers
    status, _, _ = get(f"http://127.0.0.1:{g.port}/", {"Cookie": "garbage;;=%%; =="})
    assert status == 401


def test_token_in_url_serves_viser_and_sets_the_cookie(gate) -> None:  # type: ignore[no-untyped-def]
    g, vs = gate
    status, headers, body = get(f"http://127.0.0.1:{g.port}/?token={TOKEN}")
    direct = get(f"http://127.0.0.1:{vs.get_port()}/")[2]
    assert status == 200 and body == direct
    cookie = headers["Set-Cookie"]
    assert cookie.startswith(f"{COOKIE}={TOKEN}") and "HttpOnly" in cookie
    # later requests of the page pass with the cookie alone; viser's own answers pass
    jar = {"Cookie": f"{COOKIE}={TOKEN}"}
    s2, h2, b2 = get(f"http://127.0.0.1:{g.port}/index.html", jar)
    assert s2 == 200 and b2 == direct and "text/html" in h2["Content-Type"]
    assert get(f"http://127.0.0.1:{g.port}/no-such-file.js", jar)[0] == 404
    assert get(f"http://127.0.0.1:{g.port}/index.html")[0] == 401


async def _ws(port: int, headers: dict[str, str], query: str = "") -> int:
    proto = f"viser-v{viser.__version__}"
    async with connect(
        f"ws://127.0.0.1:{port}/{query}", subprotocols=[proto], additional_headers=headers
    ) as c:
        assert c.subprotocol == proto
        n = 0
        end = time.monotonic() + 1.0
        with contextlib.suppress(TimeoutError):
            while time.monotonic() < end:
                await asyncio.wait_for(c.recv(), 1.0)
                n += 1
        return n


def test_websocket_needs_the_token_and_is_piped_to_viser(gate) -> None:  # type: ignore[no-untyped-def]
    g, _ = gate
    with pytest.raises(InvalidStatus) as exc:
        run_async(_ws(g.port, {}))
    assert exc.value.response.status_code == 401
    n_cookie = run_async(_ws(g.port, {"Cookie": f"{COOKIE}={TOKEN}"}))
    n_query = run_async(_ws(g.port, {}, f"?token={TOKEN}"))
    print(f"messages from viser through the gate: {n_cookie} (cookie), {n_query} (query)")
    assert n_cookie > 0 and n_query > 0  # viser's initial scene, incl. /marker
    assert g.denied >= 1
