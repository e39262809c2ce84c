"""A study's results: a journal the rows go to as runs finish, and the tables built from
it (``results.parquet``, ``results.csv``).

The journal (``DIR/journal.jsonl``) holds one line per finished run with all its rows,
appended by the coordinating process only and flushed at once (the operating system
keeps it when the process is killed; it is fsynced at most once a second and at the
end, against power loss). A run is in the journal whole or not at all: a line torn by a
kill is dropped and cut off when the study resumes. The tables are rebuilt from the
journal, sorted by run, the lanes in the study's order, so the same runs give the same
table whatever the engine, the number of workers or the order in which runs finished.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import IO, Any

from ..atomic import atomic_path

JOURNAL = "journal.jsonl"
FSYNC_INTERVAL_S = 1.0


class Journal:
    """``finished()`` (run index → rows) of earlier sessions; ``append(index, rows)``."""

    def __init__(self, folder: Path) -> None:
        self.path = folder / JOURNAL
        self._fh: IO[str] | None = None
        self._last_sync = 0.0

    def finished(self) -> dict[int, list[dict[str, Any]]]:
        """The runs already in the journal. A torn last line (a kill mid-write) is cut off
        the file so that appends start on a fresh line."""
        runs: dict[int, list[dict[str, Any]]] = {}
        if not self.path.exists():
            return runs
        good = 0
        with self.path.open("rb") as fh:
            for raw in fh:
                if not raw.endswith(b"\n"):
                    break
                try:
                    rec = json.loads(raw)
                except ValueError:
                    break
                runs[int(rec["run"])] = rec["rows"]
                good += len(raw)
        if good < self.path.stat().st_size:
            with self.path.open("rb+") as fh:
                fh.truncate(good)
        return runs

    def append(self, index: int, rows: list[dict[str, Any]]) -> None:
        if self._fh is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = self.path.open("a", encoding="utf-8")
        line = json.dumps({"run": index, "rows": rows}, separators=(",", ":"))
        self._fh.write(line + "\n")
        self._fh.flush()
        now = time.monotonic()
        if now - self._last_sync >= FSYNC_INTERVAL_S:
            os.fsync(self._fh.fileno())
            self._last_sync = now

    def close(self) -> None:
        if self._fh is not None:
            self._fh.flush()
            os.fsync(self._fh.fileno())
            self._fh.close()
            self._fh = None


def _column_type(values: list[Any]) -> Any:
    """One Arrow type per column, from its values (not from the order rows came in)."""
    import pyarrow as pa

    seen = [v for v in values if v is not None]
    if not seen:
        return pa.null()
    if all(isinstance(v, bool) for v in seen):
        return pa.bool_()
    if all(isinstance(v, int) and not isinstance(v, bool) for v in seen):
        return pa.int64()
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in seen):
        return pa.float64()
    return pa.string()


def build_table(rows: list[dict[str, Any]]) -> Any:
    """A ``pyarrow.Table`` of ``rows`` (already in their final order); columns in order
    of first appearance, missing values null."""
    import pyarrow as pa

    names: dict[str, None] = {}
    for r in rows:
        for k in r:
            names.setdefault(k, None)
    arrays = []
    for name in names:
        col = [r.get(name) for r in rows]
        typ = _column_type(col)
        if typ == pa.string():
            col = [None if v is None else v if isinstance(v, str) else json.dumps(v) for v in col]
        elif typ == pa.float64():
            col = [None if v is None else float(v) for v in col]
        arrays.append(pa.array(col, type=typ))
    return pa.Table.from_arrays(arrays, names=list(names))


def write_tables(table: Any, folder: Path) -> tuple[Path, Path]:
    """``results.parquet`` and ``results.csv`` in ``folder``, each replaced atomically."""
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq

    pq_path, csv_path = folder / "results.parquet", folder / "results.csv"
    with atomic_path(pq_path) as tmp:
        pq.write_table(table, tmp)
    with atomic_path(csv_path) as tmp:
        pcsv.write_csv(table, tmp)
    return pq_path, csv_path


def read_table(folder: str | Path) -> Any:
    """The consolidated ``results.parquet`` of a study folder."""
    import pyarrow.parquet as pq

    return pq.read_table(Path(folder) / "results.parquet")
