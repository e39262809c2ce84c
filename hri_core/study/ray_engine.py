"""The Ray engine: the study's runs on Ray actors, one per CPU of the cluster by default.

Each actor is a long-lived worker process holding a :class:`~hri_core.study.worker.Worker`
(its plants are built once and reused). Without ``address`` Ray starts on this machine,
every server bound to the loopback interface (:func:`import_ray`), without its dashboard
and with usage statistics off (no network at run time); with ``address``
(``"ray://head:10001"``, ``"head:6379"`` or ``"auto"``) the study joins that cluster,
and this process's ``hri_core`` is shipped with the job (``runtime_env.py_modules``) so
that every node runs the same code. The nodes
need the package's dependencies (``pip install hri-intent[ray]``); a scenario that reads
a file (a recorded intention) needs that file at the same path on every node.

An actor that dies is restarted by Ray and the calls it had queued are retried
(``max_task_retries``); a run that still fails gets error rows. Ray is an optional extra:
``pip install .[ray]``.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator
from typing import Any

from ..errors import ConfigError
from .engine_api import IN_FLIGHT_PER_WORKER, MAX_ATTEMPTS, OnResult
from .worker import RunOutcome, RunTask, Worker, error_rows

OBJECT_STORE_BYTES = 256 * 1024 * 1024  # a local Ray's shared-memory store: rows are small


def import_ray(local: bool = True) -> Any:
    """``ray``, imported with usage statistics off; ``local``: a Ray started by this
    process takes the loopback address as its node address, so that every one of its
    servers binds 127.0.0.1 only (Ray's own single-machine mode, which it uses on macOS
    and Windows; on Linux it would bind every interface). Set before Ray is imported."""
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    if local:
        os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    try:
        import ray
    except ImportError:
        raise ConfigError(
            "the ray engine needs Ray: pip install 'hri-intent[ray]' (or pip install ray)",
            key="--engine",
        ) from None
    return ray


class _ActorBody:
    """The actor's class (made remote in :meth:`RayEngine.run`)."""

    def __init__(self) -> None:
        self.worker = Worker()

    def execute(self, task: RunTask) -> RunOutcome:
        return self.worker.execute(task)

    def pid(self) -> int:
        return os.getpid()


class RayEngine:
    name = "ray"

    def __init__(self, workers: int | None = None, address: str | None = None) -> None:
        self.requested = workers
        self.address = address
        self.workers = workers or 0  # known once connected
        self.pids: list[int] = []  # the actors' process ids (tests kill one)

    def connect(self, ray: Any) -> bool:
        """Join the cluster at ``address``, or start Ray on this machine (unless this
        process is connected already); True when this call started it."""
        if ray.is_initialized():
            return False
        quiet = {"log_to_driver": False, "configure_logging": True, "logging_level": "warning"}
        if self.address is not None:
            import hri_core

            ray.init(
                address=self.address,
                runtime_env={"py_modules": [hri_core], "excludes": ["__pycache__"]},
                **quiet,
            )
        else:
            ray.init(
                num_cpus=self.requested or os.cpu_count() or 1,
                include_dashboard=False,
                object_store_memory=OBJECT_STORE_BYTES,
                **quiet,
            )
        return True

    def run(self, tasks: Iterable[RunTask], on_result: OnResult) -> None:
        ray = import_ray(local=self.address is None)
        started = self.connect(ray)
        try:
            cpus = int(ray.cluster_resources().get("CPU", 1))
            self.workers = self.requested or max(1, cpus)
            Actor = ray.remote(num_cpus=1, max_restarts=-1, max_task_retries=MAX_ATTEMPTS - 1)(
                _ActorBody
            )
            actors = [Actor.remote() for _ in range(self.workers)]
            self.pids = ray.get([a.pid.remote() for a in actors])
            self._drive(ray, actors, iter(tasks), on_result)
        finally:
            if started:
                ray.shutdown()

    def _drive(
        self, ray: Any, actors: list[Any], todo: Iterator[RunTask], on_result: OnResult
    ) -> None:
        pending: dict[Any, tuple[int, RunTask]] = {}  # object ref → (actor, task)
        load = [0] * len(actors)

        def feed(a: int) -> None:
            while load[a] < IN_FLIGHT_PER_WORKER:
                task = next(todo, None)
                if task is None:
                    return
                pending[actors[a].execute.remote(task)] = (a, task)
                load[a] += 1

        for a in range(len(actors)):
            feed(a)
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                a, task = pending.pop(ref)
                load[a] -= 1
                try:
                    outcome = ray.get(ref)
                except ray.exceptions.RayError as exc:
                    msg = " ".join(str(exc).split())[:300]
                    outcome = RunOutcome(task.index, error_rows(task.lanes, f"ray: {msg}"))
                on_result(outcome)
                feed(a)
