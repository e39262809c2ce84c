"""The light half of the live session: what a reader in another process needs.

:class:`TelemetryReader` (windows of the lanes' ring buffers), :class:`Recording`,
:class:`LaneSlot` and :class:`HandleBusy`. Imports nothing heavy at module level, so
that ``hri serve`` can start its physics process before it loads numba and MuJoCo itself.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from hri_core.errors import ConfigError

if TYPE_CHECKING:
    from hri_core.telemetry import LaneTelemetry

WINDOW_S = 20.0  # [s] telemetry kept per lane (ring buffer)


class HandleBusy(ConfigError):
    """Another client holds the handle."""


@dataclass(frozen=True)
class LaneSlot:
    """What one arm of the demo runs: a lane of the robot's base scenario."""

    name: str  # the lane's name in the scenario's [lanes]
    rest: str  # its rest policy (hri_core.rest_policy.REST_POLICIES)
    description: str

    def as_dict(self) -> dict[str, str]:
        return {"name": self.name, "rest": self.rest, "description": self.description}


@dataclass
class Recording:
    id: str
    path: Path
    started_wall: float  # [s] wall clock (time.time) at the start
    samples: int = 0  # rows written to ``path`` (set when the recording stops)
    status: str = "running"  # then app.recording_store.COMPLETE or ENDED_EARLY
    journal: Any = field(default=None, repr=False, compare=False)  # RecordingJournal


class TelemetryReader:
    """The read side of a live session: windows of the lanes' ring buffers.

    Shared by :class:`LiveSession` (same process, under its lock) and
    :class:`app.session_process.SessionProcess` (ring buffers in shared memory, written
    by another process). A reader stops at ``tick_count`` and leaves ``read_margin``
    of the oldest rows alone: those are the ones a writer in another process may be
    overwriting while we copy."""

    lock: Any
    lanes: dict[str, Any]  # each with .layout, .rows (capacity, width), .imp
    capacity: int
    dt: float  # [s]
    info: Any  # hri_core.plants.base.PlantInfo
    read_margin: int = 0

    tick_count: int  # ticks since the last reset (rows written: the newest is tick_count-1)

    def _window_index(self, seconds: float, ticks: int) -> np.ndarray:
        """Ring-buffer rows of the last ``seconds`` up to tick ``ticks``, oldest first."""
        n = min(ticks, self.capacity - self.read_margin, round(seconds / self.dt))
        end = ticks % self.capacity
        return np.arange(end - n, end) % self.capacity if n > 0 else np.zeros(0, int)

    def _lane_telemetry(self, name: str, lane: Any, rows: np.ndarray) -> LaneTelemetry:
        from hri_core.run import axis_names
        from hri_core.telemetry import LaneTelemetry

        return LaneTelemetry(
            name=name,
            layout=lane.layout,
            rows=rows,
            dt=self.dt,
            imp=np.array(lane.imp),
            info=self.info,
            axis_names=axis_names(self.info.n_human),
        )

    def telemetry(self, seconds: float = WINDOW_S) -> dict[str, LaneTelemetry]:
        """The last ``seconds`` of both lanes, oldest first (copies)."""
        with self.lock:
            idx = self._window_index(seconds, self.tick_count)
            return {
                name: self._lane_telemetry(name, lane, lane.rows[idx])
                for name, lane in self.lanes.items()
            }

    def _window_copy(self, rows: np.ndarray, seconds: float, ticks: int) -> np.ndarray:
        """A copy of the rows of the last ``seconds`` up to tick ``ticks``, oldest first:
        the same rows as ``rows[_window_index(...)]``, copied as at most two contiguous
        blocks (a gather of 20 000 rows took tens of ms)."""
        n = min(ticks, self.capacity - self.read_margin, round(seconds / self.dt))
        if n <= 0:
            return rows[:0].copy()
        end = ticks % self.capacity
        start = end - n
        if start >= 0:
            return rows[start:end].copy()
        return np.concatenate([rows[start % self.capacity :], rows[:end]])

    def running_metrics(self, seconds: float = WINDOW_S) -> dict[str, dict[str, Any]]:
        """Peak/RMS force, human work and RMSEs over the last ``seconds``. Copies the
        window while holding the lock, computes outside it."""
        with self.lock:
            ticks = self.tick_count
            tel = {
                name: self._lane_telemetry(name, lane, self._window_copy(lane.rows, seconds, ticks))
                for name, lane in self.lanes.items()
            }
        from hri_core.metrics import lane_metrics

        out: dict[str, dict[str, Any]] = {}
        for name, t in tel.items():
            if t.rows.shape[0] < 2:
                out[name] = {}
                continue
            m = lane_metrics(t, [], 0.01)
            out[name] = {k: m[k] for k in _RUNNING_METRICS}
        return out


_RUNNING_METRICS = ("peak_abs_force", "rms_force", "human_work", "estimation_rmse", "tracking_rmse")
