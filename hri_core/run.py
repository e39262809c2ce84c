"""Run a scenario headless: the "fixed" and "intent" lanes, stepped together with the
same x_Hd(t), each on its own plant; returns a :class:`~hri_core.telemetry.RunResult`."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from .errors import ConfigError
from .lane import Lane
from .plants.cache import PlantCache
from .scenario import Scenario
from .telemetry import LaneTelemetry, RunResult

Progress = Callable[[float, float, float], None]  # (sim time, duration, wall time) [s]


def build_lanes(
    sc: Scenario, steps: int, names: list[str] | None = None, plants: PlantCache | None = None
) -> dict[str, Lane]:
    """The scenario's lanes (``names``: a subset, in that order), each on its own plant,
    at rest at the start posture. ``plants``: take the plants from a study worker's
    cache instead of building new ones (the lane's reset puts a plant back at rest)."""
    configs = sc.build_lane_configs()
    if names is not None:
        unknown = [n for n in names if n not in configs]
        if unknown:
            raise ConfigError(
                f"no lane {unknown[0]!r} in scenario {sc.name}; it has {', '.join(configs)}",
                key="lanes",
            )
        configs = {n: configs[n] for n in names}
    lanes: dict[str, Lane] = {}
    q0 = np.asarray(sc.spec.plant.q0, float) if sc.spec.plant.q0 is not None else None
    for slot, (name, cfg) in enumerate(configs.items()):
        plant = sc.make_plant() if plants is None else plants.plant(sc, slot)
        lane = Lane(name, cfg, plant, capacity=steps)
        lane.reset(q0)
        lanes[name] = lane
    return lanes


def axis_names(n: int) -> tuple[str, ...]:
    return ("angle",) if n == 1 else ("x", "y", "z")[:n]


def run_scenario(
    sc: Scenario,
    duration: float | None = None,
    progress: Progress | None = None,
    lanes: list[str] | None = None,
    plants: PlantCache | None = None,
) -> RunResult:
    """Step the scenario's lanes (or the named subset ``lanes``) together for
    ``duration: [s]`` (default: the scenario's), all fed the same x_Hd(t). ``plants``:
    build the lanes on cached plants instead of new ones (see :class:`PlantCache`)."""
    T = sc.duration if duration is None else duration
    steps = max(1, round(T / sc.dt))
    built = build_lanes(sc, steps, lanes, plants)
    x0 = tuple(float(v) for v in next(iter(built.values())).x0)
    t = np.arange(steps) * sc.dt
    x_Hd = np.ascontiguousarray(sc.intention(x0).sample(t))
    for lane in built.values():
        lane.last_target[:] = x_Hd[0]
    lane_list = list(built.values())
    for lane in lane_list:  # the first step compiles the kernels (once per install): untimed
        lane.step(t[0], x_Hd[0], 0)
    wall0 = time.perf_counter()
    chunk = max(1, round(0.5 / sc.dt))
    for k0 in range(1, steps, chunk):
        for k in range(k0, min(steps, k0 + chunk)):
            tk = t[k]
            xk = x_Hd[k]
            for lane in lane_list:
                lane.step(tk, xk, k)
        if progress is not None:
            progress(min(steps, k0 + chunk) * sc.dt, T, time.perf_counter() - wall0)
    wall = time.perf_counter() - wall0
    for lane in lane_list:
        lane.finish()
    first = lane_list[0]
    info = first.plant.info
    tel = {
        name: LaneTelemetry(
            name=name,
            layout=lane.layout,
            rows=lane.rows,
            dt=sc.dt,
            imp=lane.imp,
            info=info,
            axis_names=axis_names(info.n_human),
        )
        for name, lane in built.items()
    }
    meta = {
        "plant": info.name,
        "dt_s": sc.dt,
        "duration_s": steps * sc.dt,
        "wall_time_s": wall,
        "real_time_factor": ((steps - 1) * sc.dt) / wall if wall > 0 else None,
        "controller": sc.spec.controller.kind,
        "estimator_alpha": first.config.estimator.alpha,
        "estimator_centers": c if isinstance(c := first.config.estimator.centers, str) else "list",
        "paper_conditions_met": getattr(first.config.controller, "meets_paper_conditions", None),
        "description": sc.spec.description,
    }
    result = RunResult(
        scenario=sc.name,
        lanes=tel,
        targets=sc.targets(x0),
        target_tolerance=sc.spec.metrics.target_tolerance,
        meta=meta,
    )
    if sc.spec.metrics.compare_model_based and sc.spec.controller.kind != "model_based":
        ref = run_scenario(
            sc.with_overrides(["controller.kind=model_based", "metrics.compare_model_based=false"]),
            duration=duration,
            lanes=lanes,  # the reference of the lanes asked for, not of every lane
            plants=plants,
        )
        keys = (
            "impedance_error_rms",
            "rms_force",
            "peak_abs_force",
            "human_work",
            "estimation_rmse",
        )
        result.reference = {
            name: {k: m[k] for k in keys} for name, m in ref.summary()["lanes"].items()
        }
    return result
