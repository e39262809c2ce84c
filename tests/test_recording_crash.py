"""Crash-safe recordings (app/recording_store.py): a recording streams to a journal as it
runs, and one cut short by a crash is recovered at the next start, listed as "recovered
(ended early)", downloadable and replayable headless like any other.

Two crashes, each ~10 s into a recording: the physics process SIGKILLed (the server
restarts it), and the whole server SIGKILLed with its physics process (as a power cut
would). Afterwards the recording must hold every row up to at most 1 s before the kill.
"""

from __future__ import annotations

import http.client
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.api import create_api
from app.cli import main as hri
from app.recording_store import ENDED_EARLY, RecordingJournal, recover_journals
from app.session_process import SessionProcess
from hri_labs.recording import read_recording

from .helpers import REPO, wait_for

RECORD_S = 10.0  # [s] into the recording when the crash comes
DT = 1e-3  # [s] the Panda session's step: one row per tick
LOST_MAX = 1.0  # [s] at most this much before the kill may be missing


def _check_recovered(entry: dict[str, Any], csv_text: str, rows_at_kill: int) -> None:
    """The listing entry and the CSV of a recovered recording."""
    assert entry["status"] == ENDED_EARLY
    lines = csv_text.strip().splitlines()
    assert lines[0] == "t,x_Hd_x,x_Hd_y,x_Hd_z"
    rows = len(lines) - 1
    print(f"rows recorded by the kill >= {rows_at_kill}, recovered {rows}")
    assert entry["rows"] == rows
    assert rows >= rows_at_kill - round(LOST_MAX / DT), "more than 1 s lost"
    assert rows <= rows_at_kill + round(3.0 / DT)
    t = np.array([float(line.split(",")[0]) for line in lines[1:]])
    np.testing.assert_allclose(np.diff(t), DT, atol=1e-6)  # no row missing in between
    assert entry["duration_s"] == pytest.approx(t[-1])


def _replays(csv_text: str, tmp: Path) -> None:
    """``hri run --replay`` runs it headless and writes the run's outputs."""
    rec = tmp / "recovered.csv"
    rec.write_text(csv_text)
    data = read_recording(rec)
    assert data.robot == "panda" and np.all(np.isfinite(data.x))
    out = tmp / "replay"
    code = hri(["run", "--replay", str(rec), "--duration", "1.0", "--out", str(out), "--quiet"])
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert {"fixed", "intent"} <= set(summary["lanes"])


def _sweep(proc: SessionProcess, home: list[float], seconds: float) -> None:
    """Move the handle (a recording of a real motion), for ``seconds``."""
    t0 = time.monotonic()
    while (el := time.monotonic() - t0) < seconds:
        proc.set_handle([home[0], home[1] + 0.1 * np.sin(el), home[2]], source="api")
        time.sleep(0.05)


def test_physics_process_killed_mid_recording(tmp_path: Path) -> None:
    proc = SessionProcess("panda", recordings_dir=tmp_path / "rec")
    try:
        client = TestClient(create_api(proc, stats=proc.stats))
        home = client.get("/api/state").json()["home"]
        rid = client.post("/api/record/start").json()["id"]
        tick0 = proc.tick_count
        _sweep(proc, home, RECORD_S)
        rows_at_kill = proc.tick_count - tick0
        os.kill(proc.pid or 0, signal.SIGKILL)
        wait_for(lambda: not proc.alive(), what="the physics process to die")
        listing = client.get("/api/recordings").json()  # restarts it, which recovers
        assert proc.restarts == 1
        entry = next(e for e in listing if e["id"] == rid)
        r = client.get(entry["url"])
        assert r.status_code == 200
        _check_recovered(entry, r.text, rows_at_kill)
        assert client.get("/api/state").json()["recording"] is None
        # a new recording works after the restart
        assert client.post("/api/record/start").status_code == 200
        time.sleep(0.3)
        assert client.post("/api/record/stop").json()["rows"] > 100
    finally:
        proc.stop()
    _replays(r.text, tmp_path)


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _request(port: int, method: str, path: str) -> tuple[int, str]:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    try:
        conn.request(method, path)
        resp = conn.getresponse()
        return resp.status, resp.read().decode()
    finally:
        conn.close()


def _serve(cwd: Path) -> tuple[subprocess.Popen[bytes], int]:
    """``hri serve`` on loopback, in its own process group, started in ``cwd`` (its
    recordings go to cwd/runs/recordings); returns once the API answers."""
    api = _free_port()
    cmd = [sys.executable, "-m", "app.cli", "serve", "--port", str(_free_port())]
    proc = subprocess.Popen(
        [*cmd, "--api-port", str(api)],
        cwd=cwd,
        env=dict(os.environ, PYTHONPATH=str(REPO)),
        stdout=subprocess.DEVNULL,
        start_new_session=True,
    )

    def up() -> bool:
        assert proc.poll() is None, "hri serve exited"
        try:
            return _request(api, "GET", "/api/health")[0] == 200
        except OSError:
            return False

    wait_for(up, timeout=180, what="hri serve to answer")
    return proc, api


def test_whole_server_killed_mid_recording(tmp_path: Path) -> None:
    server, api = _serve(tmp_path)
    try:
        status, body = _request(api, "POST", "/api/record/start")
        assert status == 200
        rid = json.loads(body)["id"]
        tick0 = json.loads(_request(api, "GET", "/api/state")[1])["tick"]
        time.sleep(RECORD_S)
        rows_at_kill = json.loads(_request(api, "GET", "/api/state")[1])["tick"] - tick0
    finally:
        os.killpg(server.pid, signal.SIGKILL)  # the server and its physics process
        server.wait(10)
    journal = tmp_path / "runs" / "recordings" / f".{rid}.journal"
    assert journal.exists(), "the recording was streaming to its journal"
    server, api = _serve(tmp_path)
    try:
        status, body = _request(api, "GET", "/api/recordings")
        entry = next(e for e in json.loads(body) if e["id"] == rid)
        status, text = _request(api, "GET", entry["url"])
        assert status == 200
        _check_recovered(entry, text, rows_at_kill)
        assert not journal.exists()
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(20)
    _replays(text, tmp_path)


def test_journal_of_a_live_writer_is_left_alone(tmp_path: Path) -> None:
    """Recovery takes only journals whose writer died: a running one keeps its lock, and
    a row cut short by the crash is dropped."""
    j = RecordingJournal(tmp_path, "live-one", ["t", "x_Hd_angle"])
    try:
        for k in range(10):
            j.append((k * DT, 0.1 * k))
        j.flush()
        assert recover_journals(tmp_path) == []
        assert j.path.exists() and not (tmp_path / "live-one.csv").exists()
    finally:
        j.close()
    assert (tmp_path / "live-one.csv").read_text().count("\n") == 11
    dead = tmp_path / ".dead-one.journal"
    dead.write_text("t,x_Hd_angle\n0.000000,0.1\n0.001000,0.2\n0.0020")
    assert recover_journals(tmp_path) == ["dead-one"]
    assert (tmp_path / "dead-one.csv").read_text() == "t,x_Hd_angle\n0.000000,0.1\n0.001000,0.2\n"
    meta = json.loads((tmp_path / "dead-one.json").read_text())
    assert meta["status"] == ENDED_EARLY and meta["rows"] == 2
