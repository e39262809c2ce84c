"""What every study engine shares: the :class:`Engine` interface, the result callback and
the retry and queueing bounds. Its own module so that :mod:`hri_core.study.engines` (which
picks an engine) and :mod:`hri_core.study.ray_engine` both read it without importing each
other (an import cycle; docs/design.md, "Layers")."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Protocol

from .worker import RunOutcome, RunTask

OnResult = Callable[[RunOutcome], None]
MAX_ATTEMPTS = 3  # a run in flight when its worker died is tried this often in all
IN_FLIGHT_PER_WORKER = 2  # queued per worker, so a worker never waits for the next run


class Engine(Protocol):
    name: str
    workers: int

    def run(self, tasks: Iterable[RunTask], on_result: OnResult) -> None:
        """Run every task; call ``on_result`` in this process as each one finishes."""
