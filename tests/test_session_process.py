"""The live session in its own process (app/session_process.py), through the REST API.

A real child process runs the session and its 1 kHz physics thread; the tests drive it
through ``create_api`` exactly as ``hri serve`` does, and check that what the parent
reads from shared memory is what the child computed.
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.api import create_api
from app.session import TelemetryReader
from app.session_process import SessionProcess

from .helpers import wait_for

JSON = {"content-type": "application/json"}


@pytest.fixture(scope="module")
def proc(tmp_path_factory: pytest.TempPathFactory) -> Iterator[SessionProcess]:
    s = SessionProcess("panda", recordings_dir=tmp_path_factory.mktemp("rec"))
    s.wait_ready()
    yield s
    s.stop()


@pytest.fixture(scope="module")
def client(proc: SessionProcess) -> TestClient:
    return TestClient(create_api(proc, stats=proc.stats))


def test_child_ticks_in_real_time(proc: SessionProcess, client: TestClient) -> None:
    t0, k0 = time.monotonic(), proc.stats()["ticks"]
    time.sleep(1.0)
    h = client.get("/api/health").json()
    rt = h["realtime"]
    rate = (rt["ticks"] - k0) / (time.monotonic() - t0)
    print(f"child tick rate {rate:.0f}/s, late {rt['late_fraction']:.4f}, pid {rt['pid']}")
    assert rt["process"] == "separate" and rt["alive"] is True
    assert rt["pid"] != os.getpid()
    assert 800 < rate < 1100
    assert h["robot"] == "panda"


def test_shared_memory_rows_match_the_childs_latest_record(proc: SessionProcess) -> None:
    proc.set_handle(proc.home + np.array([0.05, 0.0, 0.0]), source="api")
    time.sleep(0.5)
    proc.pause()
    try:
        lat = proc.latest()
        tel = proc.telemetry(0.2)
        assert lat["tick"] == proc.tick_count
        for name, lt in tel.items():
            row = lt.rows[-1]
            sl = lt.layout.slices()
            assert row[sl["t"]][0] == pytest.approx(lat["lanes"][name]["t"][0], abs=0)
            np.testing.assert_array_equal(row[sl["tau"]], lat["lanes"][name]["tau"])
            np.testing.assert_array_equal(row[sl["x"]], lat["lanes"][name]["x"])
    finally:
        proc.resume()


def test_sustained_motion_intent_lane_needs_less_force(
    proc: SessionProcess, client: TestClient
) -> None:
    home = client.get("/api/state").json()["home"]
    for i in range(60):  # 3 s sweep along y, 0.15 m
        y = home[1] + 0.15 * np.sin(2 * np.pi * i / 60)
        r = client.put("/api/handle", json={"x_Hd": [home[0], y, home[2]]})
        assert r.status_code == 200
        time.sleep(0.05)
    # the sweep's own telemetry (the running metrics also hold earlier tests' steps)
    tel = proc.telemetry(2.5)
    peak = {n: float(np.linalg.norm(lt["f"], axis=1).max()) for n, lt in tel.items()}
    print(f"peak force over the sweep: fixed {peak['fixed']:.3f} N, intent {peak['intent']:.3f} N")
    assert peak["fixed"] > 1.0
    assert peak["intent"] < 0.5 * peak["fixed"]


def test_bad_values_are_422_with_the_field_and_change_nothing(client: TestClient) -> None:
    before = client.get("/api/params").json()["target_params"]
    r = client.put("/api/params", content='{"G_H": 1e12}', headers=JSON)
    assert r.status_code == 422 and "G_H" in r.text
    r = client.put("/api/handle", content='{"x_Hd": [NaN, 0, 0]}', headers=JSON)
    assert r.status_code == 422
    assert client.get("/api/params").json()["target_params"] == before


def test_handle_lock_is_enforced_across_the_process_boundary(client: TestClient) -> None:
    home = client.get("/api/state").json()["home"]
    a = client.put("/api/handle", json={"x_Hd": home, "owner": "alice", "hold": True})
    b = client.put("/api/handle", json={"x_Hd": home, "owner": "bob", "hold": True})
    assert a.status_code == 200 and b.status_code == 409 and "alice" in b.text
    assert client.get("/api/handle/lock").json()["owner"] == "alice"
    assert client.post("/api/handle/release", params={"owner": "alice"}).json()["released"]


def test_robot_switch_maps_the_new_generation(proc: SessionProcess, client: TestClient) -> None:
    gen = proc.generation
    r = client.put("/api/params", json={"robot": "wrist"})
    assert r.status_code == 200
    assert proc.generation == gen + 1 and proc.robot == "wrist"
    wait_for(lambda: proc.tick_count > 600, what="wrist ticks")
    tel = proc.telemetry(0.5)
    assert tel["intent"].layout.nh == 1 and tel["intent"].rows.shape[0] == 500
    assert np.all(np.isfinite(tel["intent"].t))
    old = list(Path(proc._root).glob(f"g{gen}-*"))
    assert old == [], "the previous generation's shared files are removed"
    assert client.put("/api/params", json={"robot": "panda"}).status_code == 200
    assert proc.robot == "panda"


def test_lane_choice_crosses_the_process_boundary(proc: SessionProcess, client: TestClient) -> None:
    """The arms' lanes are chosen in the parent and run in the child; the parent's
    ``slots`` and the child's state agree, and keep through a robot switch."""
    assert client.put("/api/params", json={"left_lane": "intent"}).status_code == 200
    try:
        assert proc.slots["fixed"].name == "intent" and proc.slots["fixed"].rest == "intent"
        wait_for(lambda: proc.tick_count > 10, what="ticks")
        assert client.get("/api/state").json()["slots"]["fixed"]["name"] == "intent"
        assert client.put("/api/params", json={"robot": "wrist"}).status_code == 200
        assert proc.slots["fixed"].name == "intent"  # the arms keep their lanes
    finally:
        client.put("/api/params", json={"robot": "panda", "left_lane": "fixed"})
    assert proc.slots["fixed"].name == "fixed"


def test_recording_round_trip(client: TestClient) -> None:
    rid = client.post("/api/record/start").json()["id"]
    time.sleep(0.3)
    out = client.post("/api/record/stop").json()
    assert out["id"] == rid and out["rows"] > 200
    csv = client.get(f"/api/recordings/{rid}.csv")
    assert csv.status_code == 200
    assert len(csv.text.strip().splitlines()) == out["rows"] + 1


def test_reader_skips_the_rows_being_overwritten() -> None:
    class Fake(TelemetryReader):
        capacity, dt, read_margin = 100, 0.01, 10

    idx = Fake()._window_index(5.0, 1234)
    assert idx.size == 90 and idx[-1] == 1233 % 100
    assert 1234 % 100 not in idx  # the row being written next
    assert Fake()._window_index(0.05, 1234).tolist() == [29, 30, 31, 32, 33]


def test_killed_child_is_restarted_with_the_users_parameters(tmp_path: Path) -> None:
    s = SessionProcess("wrist", recordings_dir=tmp_path)
    try:
        s.update_params({"robot": "wrist", "G_H": 4.0, "ramp_s": 0.0})
        wait_for(lambda: s.params.G_H == 4.0, what="G_H ramp")
        pid = s.pid
        os.kill(pid, signal.SIGKILL)
        wait_for(lambda: not s.alive(), what="the child to die")
        health = TestClient(create_api(s, stats=s.stats)).get("/api/health").json()
        assert health["status"] == "physics not running"
        assert health["realtime"]["alive"] is False
        lat = s.latest()  # the next call restarts it
        assert s.pid != pid and s.restarts == 1
        assert lat["robot"] == "wrist" and s.target_params.G_H == 4.0
        assert "restarted" in s.message
        wait_for(s.alive, what="the new child to tick")
    finally:
        s.stop()
    assert not Path(s._root).exists(), "shared files are removed on stop"
    assert s._proc.poll() is not None


def test_child_exits_when_its_parent_goes(tmp_path: Path) -> None:
    s = SessionProcess("wrist", recordings_dir=tmp_path)
    s.wait_ready()
    s._conn.close()  # what the parent's death looks like from the child
    s._proc.wait(10.0)
    assert s._proc.returncode is not None
    assert not Path(s._root).exists(), "the child removes the shared files itself"
    s.stop()


def test_folders_of_dead_sessions_are_swept(tmp_path: Path) -> None:
    import subprocess
    import sys

    from app.session_process import SHM_PREFIX, _shm_root

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    base = Path(_shm_root() or tmp_path)
    stale = base / f"{SHM_PREFIX}test-stale"
    stale.mkdir(exist_ok=True)
    (stale / "owner").write_text(str(dead.pid))
    (stale / "g1-fixed-rows.f64").write_bytes(b"\0" * 64)
    s = SessionProcess("wrist", recordings_dir=tmp_path)
    try:
        assert not stale.exists()
    finally:
        s.stop()
