"""Classroom mode (``hri serve --classroom N``): every browser gets its own pair of arms.

Each connecting viser client takes a free *seat*: its own live session in its own physics
process (:class:`app.session_process.SessionProcess`) and its own 3D scene and panels,
drawn with viser's per-client API (``client.scene``, ``client.gui``) by the same
:class:`app.scene.DemoView` as the shared demo. A disconnect frees the seat (its physics
process stops). With all ``N`` seats taken, the next client is told so and sees nothing
else. The REST API keeps driving the shared session; ``GET /api/classroom`` lists the
seats with their pacing statistics.

How many seats one machine holds in real time: ``benchmarks/bench_classroom.py``.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

from hri_core.errors import HriError

if TYPE_CHECKING:
    import viser

    from .session_process import SessionProcess


class ClientTarget:
    """The part of ``viser.ViserServer`` that :class:`DemoView` uses, for one client."""

    def __init__(self, client: Any) -> None:
        self.client = client
        self.scene = client.scene
        self.gui = client.gui
        self.connected = True
        self._on_disconnect: list[Callable[[Any], None]] = []

    @contextmanager
    def atomic(self) -> Iterator[None]:
        with self.client.atomic():
            yield

    def get_clients(self) -> dict[int, Any]:
        return {self.client.client_id: self.client} if self.connected else {}

    @property
    def initial_camera(self) -> Any:
        return self.client.camera  # .position / .look_at, as InitialCameraConfig has

    def on_client_disconnect(self, cb: Callable[[Any], None]) -> None:
        self._on_disconnect.append(cb)

    def send_file_download(self, name: str, data: bytes, save_immediately: bool = True) -> None:
        self.client.send_file_download(name, data, save_immediately=save_immediately)

    def disconnected(self) -> None:
        self.connected = False
        for cb in self._on_disconnect:
            cb(self.client)


@dataclass
class Seat:
    client_id: int
    session: SessionProcess | None
    target: ClientTarget
    view: Any = None  # DemoView, once built
    updater: Any = None  # server._Updater
    error: str | None = None


class Classroom:
    """Seats for up to ``seats`` clients of ``server`` (see module docstring)."""

    def __init__(
        self,
        server: Any,
        seats: int,
        robot: str = "panda",
        make_updater: Callable[[Any], Any] | None = None,
    ) -> None:
        if not 1 <= seats <= 64:
            raise HriError(f"--classroom needs 1..64 seats, got {seats}")
        self.server = server
        self.max_seats = seats
        self.robot = robot
        self._make_updater = make_updater
        self._lock = threading.Lock()
        self.seats: dict[int, Seat] = {}
        self.turned_away = 0
        server.on_client_connect(self._joined)
        server.on_client_disconnect(self._left)

    # ------------------------------------------------------------------ clients
    def _joined(self, client: Any) -> None:
        from .session_process import SessionProcess

        with self._lock:
            if len(self.seats) >= self.max_seats:
                self.turned_away += 1
                client.gui.add_markdown(
                    f"**The classroom is full** ({self.max_seats} seats, all taken). "
                    "Ask your instructor, or try again when someone leaves."
                )
                return
            seat = Seat(client.client_id, None, ClientTarget(client))
            self.seats[client.client_id] = seat
        note = client.gui.add_markdown("Starting your own pair of arms…")
        try:
            seat.session = SessionProcess(self.robot)
            seat.session.wait_ready()
            if not seat.target.connected:  # left while we were starting
                seat.session.stop()
                return
            from .scene import DemoView

            note.remove()
            # a ClientTarget is the part of a ViserServer that DemoView uses (duck-typed)
            target = cast("viser.ViserServer", seat.target)
            seat.view = DemoView(target, seat.session, seat.session.stats)
            if self._make_updater is not None:
                seat.updater = self._make_updater(seat.view)
                seat.updater.start()
        except Exception as exc:  # the seat fails, the classroom goes on
            seat.error = f"{type(exc).__name__}: {exc}"
            note.content = f"**Could not start your arms:** {seat.error}"

    def _left(self, client: Any) -> None:
        with self._lock:
            seat = self.seats.pop(client.client_id, None)
        if seat is None:
            return
        if seat.updater is not None:
            seat.updater.stop()
        seat.target.disconnected()
        if seat.session is not None:
            seat.session.stop()

    def stop(self) -> None:
        with self._lock:
            seats = list(self.seats.values())
            self.seats.clear()
        for seat in seats:
            if seat.updater is not None:
                seat.updater.stop()
            if seat.session is not None:
                seat.session.stop()

    # ------------------------------------------------------------------ status
    def status(self) -> dict[str, Any]:
        """Seats taken and each seat's robot, time, handle and pacing statistics."""
        with self._lock:
            seats = list(self.seats.values())
        out = []
        for seat in seats:
            rec: dict[str, Any] = {"client_id": seat.client_id, "error": seat.error}
            s = seat.session
            if s is not None and seat.view is not None:
                try:
                    lat = s.latest()
                    rec |= {
                        "robot": lat["robot"],
                        "t": lat["t"],
                        "handle": lat["handle"],
                        "handle_source": lat["handle_source"],
                        "realtime": s.stats(),
                    }
                except HriError as exc:
                    rec["error"] = str(exc)
            else:
                rec["starting"] = seat.error is None
            out.append(rec)
        return {
            "seats": self.max_seats,
            "taken": len(seats),
            "turned_away": self.turned_away,
            "clients": out,
        }
