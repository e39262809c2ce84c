"""The 1 kHz physics thread: steps the live session paced to wall time.

Pacing: an absolute schedule t_k = t_0 + k·dt. A tick that starts more than
``LATE_S`` after its slot counts as late; when the loop falls more than ``RESYNC_S``
behind (a stalled process), it drops the backlog instead of running a burst of catch-up
steps, and counts the event. The real-time factor is simulated over wall time in the last
second.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .live_protocol import PacingStats
    from .session import LiveSession

LATE_S = 0.005  # [s]
RESYNC_S = 0.05  # [s]


@dataclass
class RealtimeStats:
    ticks: int = 0
    late_ticks: int = 0  # started > LATE_S after their slot
    resyncs: int = 0  # times the backlog was dropped
    max_lateness_s: float = 0.0
    real_time_factor: float = 1.0  # over the last second
    tick_time_us_median: float = 0.0  # compute time of one tick (both lanes)
    behind: bool = False  # lagging more than LATE_S right now
    _tick_us: deque[float] = field(default_factory=lambda: deque(maxlen=1000))

    def as_dict(self) -> PacingStats:
        return {
            "ticks": self.ticks,
            "late_ticks": self.late_ticks,
            "late_fraction": self.late_ticks / self.ticks if self.ticks else 0.0,
            "resyncs": self.resyncs,
            "max_lateness_ms": 1e3 * self.max_lateness_s,
            "real_time_factor": self.real_time_factor,
            "tick_time_us_median": self.tick_time_us_median,
            "behind": self.behind,
        }


class PhysicsThread(threading.Thread):
    """Calls ``session.tick()`` every ``session.dt`` seconds of wall time, then
    ``after_tick(stats)`` if given (the physics process publishes its state there)."""

    def __init__(
        self, session: LiveSession, after_tick: Callable[[RealtimeStats], None] | None = None
    ) -> None:
        super().__init__(name="physics-1kHz", daemon=True)
        self.session = session
        self.after_tick = after_tick
        self.stats = RealtimeStats()
        self._stop_event = threading.Event()
        self.priority = "not started"

    def stop(self, timeout: float = 2.0) -> None:
        self._stop_event.set()
        self.join(timeout)

    def reset_stats(self) -> None:
        self.stats = RealtimeStats()

    def _raise_priority(self) -> str:
        """Ask the OS to prefer this thread: real-time round-robin if allowed (root), else
        a better nice value, else nothing. Returns what was applied."""
        try:
            os.sched_setscheduler(0, os.SCHED_RR, os.sched_param(10))  # 0: this thread
            return "SCHED_RR 10"
        except (AttributeError, PermissionError, OSError):
            pass
        try:
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), -5)
            return "nice -5"
        except (AttributeError, PermissionError, OSError):
            return "default"

    def run(self) -> None:
        self.priority = self._raise_priority()
        # hand the GIL over every 0.2 ms (default 5 ms), so the physics thread rarely waits
        # long for another Python thread of this process. Measured with a headless
        # browser on the same 2 cores (bench_live.py, 300 s): late ticks 1.70 % at 1 ms,
        # 1.54 % at 0.2 ms; 14.5 % before the priority and interval changes.
        sys.setswitchinterval(0.0002)
        s = self.session
        pc = time.perf_counter
        t0 = pc()
        k = 0
        window: deque[tuple[float, int]] = deque()
        while not self._stop_event.is_set():
            dt = s.dt
            slot = t0 + k * dt
            now = pc()
            if now < slot:
                time.sleep(slot - now)
                now = pc()
            lateness = now - slot
            st = self.stats
            if lateness > RESYNC_S:
                st.resyncs += 1
                t0 = now
                k = 0
                slot = now
                lateness = 0.0
            st.behind = lateness > LATE_S
            if st.behind:
                st.late_ticks += 1
            if lateness > st.max_lateness_s:
                st.max_lateness_s = lateness
            a = pc()
            s.tick()
            b = pc()
            st._tick_us.append(1e6 * (b - a))
            st.ticks += 1
            k += 1
            window.append((b, 0 if s.paused else 1))
            while window and window[0][0] < b - 1.0:
                window.popleft()
            if st.ticks % 100 == 0:
                span = window[-1][0] - window[0][0] if len(window) > 1 else 0.0
                stepped = sum(w for _, w in window)
                st.real_time_factor = (stepped * dt / span) if span > 0 else 0.0
                us = sorted(st._tick_us)
                st.tick_time_us_median = us[len(us) // 2] if us else 0.0
            if self.after_tick is not None:
                self.after_tick(st)
