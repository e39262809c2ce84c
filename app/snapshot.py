"""The ``/api/state`` document, built once and shared by every reader.

Measured before this cache (issue #17): one ``GET /api/state`` took 45-64 ms idle, and
each WebSocket subscriber built its own copy 20 times a second. Nearly all of it was the
running metrics: they copy the 20 s telemetry window of both lanes and compute
``hri_core.metrics.lane_metrics`` on it (~30 ms per lane), on every request, because the
cache key (the tick count) changes every millisecond.

Here the newest record is fetched at most once per ``latest_max_age_s`` (one call to the
physics process, ~1 ms, whatever the number of readers) and the encoded JSON is shared;
the metrics are refreshed at most once per ``metrics_max_age_s``, by a background thread,
so that no reader waits for them (a reader gets the previous value meanwhile). With both
ages 0 every read is exact (tests that tick the session by hand): the record is
fetched each time and the metrics whenever the tick count has changed.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .live_protocol import LiveSessionLike, StateDocument

LATEST_MAX_AGE_S = 0.02  # [s] the newest record is at most this old (WebSocket: <= 60 Hz)
METRICS_MAX_AGE_S = 1.0  # [s] running metrics over the 20 s window, refreshed this often


class StateSnapshots:
    """``get()`` returns the state document as JSON text (see the module docstring).
    ``encode`` turns plain data into JSON text (``app.api.dumps``)."""

    def __init__(
        self,
        session: LiveSessionLike,
        encode: Callable[[Any], str],
        latest_max_age_s: float = LATEST_MAX_AGE_S,
        metrics_max_age_s: float = METRICS_MAX_AGE_S,
    ) -> None:
        self.session = session
        self.encode = encode
        self.latest_max_age_s = latest_max_age_s
        self.metrics_max_age_s = metrics_max_age_s
        self._build = threading.Lock()  # one builder at a time; the others wait (~1 ms)
        self._text = ""
        self._key: tuple[int, int] | None = None  # (tick, generation) of the text
        self._wall = -1e9
        self._metrics: dict[str, Any] | None = None
        self._metrics_key: tuple[int, int] | None = None
        self._metrics_wall = -1e9
        self._refresher: threading.Thread | None = None
        self._wanted = threading.Event()
        self.builds = 0  # documents built so far (benchmarks and tests read it)
        self.metric_builds = 0
        self.errors = 0  # background metric refreshes that failed

    # ------------------------------------------------------------------ public
    def get(self) -> str:
        """The newest state document (JSON text)."""
        now = time.monotonic()
        if self._fresh(now):
            return self._text
        with self._build:
            now = time.monotonic()
            if self._fresh(now):
                return self._text
            latest = self.session.latest()
            key = (int(latest.get("tick", 0)), int(self.session.generation))
            doc: StateDocument = {
                **latest,
                "metrics": self._metrics_for(key, now),
                "message": self.session.message,
            }
            self._text = self.encode(doc)
            self._key, self._wall = key, now
            self.builds += 1
            return self._text

    # ------------------------------------------------------------------ internals
    def _fresh(self, now: float) -> bool:
        return (
            self._key is not None
            and self.latest_max_age_s > 0
            and now - self._wall < self.latest_max_age_s
        )

    def peek(self) -> str | None:
        """The document if it is fresh, else None (never blocks: the WebSocket loop asks
        here first and builds in the thread pool only when needed)."""
        return self._text if self._fresh(time.monotonic()) else None

    def _metrics_for(self, key: tuple[int, int], now: float) -> dict[str, Any]:
        m = self._metrics
        same_gen = self._metrics_key is not None and self._metrics_key[1] == key[1]
        if m is not None and same_gen and (self._metrics_key == key or self.metrics_max_age_s > 0):
            if now - self._metrics_wall >= self.metrics_max_age_s:
                self._wake_refresher()
            return m
        return self._compute_metrics()  # the first, after a rebuild, or exact mode

    def _compute_metrics(self) -> dict[str, Any]:
        key = (int(self.session.tick_count), int(self.session.generation))
        value = self.session.running_metrics()
        self._metrics, self._metrics_key = value, key
        self._metrics_wall = time.monotonic()
        self.metric_builds += 1
        return value

    def _wake_refresher(self) -> None:
        # one long-lived thread: a new thread per refresh made glibc spread the 20 s
        # window copies (~12 MB each) over many malloc arenas; RSS grew by ~170 MB
        if self._refresher is None:
            self._refresher = threading.Thread(
                target=self._refresh_loop, name="state-metrics", daemon=True
            )
            self._refresher.start()
        self._wanted.set()

    def _refresh_loop(self) -> None:
        while True:
            self._wanted.wait()
            self._wanted.clear()
            try:
                self._compute_metrics()
            except Exception:  # the next read retries; never fail a reader for a metric
                self.errors += 1
