"""Crash-safe file output: nothing is ever left half-written under its final name.

Every file the project publishes (``summary.json``, telemetry, study tables, recordings)
is written to a temporary name in the same folder, flushed to disk, and then renamed
over the final name with :func:`os.replace`, which is atomic on POSIX file systems. A
crash mid-write leaves the old file (or none) under the final name, plus a temporary
file whose name starts with ``.`` and ends in :data:`TMP_SUFFIX`; :func:`sweep_temporaries`
removes such leftovers.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

TMP_SUFFIX = ".partial"


def _read_umask() -> int:
    """The process's umask (read once, at import, while nothing else runs)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


# A published file gets the mode open() would give it (0o666 less the umask), not the
# 0o600 of mkstemp's temporary: a study's tables on a shared cluster folder, or the
# recordings a server hands out, must stay readable by the group as any other file is.
FILE_MODE = 0o666 & ~_read_umask()


def _fsync_dir(folder: Path) -> None:
    """Make a rename durable (POSIX: the directory entry must reach the disk too)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without directory fds
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "w", **kwargs: Any) -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path`` for writing; on a clean exit it is flushed,
    fsynced and renamed to ``path``; on an exception it is removed and ``path`` is left
    as it was. ``mode`` is ``"w"`` (text; ``encoding`` defaults to UTF-8) or ``"wb"``."""
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open writes whole files: mode 'w' or 'wb', got {mode!r}")
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{final.name}.", suffix=TMP_SUFFIX, dir=final.parent)
    tmp = Path(tmp_name)
    os.fchmod(fd, FILE_MODE)
    if mode == "w":
        kwargs.setdefault("encoding", "utf-8")
    try:
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, final)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    _fsync_dir(final.parent)


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_open(path, "w") as fh:
        fh.write(text)


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_open(path, "wb") as fh:
        fh.write(data)


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """For writers that want a file name rather than a file object (e.g.
    ``pyarrow.parquet.write_table``, ``matplotlib.savefig``): yields a temporary path
    beside ``path`` and renames it to ``path`` when the block exits cleanly."""
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{final.name}.", suffix=TMP_SUFFIX, dir=final.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, FILE_MODE)  # whatever mode the writer left
        os.replace(tmp, final)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    _fsync_dir(final.parent)


def sweep_temporaries(folder: str | Path) -> list[Path]:
    """Remove temporaries left in ``folder`` by writers that crashed; returns them."""
    out: list[Path] = []
    d = Path(folder)
    if not d.is_dir():
        return out
    for p in d.glob(f".*{TMP_SUFFIX}"):
        with contextlib.suppress(OSError):
            p.unlink()
            out.append(p)
    return out
