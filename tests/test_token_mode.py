"""Token mode (issue #17, app/guard.py): with a bind other than loopback, every route but
/api/health and the landing page wants the token, reads and recordings included; the
landing page takes the token and keeps it in the cookie the 3D view's gate uses.

``hri serve --host 0.0.0.0`` makes a token and passes it to ``start_demo``; the server
test passes one itself and binds 127.0.0.1 (tests stay on loopback), which takes the same
path: the API guarded by app.guard, the 3D view behind app.view_gate.
"""

from __future__ import annotations

import http.client
import json
import re
from pathlib import Path
from typing import Any

import pytest
from fastapi.routing import APIRoute
from fastapi.testclient import TestClient
from starlette.routing import Mount, WebSocketRoute

from app import guard, view_gate
from app.api import create_api
from app.session import LiveSession

from .browser.chromium import free_port

TOKEN = "tok-" + "x" * 20
OPEN = {"/api/health", "/", "/static/style.css"}
BEARER = {"Authorization": f"Bearer {TOKEN}"}


def _session(tmp: Path) -> LiveSession:
    rec = tmp / "recordings"
    rec.mkdir()
    (rec / "older-one.csv").write_text("t,x_Hd_angle\n0.0,0.1\n0.001,0.1\n")
    s = LiveSession("wrist", recordings_dir=rec)
    for _ in range(5):
        s.tick()
    return s


def _concrete(path: str) -> str:
    """A route's path with its parameters filled in with names that exist."""
    return path.replace("{rid}", "older-one").replace("{name}", "paper_point_to_point")


def http_routes(app: Any) -> list[tuple[str, str]]:
    """(method, path) of every HTTP route of the app, static files included."""
    out = []
    for r in app.routes:
        if isinstance(r, APIRoute):
            out += [(m, _concrete(r.path)) for m in sorted(r.methods)]
        elif isinstance(r, Mount):
            out += [("GET", f"{r.path}/style.css"), ("GET", f"{r.path}/index.html")]
        elif not isinstance(r, WebSocketRoute):  # /docs, /openapi.json, ...
            out += [(m, r.path) for m in sorted(getattr(r, "methods", None) or {"GET"})]
    return out


def test_every_route_but_health_and_landing_wants_the_token(tmp_path: Path) -> None:
    app = create_api(_session(tmp_path), token=TOKEN)
    client = TestClient(app)
    routes = http_routes(app)
    paths = {p for _, p in routes}
    for must in ("/api/state", "/api/params", "/api/recordings", "/api/recordings/older-one.csv"):
        assert must in paths
    assert {"/docs", "/openapi.json"} <= paths
    guarded = 0
    for method, path in routes:
        if method == "HEAD":
            continue
        r = client.request(method, path)
        if path in OPEN:
            assert r.status_code == 200, (method, path, r.status_code)
            continue
        assert r.status_code == 401, (method, path, r.status_code)
        assert TOKEN not in r.text and "Bearer" in r.json()["detail"]
        wrong = client.request(method, path, headers={"Authorization": "Bearer nope"})
        assert wrong.status_code == 401, (method, path)
        guarded += 1
    assert guarded >= 20
    # with the token, the reads answer
    assert client.get("/api/recordings", headers=BEARER).json()[0]["id"] == "older-one"
    r = client.get("/api/recordings/older-one.csv", params={"token": TOKEN})
    assert r.status_code == 200 and r.text.startswith("t,x_Hd_angle")
    assert client.get("/docs", headers=BEARER).status_code == 200


def test_loopback_without_a_token_changes_nothing(tmp_path: Path) -> None:
    app = create_api(_session(tmp_path))
    client = TestClient(app)
    for method, path in http_routes(app):
        if method == "GET" and "{" not in path:
            assert client.get(path).status_code != 401, path


def test_landing_page_keeps_the_token_in_the_view_gates_cookie(tmp_path: Path) -> None:
    assert guard.COOKIE == view_gate.COOKIE
    client = TestClient(create_api(_session(tmp_path), token=TOKEN))
    page = client.get("/")
    assert page.status_code == 200 and 'id="token-box"' in page.text
    assert client.get("/api/state").status_code == 401
    bad = client.get("/", params={"token": "nope"}, follow_redirects=False)
    assert bad.status_code == 401 and 'data-bad-token="1"' in bad.text
    assert "set-cookie" not in bad.headers
    r = client.get("/", params={"token": TOKEN}, follow_redirects=False)
    assert r.status_code == 303 and r.headers["location"] == "/"
    cookie = r.headers["set-cookie"]
    assert cookie.startswith(f"{guard.COOKIE}={TOKEN}")
    assert "httponly" in cookie.lower() and "samesite=strict" in cookie.lower()
    # the client now holds the cookie: every read passes, as a browser's would
    assert client.get("/api/state").status_code == 200
    assert client.get("/api/recordings/older-one.csv").status_code == 200
    assert client.post("/api/pause").status_code == 200


def _get(port: int, path: str, headers: dict[str, str] | None = None) -> tuple[int, Any, str]:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    try:
        conn.request("GET", path, headers=headers or {})
        r = conn.getresponse()
        return r.status, r.headers, r.read().decode("utf-8", "replace")
    finally:
        conn.close()


def test_server_in_token_mode_answers_401_everywhere_but_health_and_landing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from app.server import start_demo

    monkeypatch.chdir(tmp_path)  # its recordings go to tmp_path/runs/recordings
    rec = tmp_path / "runs" / "recordings"
    rec.mkdir(parents=True)
    (rec / "someones-motion.csv").write_text("t,x_Hd_angle\n0.0,0.1\n0.001,0.1\n")
    demo = start_demo("127.0.0.1", free_port(), free_port(), "wrist", token=TOKEN)
    try:
        api = int(re.findall(r":(\d+)/", demo.urls["home"])[0])
        view = int(re.findall(r":(\d+)/", demo.urls["3d"])[0])
        status, _, body = _get(api, "/openapi.json", BEARER)
        assert status == 200
        paths = [
            p.replace("{rid}", "someones-motion").replace("{name}", "paper_point_to_point")
            for p, ops in json.loads(body)["paths"].items()
            if "get" in ops
        ]
        paths += ["/docs", "/openapi.json", "/static/index.html", "/static/labs/", "/labs"]
        assert "/api/recordings/someones-motion.csv" in paths
        for path in paths:
            status, headers, body = _get(api, path)
            if path in OPEN:
                assert status == 200, path
                continue
            assert status == 401, (path, status)
            assert TOKEN not in body
        for path in OPEN:
            assert _get(api, path)[0] == 200
        status, _, body = _get(api, "/api/recordings/someones-motion.csv", BEARER)
        assert status == 200 and body.startswith("t,x_Hd_angle")
        assert _get(view, "/")[0] == 401  # the 3D view: its gate
        # the landing page's form: the token becomes the cookie both ports accept
        status, headers, _ = _get(api, f"/?token={TOKEN}")
        assert status == 303
        jar = {"Cookie": headers["Set-Cookie"].split(";")[0]}
        assert _get(api, "/api/recordings", jar)[0] == 200
        assert _get(view, "/", jar)[0] == 200
    finally:
        demo.stop()
