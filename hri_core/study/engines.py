"""Engines run a study's tasks and hand each outcome back as it finishes.

- :class:`InlineEngine`: in this process, one run after another (tests, benchmarks).
- :class:`LocalEngine`: a pool of worker processes on this machine (one per core by
  default). Workers start once from a fork server that has already imported the core,
  load the compiled kernels, and keep their plants across runs. A worker that dies
  (killed, or crashed in native code) breaks the pool: the pool is started again and the
  runs that were in flight are done again, up to :data:`MAX_ATTEMPTS` times each.
- ``RayEngine`` (:mod:`hri_core.study.ray_engine`): the same on a Ray cluster. This
  module never imports ray.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
from collections.abc import Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from .engine_api import IN_FLIGHT_PER_WORKER, MAX_ATTEMPTS, Engine, OnResult
from .worker import RunOutcome, RunTask, Worker, error_rows


def default_workers() -> int:
    """One per core this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


class InlineEngine:
    name = "inline"
    workers = 1

    def __init__(self) -> None:
        self.worker = Worker()

    def run(self, tasks: Iterable[RunTask], on_result: OnResult) -> None:
        for task in tasks:
            on_result(self.worker.execute(task))


# -- the process pool ---------------------------------------------------------------------
_WORKER: Worker | None = None


def _init_worker() -> None:
    """In each pool process: Ctrl-C is the coordinator's to handle."""
    global _WORKER
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _WORKER = Worker()


def _execute(task: RunTask) -> RunOutcome:
    assert _WORKER is not None
    return _WORKER.execute(task)


def _context() -> mp.context.BaseContext:
    """fork where there is one: the workers start with this process's compiled kernels
    (it warmed them up and runs no other thread when the pool starts: the pool launches
    every worker before its own management thread). Elsewhere spawn."""
    if "fork" in mp.get_all_start_methods():
        return mp.get_context("fork")
    return mp.get_context("spawn")  # pragma: no cover - not POSIX


class LocalEngine:
    name = "local"

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or default_workers()
        self.restarts = 0  # pool restarts after a worker died

    def _pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(
            max_workers=self.workers, mp_context=_context(), initializer=_init_worker
        )

    def run(self, tasks: Iterable[RunTask], on_result: OnResult) -> None:
        todo: Iterator[RunTask] = iter(tasks)
        first = next(todo, None)
        if first is None:
            return
        Worker().warm_up(first)
        retry: list[RunTask] = [first]
        attempts: dict[int, int] = {}
        limit = self.workers * IN_FLIGHT_PER_WORKER
        pool = self._pool()
        pending: dict[Future[RunOutcome], RunTask] = {}
        try:
            while True:
                while len(pending) < limit:
                    task = retry.pop() if retry else next(todo, None)
                    if task is None:
                        break
                    attempts[task.index] = attempts.get(task.index, 0) + 1
                    pending[pool.submit(_execute, task)] = task
                if not pending:
                    return
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                broken = False
                for fut in done:
                    task = pending.pop(fut)
                    try:
                        outcome = fut.result()
                    except BrokenProcessPool:
                        broken = True
                        retry.append(task)
                        continue
                    on_result(outcome)
                if broken:
                    # every run in flight is lost with the pool; do them again
                    retry.extend(pending.values())
                    pending.clear()
                    pool.shutdown(wait=True, cancel_futures=True)
                    self.restarts += 1
                    again = []
                    for t in retry:
                        if attempts[t.index] >= MAX_ATTEMPTS:
                            msg = f"worker process died {MAX_ATTEMPTS} times running this run"
                            on_result(RunOutcome(t.index, error_rows(t.lanes, msg)))
                        else:
                            again.append(t)
                    retry = sorted(again, key=lambda t: -t.index)
                    pool = self._pool()
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


def make_engine(name: str, workers: int | None = None, address: str | None = None) -> Engine:
    """``"local"`` (default), ``"ray"`` (``address`` joins a cluster) or ``"inline"``."""
    from ..errors import ConfigError

    if workers is not None and workers < 1:
        raise ConfigError(f"needs at least 1 worker, got {workers}", key="--workers")
    if address is not None and name != "ray":
        raise ConfigError("only the ray engine joins a cluster", key="--address")
    if name == "local":
        return LocalEngine(workers)
    if name == "inline":
        return InlineEngine()
    if name == "ray":
        from .ray_engine import RayEngine

        return RayEngine(workers, address)
    raise ConfigError(f"'local' or 'ray', got {name!r}", key="--engine")
