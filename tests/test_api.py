"""The REST + WebSocket API (app/api.py) over a real LiveSession.

No physics thread: each test advances the simulation with ``session.tick()`` so that the
results are deterministic. Every endpoint is exercised with good and bad input; bad input
must be a 4xx naming the field and leave the running state unchanged.
"""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from starlette.testclient import WebSocketDenialResponse
from starlette.websockets import WebSocketDisconnect

from app.api import RECORDING_ID, _RedactToken, create_api, finite_json
from app.session import LiveSession

from .helpers import REPO

TOKEN = "s3cret-token"
JSON = {"content-type": "application/json"}
STATE_KEYS = {"t", "tick", "robot", "paused", "handle", "x_Hd", "lanes", "metrics", "units"}
LANE_KEYS = {"t", "x_Hd", "x", "xd", "x_hat", "f", "u", "tau", "flags", "flag_names"}


def make(
    robot: str = "wrist", tmp: Path | None = None, **kw: Any
) -> tuple[LiveSession, TestClient]:
    rec = (tmp / "recordings") if tmp is not None else None
    session = LiveSession(robot, recordings_dir=rec)
    kw.setdefault("latest_max_age_s", 0.0)  # exact state after each hand-made tick
    kw.setdefault("metrics_max_age_s", 0.0)
    return session, TestClient(create_api(session, **kw))


def ticks(session: LiveSession, n: int) -> None:
    for _ in range(n):
        session.tick()


def strict_json(text: str) -> Any:
    """Parse JSON, failing on NaN / Infinity (what a browser's JSON.parse does)."""

    def bad(c: str) -> Any:
        raise AssertionError(f"non-finite number {c} in JSON")

    return json.loads(text, parse_constant=bad)


def all_numbers_finite(obj: Any) -> bool:
    if isinstance(obj, float):
        return math.isfinite(obj)
    if isinstance(obj, dict):
        return all(all_numbers_finite(v) for v in obj.values())
    if isinstance(obj, list):
        return all(all_numbers_finite(v) for v in obj)
    return True


def snapshot(session: LiveSession) -> tuple[Any, ...]:
    """What a rejected request must not change."""
    return (
        session.params,
        session.target_params,
        dict(session._ramp),
        session.tick_count,
        id(session.lanes),
        session.robot,
        tuple(session.handle),
        session.paused,
        session.autoplay,
    )


# ---------------------------------------------------------------------------- status
def test_health_is_open_and_finite() -> None:
    _, client = make(stats=lambda: {"real_time_factor": float("nan"), "ticks": 3})
    r = client.get("/api/health")
    assert r.status_code == 200
    body = strict_json(r.text)
    assert body["status"] == "ok" and body["robot"] == "wrist"
    assert body["tick"] == 0 and body["paused"] is False and body["t"] == 0.0
    assert body["realtime"] == {"real_time_factor": None, "ticks": 3}
    _, client = make()
    assert client.get("/api/health").json()["realtime"] is None


def test_health_survives_a_broken_stats_callable() -> None:
    def broken() -> dict[str, Any]:
        raise RuntimeError("boom")

    _, client = make(stats=broken)
    r = client.get("/api/health")
    assert r.status_code == 200 and r.json()["realtime"] == {"error": "RuntimeError"}


def test_info_names_axes_and_units() -> None:
    _, client = make(viser_url="http://localhost:8080")
    body = client.get("/api/info").json()
    assert body["n_human"] == 1 and body["axis_names"] == ["angle"]
    assert body["viser_url"] == "http://localhost:8080" and body["auth_required"] is False
    _, client = make("panda")
    assert client.get("/api/info").json()["n_human"] == 3


def test_state_before_and_after_ticks() -> None:
    session, client = make()
    body = strict_json(client.get("/api/state").text)
    assert STATE_KEYS <= body.keys()
    assert body["lanes"] == {} and body["tick"] == 0
    ticks(session, 200)
    r = client.get("/api/state")
    assert r.status_code == 200
    body = strict_json(r.text)
    assert body["tick"] == 200
    assert set(body["lanes"]) == {"fixed", "intent"}
    for lane in body["lanes"].values():
        assert LANE_KEYS <= lane.keys()
    for m in body["metrics"].values():
        assert {"peak_abs_force", "rms_force"} <= m.keys()
    assert all_numbers_finite(body)


def test_intent_lane_needs_less_force_than_fixed_lane() -> None:
    """The paper's claim, through the API: a step of the handle on the wrist, 3 s, with
    the right-hand arm on the paper's policy."""
    session, client = make()
    r = client.put("/api/params", json={"right_lane": "intent"})
    assert r.status_code == 200, r.text
    assert client.put("/api/handle", json={"x_Hd": [0.5]}).status_code == 200
    ticks(session, 3000)
    m = client.get("/api/state").json()["metrics"]
    fixed, intent = m["fixed"]["peak_abs_force"], m["intent"]["peak_abs_force"]
    assert fixed > 0.1
    assert intent < 0.5 * fixed, (intent, fixed)
    assert m["intent"]["rms_force"] < m["fixed"]["rms_force"]


# ---------------------------------------------------------------------------- params
def test_params_get() -> None:
    session, client = make()
    body = client.get("/api/params").json()
    assert body["params"] == session.params.model_dump()
    assert body["target_params"] == session.target_params.model_dump()
    assert body["params"]["robot"] == "wrist" and body["ramping"] == []


def test_params_put_valid_ramps_in() -> None:
    session, client = make()
    old = session.params.G_H
    r = client.put("/api/params", json={"G_H": old + 2.0, "ramp_s": 0.1})
    assert r.status_code == 200, r.text
    body = r.json()
    assert session.target_params.G_H == old + 2.0
    assert body["target_params"]["G_H"] == old + 2.0 and "G_H" in body["ramping"]
    ticks(session, 200)  # 0.2 s > ramp_s
    assert session.params.G_H == old + 2.0
    assert client.get("/api/params").json()["params"]["G_H"] == old + 2.0


def test_params_put_structural_rebuilds() -> None:
    session, client = make()
    ticks(session, 10)
    r = client.put("/api/params", json={"p": 12})
    assert r.status_code == 200, r.text
    assert session.params.p == 12 and session.tick_count == 0
    assert "rebuilt" in r.json()["message"]


def test_params_put_robot_switch_changes_handle_length() -> None:
    session, client = make()
    assert client.put("/api/params", json={"robot": "panda"}).status_code == 200
    assert session.robot == "panda" and session.info.n_human == 3
    assert client.put("/api/handle", json={"x_Hd": [0.5]}).status_code == 422
    x = list(session.home)
    assert client.put("/api/handle", json={"x_Hd": x}).status_code == 200


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ('{"G_H": NaN}', "G_H"),
        ('{"alpha": Infinity}', "alpha"),
        ('{"C_d": -Infinity}', "C_d"),
        ('{"G_H": 1e12}', "G_H"),
        ('{"G_H": -1.0}', "G_H"),
        ('{"dead_zone": -0.5}', "dead_zone"),
        ('{"M_d": 0}', "M_d"),
        ('{"G_H": "soft"}', "G_H"),
        ('{"G_H": "150"}', "G_H"),
        ('{"G_H": true}', "G_H"),
        ('{"G_H": [1, 2]}', "G_H"),
        ('{"p": 2.5}', "p"),
        ('{"p": 0}', "p"),
        ('{"robot": "ur5"}', "robot"),
        ('{"inner_loop": "pid"}', "inner_loop"),
        ('{"stiffness": 3}', "stiffness"),
        ('{"G_d": 50.0}', None),  # C_d² >= 4·M_d·G_d (eq. 20) violated: a model-level error
        ("[1, 2]", None),
        ("not json", None),
    ],
)
def test_params_put_invalid_is_422_and_changes_nothing(body: str, field: str | None) -> None:
    session, client = make()
    ticks(session, 5)
    before = snapshot(session)
    r = client.put("/api/params", content=body, headers=JSON)
    assert r.status_code == 422, r.text
    answer = strict_json(r.text)
    assert isinstance(answer["detail"], str) and answer["detail"]
    if field is not None:
        assert field in answer["detail"]
        assert answer["field"] == field
    assert snapshot(session) == before


def test_params_put_without_body_is_422() -> None:
    _, client = make()
    assert client.put("/api/params").status_code == 422


# ---------------------------------------------------------------------------- handle
def test_handle_valid_moves_wrist() -> None:
    session, client = make()
    r = client.put("/api/handle", json={"x_Hd": [0.3]})
    assert r.status_code == 200
    assert r.json() == {"x_Hd": [0.3], "source": "api"}
    assert list(session.handle) == [0.3] and session.handle_source == "api"
    ticks(session, 500)
    state = client.get("/api/state").json()
    assert state["handle"] == [0.3] and 0.0 < state["x_Hd"][0] <= 0.3
    assert client.put("/api/handle", json={"x_Hd": [-0.2]}).json()["x_Hd"] == [-0.2]
    assert client.put("/api/handle", json={"x_Hd": [0]}).status_code == 200  # int is a number


def test_handle_valid_moves_panda() -> None:
    session, client = make("panda")
    target = [float(v) for v in session.home]
    target[1] += 0.1
    r = client.put("/api/handle", json={"x_Hd": target})
    assert r.status_code == 200, r.text
    assert r.json()["x_Hd"] == pytest.approx(target)
    ticks(session, 100)
    assert all_numbers_finite(strict_json(client.get("/api/state").text))


@pytest.mark.parametrize(
    ("robot", "body"),
    [
        ("wrist", '{"x_Hd": [0.1, 0.2]}'),
        ("wrist", '{"x_Hd": []}'),
        ("wrist", '{"x_Hd": [NaN]}'),
        ("wrist", '{"x_Hd": [Infinity]}'),
        ("wrist", '{"x_Hd": ["0.3"]}'),
        ("wrist", '{"x_Hd": "0.3"}'),
        ("wrist", '{"x_Hd": [true]}'),
        ("wrist", '{"x_Hd": [null]}'),
        ("wrist", '{"x_Hd": [50.0]}'),  # more than 10 rad from the start
        ("wrist", '{"x_Hd": [0.1], "extra": 1}'),
        ("wrist", "{}"),
        ("panda", '{"x_Hd": [0.5]}'),
        ("panda", '{"x_Hd": [0.3, 0.0, NaN]}'),
        ("panda", '{"x_Hd": [0.3, 0.0, 0.4, 0.1]}'),
    ],
)
def test_handle_invalid_is_422(robot: str, body: str) -> None:
    session, client = make(robot)
    before = snapshot(session)
    r = client.put("/api/handle", content=body, headers=JSON)
    assert r.status_code == 422, r.text
    answer = strict_json(r.text)
    assert "x_Hd" in answer["detail"] or "extra" in answer["detail"]
    assert snapshot(session) == before


# ---------------------------------------------------------------------------- control
def test_pause_resume_reset() -> None:
    session, client = make()
    ticks(session, 10)
    r = client.post("/api/pause")
    assert r.status_code == 200 and r.json()["paused"] is True
    ticks(session, 10)
    assert session.tick_count == 10
    assert client.get("/api/health").json()["paused"] is True
    r = client.post("/api/resume")
    assert r.status_code == 200 and r.json()["paused"] is False
    ticks(session, 10)
    assert session.tick_count == 20
    client.put("/api/handle", json={"x_Hd": [0.4]})
    r = client.post("/api/reset")
    assert r.status_code == 200 and r.json()["tick"] == 0 and r.json()["t"] == 0.0
    assert session.tick_count == 0 and client.get("/api/state").json()["lanes"] == {}


def test_control_endpoints_reject_get() -> None:
    _, client = make()
    assert client.get("/api/pause").status_code == 405
    assert client.get("/api/handle").status_code == 405


# ---------------------------------------------------------------------------- scenarios
def test_scenarios_list() -> None:
    _, client = make()
    body = client.get("/api/scenarios").json()
    names = [s["name"] for s in body]
    assert "paper_time_varying" in names and "panda_reach" in names
    assert names == sorted(p.stem for p in (REPO / "scenarios").glob("*.toml"))
    entry = next(s for s in body if s["name"] == "paper_time_varying")
    assert entry["robot"] == "wrist" and "Figs. 6-7" in entry["description"]


def test_scenario_play_and_switch_robot() -> None:
    session, client = make()
    r = client.post("/api/scenarios/paper_point_to_point/play")
    assert r.status_code == 200, r.text
    assert r.json()["scenario"] == "paper_point_to_point" and r.json()["robot"] == "wrist"
    ticks(session, 300)
    state = client.get("/api/state").json()
    assert state["autoplay"] == "paper_point_to_point" and state["handle_source"] == "autoplay"
    r = client.post("/api/scenarios/panda_reach/play")
    assert r.status_code == 200 and r.json()["robot"] == "panda"
    assert session.robot == "panda" and session.info.n_human == 3


@pytest.mark.parametrize("name", ["nope", "paper_time_varying.toml", "..", "%2e%2e", "README"])
def test_scenario_unknown_is_404(name: str) -> None:
    session, client = make()
    before = snapshot(session)
    r = client.post(f"/api/scenarios/{name}/play")
    assert r.status_code == 404, r.text
    assert snapshot(session) == before


# ---------------------------------------------------------------------------- recordings
def test_record_start_stop_download(tmp_path: Path) -> None:
    session, client = make(tmp=tmp_path)
    assert client.post("/api/record/stop").status_code == 409
    r = client.post("/api/record/start")
    assert r.status_code == 200
    rid = r.json()["id"]
    assert RECORDING_ID.fullmatch(rid)
    assert client.post("/api/record/start").status_code == 409  # one at a time
    client.put("/api/handle", json={"x_Hd": [0.2]})
    ticks(session, 250)
    assert client.get("/api/state").json()["recording"] == rid
    r = client.post("/api/record/stop")
    assert r.status_code == 200
    body = r.json()
    assert body == {"id": rid, "url": f"/api/recordings/{rid}.csv", "rows": 250}
    assert client.post("/api/record/stop").status_code == 409
    listing = client.get("/api/recordings").json()
    assert [e["id"] for e in listing] == [rid]
    assert listing[0]["url"] == body["url"] and listing[0]["bytes"] > 0
    r = client.get(body["url"])
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("text/csv")
    lines = r.text.splitlines()
    assert lines[0] == "t,x_Hd_angle"
    assert len(lines) == 251
    t_last, x_last = map(float, lines[-1].split(","))
    assert t_last == pytest.approx(0.249) and 0.0 < x_last < 0.2


def test_recordings_empty_and_unknown(tmp_path: Path) -> None:
    _, client = make(tmp=tmp_path)
    assert client.get("/api/recordings").json() == []
    assert client.get("/api/recordings/20260101-000000-abcdef.csv").status_code == 404
    assert client.get("/api/recordings/nothing").status_code == 404


def test_recordings_lists_earlier_files(tmp_path: Path) -> None:
    rec = tmp_path / "recordings"
    rec.mkdir()
    (rec / "older-one.csv").write_text("t,x_Hd_angle\n0.0,0.1\n")
    (rec / "bad name.csv").write_text("t\n")
    _, client = make(tmp=tmp_path)
    assert [e["id"] for e in client.get("/api/recordings").json()] == ["older-one"]
    assert client.get("/api/recordings/older-one.csv").text.startswith("t,x_Hd_angle")


@pytest.mark.parametrize(
    "path",
    [
        "/api/recordings/..%2Fsecret.csv",
        "/api/recordings/%2e%2e%2fsecret.csv",
        "/api/recordings/..%2F..%2Fsecret.csv",
        "/api/recordings/..%5Csecret.csv",
        "/api/recordings/.secret.csv",
        "/api/recordings/%2Etmp%2Fsecret.csv",
        "/api/recordings/secret%00.csv",
        "/api/recordings/%2Fetc%2Fpasswd.csv",
        "/api/recordings/....csv",
        "/api/recordings/../secret.csv",
        "/api/recordings/" + "a" * 200 + ".csv",
    ],
)
def test_recordings_path_traversal_is_refused(tmp_path: Path, path: str) -> None:
    (tmp_path / "secret.csv").write_text("top secret\n")
    (tmp_path / "recordings").mkdir()
    _, client = make(tmp=tmp_path)
    r = client.get(path)
    assert r.status_code in (404, 422), (path, r.status_code)
    assert "top secret" not in r.text


# ---------------------------------------------------------------------------- websocket
def test_websocket_streams_state_records() -> None:
    session, client = make()
    ticks(session, 20)
    with client.websocket_connect("/ws/telemetry?hz=60") as ws:
        msgs = []
        for _ in range(4):
            ticks(session, 10)
            msgs.append(strict_json(ws.receive_text()))
    for m in msgs:
        assert STATE_KEYS <= m.keys()
        assert set(m["lanes"]) == {"fixed", "intent"}
        assert LANE_KEYS <= m["lanes"]["intent"].keys()
        assert all_numbers_finite(m)
    assert [m["seq"] for m in msgs] == [0, 1, 2, 3]
    assert msgs[-1]["tick"] >= msgs[0]["tick"]


def test_websocket_default_rate() -> None:
    _, client = make()
    with client.websocket_connect("/ws/telemetry") as ws:
        for _ in range(3):
            assert "lanes" in ws.receive_json()


def test_websocket_ignores_malformed_client_frames() -> None:
    session, client = make()
    with client.websocket_connect("/ws/telemetry?hz=50") as ws:
        ws.receive_json()
        ws.send_text("{not json")
        ws.send_bytes(b"\x00\xff\xfe garbage")
        ws.send_text("")
        ws.send_json({"hz": "NaN", "cmd": [1, 2]})
        ws.send_text("x" * 100_000)
        for _ in range(3):
            ticks(session, 5)
            assert STATE_KEYS <= ws.receive_json().keys()
    # and the server still answers afterwards
    assert client.get("/api/health").status_code == 200


def test_websocket_tolerates_disconnects() -> None:
    _, client = make()
    for _ in range(5):
        with client.websocket_connect("/ws/telemetry?hz=60") as ws:
            ws.receive_json()
        # closed by the client right after one message: no error in the app
    with client.websocket_connect("/ws/telemetry?hz=60") as ws:
        ws.close()
    with client.websocket_connect("/ws/telemetry?hz=60") as ws:
        assert "tick" in ws.receive_json()


@pytest.mark.parametrize("hz", ["0", "61", "-5", "abc", "nan", "inf", ""])
def test_websocket_rejects_bad_rate(hz: str) -> None:
    _, client = make()
    with client.websocket_connect(f"/ws/telemetry?hz={hz}") as ws:
        msg = ws.receive_json()
        assert "hz" in msg["error"] and "1..60" in msg["error"]
        with pytest.raises(WebSocketDisconnect) as exc:
            ws.receive_json()
        assert exc.value.code == 1008


# ---------------------------------------------------------------------------- token
CONTROL_CALLS = [
    ("put", "/api/params", {"G_H": 4.0}),
    ("put", "/api/handle", {"x_Hd": [0.1]}),
    ("post", "/api/pause", None),
    ("post", "/api/resume", None),
    ("post", "/api/reset", None),
    ("post", "/api/scenarios/paper_point_to_point/play", None),
    ("post", "/api/record/start", None),
]


def _call(client: TestClient, method: str, url: str, body: Any, **kw: Any) -> Any:
    if body is None:
        return getattr(client, method)(url, **kw)
    return getattr(client, method)(url, json=body, **kw)


@pytest.mark.parametrize(("method", "url", "body"), CONTROL_CALLS)
def test_token_required_on_control_endpoints(
    tmp_path: Path, method: str, url: str, body: Any
) -> None:
    session, client = make(tmp=tmp_path, token=TOKEN)
    before = snapshot(session)
    for kw in ({}, {"headers": {"Authorization": "Bearer wrong"}}, {"params": {"token": "x"}}):
        r = _call(client, method, url, body, **kw)
        assert r.status_code == 401, (kw, r.text)
        assert "Authorization: Bearer" in r.json()["detail"] and "token=" in r.json()["detail"]
        assert TOKEN not in r.text
        assert snapshot(session) == before
    r = _call(client, method, url, body, headers={"Authorization": f"Bearer {TOKEN}"})
    assert r.status_code == 200, r.text
    session.reset()
    session.recording = None
    r = _call(client, method, url, body, params={"token": TOKEN})
    assert r.status_code == 200, r.text


def test_token_mode_guards_reads_too() -> None:
    """Reads need the token as well (tests/test_token_mode.py checks every route)."""
    session, client = make(token=TOKEN)
    ticks(session, 3)
    assert client.get("/api/health").status_code == 200
    for url in ("/api/state", "/api/params", "/api/info", "/api/recordings"):
        assert client.get(url).status_code == 401, url
    info = client.get("/api/info", headers={"Authorization": f"Bearer {TOKEN}"}).json()
    assert info["auth_required"] is True
    assert client.post("/api/record/stop").status_code == 401
    ok = client.post("/api/record/stop", headers={"Authorization": f"bearer {TOKEN}"})
    assert ok.status_code == 409  # authorised, but nothing is recording


def test_token_mode_websocket() -> None:
    _, client = make(token=TOKEN)
    for url in ("/ws/telemetry", "/ws/telemetry?token=nope"):
        with pytest.raises(WebSocketDenialResponse) as exc:
            with client.websocket_connect(url):
                pass
        assert exc.value.status_code == 401
        assert TOKEN not in exc.value.text
    with client.websocket_connect(f"/ws/telemetry?token={TOKEN}&hz=60") as ws:
        assert "lanes" in ws.receive_json()
    with client.websocket_connect(
        "/ws/telemetry", headers={"Authorization": f"Bearer {TOKEN}"}
    ) as ws:
        assert "lanes" in ws.receive_json()


def test_token_is_redacted_from_log_lines() -> None:
    record = logging.LogRecord(
        "uvicorn.access",
        logging.INFO,
        __file__,
        1,
        '%s - "%s %s HTTP/%s" %d',
        ("127.0.0.1:5", "PUT", f"/api/handle?hz=3&token={TOKEN}", "1.1", 200),
        None,
    )
    _RedactToken().filter(record)
    line = record.getMessage()
    assert TOKEN not in line and "token=***" in line and "hz=3" in line


def test_token_must_not_be_empty() -> None:
    with pytest.raises(ValueError, match="token"):
        create_api(LiveSession("wrist"), token="")


# ---------------------------------------------------------------------------- pages
def test_landing_page_with_and_without_viser() -> None:
    _, client = make(viser_url="http://localhost:8080/")
    r = client.get("/")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    page = r.text
    assert 'href="http://localhost:8080/"' in page
    for link in ('href="/docs"', 'href="/api/recordings"', "/api/state", "Li and S. S. Ge"):
        assert link in page
    assert "<!--VISER_LINK-->" not in page and "<!--LABS_LINK-->" not in page
    assert "http://" not in page.replace("http://localhost:8080/", "")  # no CDN
    assert "https://" not in page
    _, client = make(viser_url=None)
    assert "not running" in client.get("/").text


def test_landing_page_escapes_viser_url() -> None:
    _, client = make(viser_url='http://x/"><script>alert(1)</script>')
    assert "<script>alert(1)" not in client.get("/").text


def test_static_files_and_labs(tmp_path: Path) -> None:
    _, client = make()
    assert client.get("/static/style.css").status_code == 200
    assert client.get("/static/index.html").status_code == 200
    labs_present = (REPO / "static" / "labs").is_dir()
    r = client.get("/labs", follow_redirects=False)
    assert r.status_code == (307 if labs_present else 404)
    # a static dir with labs
    (tmp_path / "labs").mkdir()
    (tmp_path / "labs" / "index.html").write_text("<h1>Lab 1</h1>")
    (tmp_path / "index.html").write_text("<p><!--VISER_LINK--> <!--LABS_LINK--></p>")
    _, client = make(static_dir=tmp_path)
    assert 'href="/static/labs/"' in client.get("/").text
    assert client.get("/labs").text == "<h1>Lab 1</h1>"


def test_openapi_docs() -> None:
    _, client = make(token=TOKEN)
    auth = {"Authorization": f"Bearer {TOKEN}"}
    assert client.get("/docs").status_code == 401  # token mode: the docs too
    assert client.get("/docs", headers=auth).status_code == 200
    spec = client.get("/openapi.json", headers=auth).json()
    for path in (
        "/api/health",
        "/api/state",
        "/api/params",
        "/api/handle",
        "/api/pause",
        "/api/resume",
        "/api/reset",
        "/api/scenarios",
        "/api/scenarios/{name}/play",
        "/api/record/start",
        "/api/record/stop",
        "/api/recordings",
        "/api/recordings/{rid}.csv",
    ):
        assert path in spec["paths"], path
    assert spec["paths"]["/api/handle"]["put"].get("security")
    assert "security" not in spec["paths"]["/api/health"]["get"]


# ---------------------------------------------------------------------------- helpers
def test_finite_json() -> None:
    import numpy as np

    data = {"a": float("nan"), "b": [1.0, float("inf"), np.float64(2.0)], "c": np.array([1, 2])}
    assert finite_json(data) == {"a": None, "b": [1.0, None, 2.0], "c": [1, 2]}
    assert finite_json({"t": (np.nan, True, None, "s")}) == {"t": [None, True, None, "s"]}


def test_handle_lock_one_driver_at_a_time() -> None:
    """Two API clients: the second gets 409 while the first holds the handle; after a
    release (or 0.5 s of silence) it may drive."""
    from app.session import LiveSession as _LS

    s = _LS("wrist")
    client = TestClient(create_api(s))
    r = client.put("/api/handle", json={"x_Hd": [0.2], "owner": "alice", "hold": True})
    assert r.status_code == 200
    assert client.get("/api/handle/lock").json() == {"owner": "alice", "holding": True}
    r = client.put("/api/handle", json={"x_Hd": [0.4], "owner": "bob"})
    assert r.status_code == 409 and "alice" in r.json()["detail"]
    assert s.handle[0] == 0.2  # unchanged
    assert client.post("/api/handle/release", params={"owner": "alice"}).json()["released"]
    r = client.put("/api/handle", json={"x_Hd": [0.4], "owner": "bob"})
    assert r.status_code == 200 and s.handle[0] == 0.4
    r = client.put("/api/handle", json={"x_Hd": [0.1], "owner": "bad owner!"})
    assert r.status_code == 422


def test_classroom_endpoint_outside_classroom_mode_is_404_with_how_to() -> None:
    _, client = make()
    r = client.get("/api/classroom")
    assert r.status_code == 404 and "--classroom" in r.json()["detail"]


def test_classroom_endpoint_reports_the_seats() -> None:
    session = LiveSession("wrist")
    room = {"seats": 3, "taken": 1, "turned_away": 0, "clients": [{"client_id": 4}]}
    client = TestClient(create_api(session, classroom=lambda: room))
    assert client.get("/api/classroom").json() == room


def test_robust_arm_needs_less_force_on_a_voluntary_motion() -> None:
    """The default right-hand arm (robust policy) against the fixed arm, through the
    API: the handle moved along a 0.25 Hz sine of 0.3 rad, as a hand would."""
    session, client = make()
    assert client.get("/api/params").json()["params"]["right_lane"] == "intent_robust"
    for k in range(60):  # 6 s, a handle update every 0.1 s
        x = 0.3 * math.sin(2 * math.pi * 0.25 * 0.1 * k)
        assert client.put("/api/handle", json={"x_Hd": [x]}).status_code == 200
        ticks(session, 100)
    m = client.get("/api/state").json()["metrics"]
    assert m["intent"]["peak_abs_force"] < 0.5 * m["fixed"]["peak_abs_force"], m
    assert m["intent"]["human_work"] < 0.5 * m["fixed"]["human_work"], m


def test_robust_arm_holds_still_with_the_stiffest_human() -> None:
    """Issue #11, live: with G_H = 5000 N/m (the GUI's top value) and matching damping
    (C_H = 0.05 s × G_H), the robust arm at rest moves its torques no more than the
    fixed arm does: total variation per second at most the fixed arm's."""
    session, client = make("panda")
    r = client.put("/api/params", json={"G_H": 5000.0, "C_H": 250.0, "ramp_s": 0.0})
    assert r.status_code == 200, r.text
    ticks(session, 500)  # settle the parameter change
    session.reset()
    ticks(session, 3000)
    tv = {}
    for name, lane in session.lanes.items():
        tau = lane.rows[:3000, lane.layout.slices()["tau"]]
        tv[name] = float(abs(tau[1:] - tau[:-1]).sum() / 3.0)
        flags = lane.rows[:3000, lane.layout.slices()["flags"]][:, 0].astype(int)
        assert not (flags & ~(1 << 5)).any(), (name, set(flags.tolist()))  # only the box
    assert tv["intent"] <= tv["fixed"] + 1e-9, tv


def test_either_arm_runs_any_lane_of_the_scenario() -> None:
    """Lanes are configuration live too: GET /api/lanes lists the base scenario's lanes,
    PUT /api/params with left_lane/right_lane puts any of them on either arm, and the
    state says which lane each arm runs."""
    session, client = make()
    body = client.get("/api/lanes").json()
    names = [lane["name"] for lane in body["available"]]
    assert {"fixed", "intent", "intent_robust"} <= set(names)
    assert body["slots"]["fixed"]["name"] == "fixed"
    assert body["slots"]["intent"]["name"] == "intent_robust"
    r = client.put("/api/params", json={"left_lane": "intent", "right_lane": "fixed"})
    assert r.status_code == 200, r.text
    assert session.lanes["fixed"].config.rest == "intent"
    assert session.lanes["intent"].config.rest == "fixed"
    assert client.put("/api/handle", json={"x_Hd": [0.4]}).status_code == 200
    ticks(session, 2000)
    st = client.get("/api/state").json()
    assert st["slots"]["fixed"]["name"] == "intent" and st["slots"]["intent"]["rest"] == "fixed"
    m = st["metrics"]  # the paper's lane is now on the left and needs less force
    assert m["fixed"]["peak_abs_force"] < 0.5 * m["intent"]["peak_abs_force"], m


def test_an_unknown_lane_is_rejected_and_changes_nothing() -> None:
    session, client = make()
    gen = session.generation
    r = client.put("/api/params", json={"right_lane": "no_such_lane"})
    assert r.status_code == 422
    assert "right_lane" in r.text and "no_such_lane" in r.text and "intent_robust" in r.text
    assert session.generation == gen
    assert client.get("/api/lanes").json()["slots"]["intent"]["name"] == "intent_robust"
    r = client.put("/api/params", json={"left_lane": "../etc"})
    assert r.status_code == 422 and "left_lane" in r.text
