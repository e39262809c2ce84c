"""``hri serve``: the browser demo.

Two processes by default (``physics="process"``): a child runs the live session and its
1 kHz physics thread (:mod:`app.session_process`), so no Python thread of the GUI can
hold it up; this process runs the scene/plot updater (60 Hz scene, 20 Hz plots), viser's
own server, and uvicorn serving the FastAPI app (landing page, REST API, WebSocket).
``physics="thread"`` keeps everything in one process (for debugging; physics then shares
the GIL with the GUI). Binds 127.0.0.1 unless told otherwise.
"""

from __future__ import annotations

import contextlib
import io
import ipaddress
import os
import secrets
import signal
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from hri_core.errors import HriError

from .live_protocol import LiveSessionLike, StatsSnapshot

SCENE_HZ = 60.0
PANEL_HZ = 20.0
MAX_CONNECTIONS = 256  # open API connections + tasks (uvicorn's limit_concurrency)


def _is_loopback(host: str) -> bool:
    if host in ("localhost",):
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_port_free(host: str, port: int, what: str) -> None:
    """Fail with a clear message if ``host:port`` cannot be bound (viser would silently
    move to the next port)."""
    if not 0 < port < 65536:
        raise HriError(f"{what} port must be in 1..65535, got {port}")
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        # as uvicorn and viser bind: a port in TIME_WAIT after a restart is free
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError as exc:
            raise HriError(
                f"{what} port {port} on {host} is not available ({exc.strerror}); "
                f"pass another one, e.g. --{'port' if what == '3D view' else 'api-port'} "
                f"{port + 10}"
            ) from None


def _free_port() -> int:
    """A free TCP port on 127.0.0.1 (for viser behind the token gate)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _prefer_this_process() -> str:
    """Ask the OS to prefer this process over others (threads created afterwards inherit
    it). The physics thread waits for Python's GIL held by our other threads; if the OS
    preempts such a holder for another process (a software-rendered browser on the same
    two cores), physics stalls behind it. Needs the privilege (root); otherwise nothing."""
    try:
        os.setpriority(os.PRIO_PROCESS, 0, -10)
        return "nice -10"
    except (AttributeError, PermissionError, OSError):
        return "default"


class _Updater(threading.Thread):
    """Drives the 3D scene (~60 Hz) and the panels (~20 Hz), decoupled from physics."""

    def __init__(self, view: Any) -> None:
        super().__init__(name="scene-updater", daemon=True)
        self.view = view
        self._stop_event = threading.Event()
        self.errors = 0
        self.scene_updates = 0  # done so far (benchmarks read the rates)
        self.panel_updates = 0

    def stop(self) -> None:
        self._stop_event.set()
        self.join(2.0)

    def _watched(self) -> bool:
        """Someone has the 3D view open. With nobody, drawing the arms 60 times a second
        (~3 ms each, holding the GIL) only slowed the API down (issue #17); a browser that
        connects gets the scene as last drawn and live updates from the next frame."""
        get_clients = getattr(getattr(self.view, "server", None), "get_clients", None)
        return get_clients is None or bool(get_clients())

    def run(self) -> None:
        next_scene = next_panel = time.perf_counter()
        while not self._stop_event.is_set():
            now = time.perf_counter()
            try:
                if now >= next_scene:
                    if self._watched():
                        self.view.update_scene()
                        self.scene_updates += 1
                    next_scene = max(next_scene + 1.0 / SCENE_HZ, now)
                if now >= next_panel:
                    self.view.update_panels()
                    self.panel_updates += 1
                    next_panel = max(next_panel + 1.0 / PANEL_HZ, now)
            except Exception as exc:  # a GUI glitch must not stop the demo; count it
                self.errors += 1
                if self.errors <= 3:
                    print(f"scene update failed: {exc!r}")
            time.sleep(max(0.0, min(next_scene, next_panel) - time.perf_counter()))


class _NoUpdater:
    """Classroom mode: each seat has its own updater."""

    def stop(self) -> None:
        pass


@dataclass
class Demo:
    session: LiveSessionLike
    physics: Any
    viser_server: Any
    view: Any
    updater: _Updater
    uvicorn_server: Any
    api_thread: threading.Thread
    urls: dict[str, str]
    token: str | None
    stats: Callable[[], StatsSnapshot]  # the physics pacing statistics
    gate: Any = None  # the 3D view's token gate (app.view_gate.ViewGate), with a token
    classroom: Any = None  # app.classroom.Classroom in classroom mode

    def stop(self) -> None:
        if self.gate is not None:
            self.gate.stop()
        if self.classroom is not None:
            self.classroom.stop()
        self.updater.stop()
        self.uvicorn_server.should_exit = True
        self.api_thread.join(5.0)
        self.viser_server.stop()
        self.physics.stop()


def start_demo(
    host: str = "127.0.0.1",
    port: int = 8080,
    api_port: int = 8000,
    robot: str = "panda",
    token: str | None = None,
    physics_mode: str = "process",
    classroom: int = 0,
) -> Demo:
    """Start everything and return once both servers answer. ``classroom`` > 0: each
    browser gets its own pair of arms, up to that many (app.classroom); the shared
    session then serves the REST API only."""
    if physics_mode not in ("process", "thread"):
        raise HriError(f"physics_mode: 'process' or 'thread', got {physics_mode!r}")
    if not _is_loopback(host) and token is None:
        token = secrets.token_urlsafe(18)
    _prefer_this_process()  # before the child starts: it inherits the priority
    check_port_free(host, port, "3D view")
    check_port_free(host, api_port, "API")
    physics = _start_physics(robot, physics_mode)  # the child loads meanwhile
    stats = physics.stats

    import uvicorn
    import viser

    from .api import create_api
    from .scene import DemoView

    # with a token, viser listens on loopback only, behind the token gate (app.view_gate)
    view_host, view_port = (host, port) if token is None else ("127.0.0.1", _free_port())
    with contextlib.redirect_stdout(io.StringIO()):  # viser's banner: we print our URLs
        vs = viser.ViserServer(host=view_host, port=view_port, label="hri-intent", verbose=False)
    if vs.get_port() != view_port:  # viser moves to the next free port silently
        got = vs.get_port()
        vs.stop()
        physics.stop()
        raise HriError(f"3D view port {view_port} was taken (viser chose {got}); pass --port")
    gate = None
    session = physics.session
    try:
        if token is not None:
            from .view_gate import ViewGate

            gate = ViewGate(host, port, view_port, token)
            gate.start()
        session.wait_ready()
    except (HriError, OSError) as exc:
        vs.stop()
        physics.stop()
        raise HriError(str(exc)) from None
    room = None
    if classroom:
        from .classroom import Classroom

        room = Classroom(vs, classroom, robot, make_updater=_Updater)
        view: Any = None
        updater: Any = _NoUpdater()
    else:
        view = DemoView(vs, session, stats)
        updater = _Updater(view)
        updater.start()
    shown_host = "127.0.0.1" if host in ("0.0.0.0", "::") else host
    urls = {
        "3d": f"http://{shown_host}:{port}/",
        "home": f"http://{shown_host}:{api_port}/",
        "docs": f"http://{shown_host}:{api_port}/docs",
    }
    app = create_api(
        session,
        stats=stats,
        viser_url=urls["3d"],
        token=token,
        classroom=room.status if room is not None else None,
    )
    config = uvicorn.Config(
        app,
        host=host,
        port=api_port,
        log_level="warning",
        access_log=False,
        lifespan="off",
        # a backstop on open connections (idle keep-alives included): beyond it uvicorn
        # answers 503; app.guard bounds the requests and subscribers below that
        limit_concurrency=MAX_CONNECTIONS,
    )
    userver = uvicorn.Server(config)
    api_thread = threading.Thread(target=userver.run, name="uvicorn", daemon=True)
    api_thread.start()
    deadline = time.monotonic() + 10.0
    while not userver.started:
        if not api_thread.is_alive() or time.monotonic() > deadline:
            vs.stop()
            physics.stop()
            raise HriError(f"the API server did not start on {host}:{api_port}")
        time.sleep(0.01)
    return Demo(
        session, physics, vs, view, updater, userver, api_thread, urls, token, stats, gate, room
    )


class _InProcess:
    """``physics_mode="thread"``: the session and its physics thread in this process,
    behind the same ``session``/``stop()`` interface as the child process."""

    def __init__(self, robot: str) -> None:
        from .realtime import PhysicsThread
        from .session import LiveSession

        self.session = LiveSession(robot)
        self.session.tick()  # loads (first install: compiles) the kernels
        self.session.reset()
        self.thread = PhysicsThread(self.session)
        self.thread.start()

    def stop(self) -> None:
        self.thread.stop()
        self.session.close()

    def reset_stats(self) -> None:
        self.thread.reset_stats()

    def stats(self) -> StatsSnapshot:
        return {**self.thread.stats.as_dict(), "process": "same"}

    def pids(self) -> list[int]:
        return [os.getpid()]


class _ChildProcess:
    def __init__(self, robot: str) -> None:
        from .session_process import SessionProcess

        self.session = SessionProcess(robot)

    def stop(self) -> None:
        self.session.stop()

    def reset_stats(self) -> None:
        self.session.reset_stats()

    def stats(self) -> StatsSnapshot:
        return self.session.stats()

    def pids(self) -> list[int]:
        return [os.getpid(), *([self.session.pid] if self.session.pid else [])]


def _start_physics(robot: str, mode: str) -> _InProcess | _ChildProcess:
    """The running session (``.session``) with ``stop``, ``reset_stats``, ``stats``."""
    return _InProcess(robot) if mode == "thread" else _ChildProcess(robot)


def serve(
    host: str,
    port: int,
    api_port: int,
    robot: str,
    token: str | None,
    physics_mode: str = "process",
    classroom: int = 0,
) -> int:
    t0 = time.perf_counter()
    demo = start_demo(host, port, api_port, robot, token, physics_mode, classroom)
    ready = time.perf_counter() - t0
    print(f"hri-intent demo ready in {ready:.1f} s")
    view = demo.urls["3d"] + (f"?token={demo.token}" if demo.token else "")
    print(f"  3D view (drag the handle): {view}")
    print(f"  landing page, labs:        {demo.urls['home']}")
    print(f"  REST API docs:             {demo.urls['docs']}")
    if classroom:
        print(
            f"  classroom mode: each browser gets its own pair of arms ({classroom} seats; "
            "GET /api/classroom lists them); the REST API drives a shared session"
        )
    if demo.token is not None:
        print(
            "  the 3D view, the landing page's data and every API endpoint but /api/health "
            "need this run's token (printed only here): open the 3D view link above, enter "
            "it on the landing page, or for the API send the header "
            "'Authorization: Bearer <token>' or add '?token=<token>'."
        )
        print(f"  token: {demo.token}")
    print("Ctrl-C stops.")

    def _terminate(_signum: int, _frame: Any) -> None:
        raise KeyboardInterrupt  # SIGTERM (a service manager, a test) stops cleanly too

    signal.signal(signal.SIGTERM, _terminate)
    try:
        while demo.api_thread.is_alive():
            time.sleep(0.5)
    except KeyboardInterrupt:
        pass
    finally:
        demo.stop()
    return 0
