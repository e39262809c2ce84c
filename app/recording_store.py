"""Crash-safe recordings of the human target x_Hd(t) (``hri serve``'s Record button,
``POST /api/record/start``).

- **Streaming.** A running recording is a journal ``.<id>.journal`` in the recordings
  folder, already in the recording's CSV format (header, then ``t`` from the start and
  one value per axis; see :mod:`hri_labs.recording`). The physics thread only queues
  its rows (:meth:`RecordingJournal.append`, a deque append); a flusher thread appends
  them to the journal and fsyncs it every :data:`FLUSH_S`, so a crash of any kind loses
  at most the last ~``FLUSH_S`` of motion.
- **Publishing.** Stop fsyncs the journal and renames it to ``<id>.csv`` (atomic), then
  writes the sidecar ``<id>.json`` (what it holds, :func:`hri_core.atomic.atomic_write_text`).
- **Recovery.** The writer holds an exclusive ``flock`` on its journal; the OS releases it
  when the process dies (SIGKILL included). :func:`recover_journals`, run when a session
  starts, publishes every journal whose lock is free, cut after its last complete line,
  with the status :data:`ENDED_EARLY`.
"""

from __future__ import annotations

import collections
import contextlib
import fcntl
import json
import os
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from hri_core.atomic import atomic_write_text
from hri_labs.recording import PANDA_HEADER, WRIST_HEADER

FLUSH_S = 0.25  # [s] rows reach the disk at least this often (the issue asks <= 0.5 s)
COMPLETE = "complete"
ENDED_EARLY = "recovered (ended early)"
JOURNAL_SUFFIX = ".journal"
HEADERS = {",".join(PANDA_HEADER), ",".join(WRIST_HEADER)}


def journal_path(folder: Path, rid: str) -> Path:
    return folder / f".{rid}{JOURNAL_SUFFIX}"


def _fsync_dir(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _write_meta(folder: Path, rid: str, status: str, rows: int, duration_s: float) -> None:
    meta = {"id": rid, "status": status, "rows": rows, "duration_s": round(duration_s, 6)}
    atomic_write_text(folder / f"{rid}.json", json.dumps(meta) + "\n")


class RecordingJournal:
    """One running recording's journal (see the module docstring). ``header`` is the CSV
    header (``t`` then ``x_Hd_<axis>``); rows are ``(t [s], x_Hd...)`` with the session's
    clock, written with ``t`` relative to the first row."""

    def __init__(self, folder: Path, rid: str, header: Sequence[str]) -> None:
        self.folder = Path(folder)
        self.rid = rid
        self.path = journal_path(self.folder, rid)
        self.final = self.folder / f"{rid}.csv"
        self.folder.mkdir(parents=True, exist_ok=True)
        self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_APPEND, 0o644)
        fcntl.flock(self._fd, fcntl.LOCK_EX)  # held until close (or the process's death)
        os.write(self._fd, (",".join(header) + "\n").encode())
        os.fsync(self._fd)
        _fsync_dir(self.folder)
        self._queue: collections.deque[tuple[float, ...]] = collections.deque()
        self._io = threading.Lock()
        self._t0: float | None = None
        self._t_last = 0.0
        self.rows = 0  # written to the journal so far
        self.error: str | None = None  # the first write error (the disk is full, ...)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"journal-{rid}", daemon=True)
        self._thread.start()

    def append(self, row: tuple[float, ...]) -> None:
        """Queue one row (physics thread: never blocks on the disk)."""
        self._queue.append(row)

    def _run(self) -> None:
        while not self._stop.wait(FLUSH_S):
            self.flush()

    def flush(self) -> int:
        """Append the queued rows to the journal and fsync it; returns how many."""
        with self._io:
            if self._fd < 0:
                return 0
            n = len(self._queue)
            if n == 0:
                return 0
            rows = [self._queue.popleft() for _ in range(n)]
            if self._t0 is None:
                self._t0 = rows[0][0]
            t0 = self._t0
            text = "".join(
                f"{r[0] - t0:.6f}," + ",".join(f"{v:.9g}" for v in r[1:]) + "\n" for r in rows
            )
            try:
                os.write(self._fd, text.encode())
                os.fsync(self._fd)
            except OSError as exc:
                self.error = self.error or f"{exc.strerror or exc}"
                return 0
            self.rows += n
            self._t_last = rows[-1][0] - t0
            return n

    def close(self, status: str = COMPLETE) -> int:
        """Write what is queued, publish the journal as ``<id>.csv`` and its sidecar;
        returns the number of rows. Raises OSError if the journal could not be written."""
        self._stop.set()
        self._thread.join(5.0)
        self.flush()
        with self._io:
            fd, self._fd = self._fd, -1
            if fd < 0:
                return self.rows
            try:
                if self.error is not None:
                    raise OSError(f"recording {self.rid} could not be written: {self.error}")
                os.fsync(fd)
                os.replace(self.path, self.final)
                _fsync_dir(self.folder)
            finally:
                os.close(fd)  # releases the lock
        _write_meta(self.folder, self.rid, status, self.rows, self._t_last)
        return self.rows


def recover_journals(folder: Path) -> list[str]:
    """Publish the journals left by writers that died (their lock is free) as
    ``<id>.csv`` with the status :data:`ENDED_EARLY`; returns their ids. A journal that
    holds no row is removed; one whose header is not a recording's is left alone."""
    folder = Path(folder)
    found: list[str] = []
    if not folder.is_dir():
        return found
    for path in sorted(folder.glob(f".*{JOURNAL_SUFFIX}")):
        rid = path.name[1 : -len(JOURNAL_SUFFIX)]
        try:
            fd = os.open(path, os.O_RDWR)
        except OSError:
            continue  # published or removed meanwhile
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                continue  # its writer is alive
            if not path.exists():
                continue  # published between our open and our lock
            data = path.read_bytes()
            end = data.rfind(b"\n") + 1  # a row cut short by the crash is dropped
            lines = data[:end].decode("utf-8", "replace").splitlines()
            if not lines or lines[0] not in HEADERS:
                continue
            if len(lines) < 2:
                path.unlink()
                continue
            os.ftruncate(fd, end)
            os.fsync(fd)
            try:
                duration = float(lines[-1].split(",", 1)[0])
            except ValueError:
                duration = 0.0
            os.replace(path, folder / f"{rid}.csv")
            _fsync_dir(folder)
            _write_meta(folder, rid, ENDED_EARLY, len(lines) - 1, duration)
            found.append(rid)
        finally:
            os.close(fd)
    return found


def recording_entry(rid: str, path: Path) -> dict[str, Any]:
    """What the listing says about one published recording: id, url, bytes, status,
    rows, duration_s (the last three from the sidecar; ``None`` for files without one)."""
    meta: dict[str, Any] = {}
    with contextlib.suppress(OSError, ValueError):
        loaded = json.loads(path.with_suffix(".json").read_text())
        if isinstance(loaded, dict):
            meta = loaded
    rows, duration = meta.get("rows"), meta.get("duration_s")
    return {
        "id": rid,
        "url": f"/api/recordings/{rid}.csv",
        "bytes": path.stat().st_size,
        "status": str(meta.get("status", COMPLETE)),
        "rows": rows if isinstance(rows, int) else None,
        "duration_s": float(duration) if isinstance(duration, int | float) else None,
    }


def list_recordings(folder: Path, known: Mapping[str, Path], valid_id: Any) -> list[dict]:
    """Every published recording in ``folder`` (ids matching ``valid_id``) plus ``known``
    ones (id -> path), sorted by id."""
    found: dict[str, Path] = {}
    base = Path(folder)
    if base.is_dir():
        for p in base.glob("*.csv"):
            if valid_id.fullmatch(p.stem):
                found[p.stem] = p
    found.update(known)
    out = []
    for rid, p in sorted(found.items()):
        with contextlib.suppress(OSError):
            out.append(recording_entry(rid, p))
    return out


def new_id() -> str:
    import uuid

    return time.strftime("%Y%m%d-%H%M%S-") + uuid.uuid4().hex[:6]
