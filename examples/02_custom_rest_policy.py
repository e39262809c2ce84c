"""A custom rest policy through the public API, run headless (issue #15).

The lane's kernel leaves the rest position of the target impedance (7) alone under the
``fixed`` policy: x_d, ẋ_d are whatever ``lane.estimator.ref[0:2]`` hold. So a rest
policy written in Python can drive a ``fixed`` lane by setting them before each step.
This one is a *drifting rest point*: x_d follows the measured handle position with time
constant ``tau``, ẋ_d = (x - x_d)/tau, so that a human who holds the handle somewhere is
no longer pulled back toward the start (with G_d = 0 it changes only the damping term
C_d (ẋ - ẋ_d) of (7): the robot feels lighter the longer the human moves one way). It
sees only the measured x, as a rest policy must, never the human's parameters.

    .venv/bin/python examples/02_custom_rest_policy.py

A policy written this way runs at Python speed (about 10x slower than the compiled ones);
docs/design.md, "Adding a rest policy", shows how to add one to the compiled kernel.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from hri_core.errors import ConfigError
from hri_core.metrics import lane_metrics
from hri_core.run import axis_names, build_lanes, run_scenario
from hri_core.scenario import load_scenario
from hri_core.telemetry import LaneTelemetry


@dataclass(frozen=True)
class DriftParams:
    """``tau: [s]`` the time constant with which x_d follows the handle (> 0)."""

    tau: float = 0.5

    def __post_init__(self) -> None:
        if not (np.isfinite(self.tau) and self.tau > 0):
            raise ConfigError(f"must be finite and > 0 [s], got {self.tau!r}", key="drift.tau")


def drift_rest(params: DriftParams, x_d: np.ndarray, x: np.ndarray, dt: float) -> np.ndarray:
    """One step of the drifting rest point: (x_d, ẋ_d) from the last x_d and the measured
    handle position x (exact step of ẋ_d = (x - x_d)/tau with x held over dt)."""
    a = np.exp(-dt / params.tau)
    x_new = x + (x_d - x) * a
    return np.stack([x_new, (x_new - x_d) / dt])


def run_drift(scenario: str, params: DriftParams, duration: float) -> dict[str, Any]:
    """Run a scenario's ``fixed`` lane with the drifting rest point; its metrics."""
    sc = load_scenario(scenario, [f"duration={duration}"])
    steps = round(sc.duration / sc.dt)
    lane = build_lanes(sc, steps, ["fixed"])["fixed"]
    t = np.arange(steps) * sc.dt
    x_Hd = np.ascontiguousarray(sc.intention(tuple(lane.x0)).sample(t))
    lane.last_target[:] = x_Hd[0]
    ref = lane.estimator.ref  # rows x_d, ẋ_d, ẍ_d, x̂_Hd: the policy writes the first two
    for k in range(steps):
        x = lane.plant.kinematics()[0][: lane.layout.nh]  # the handle, as measured now
        ref[0:2] = drift_rest(params, ref[0], x, sc.dt)
        lane.step(t[k], x_Hd[k], k)
    lane.finish()
    info = lane.plant.info
    tel = LaneTelemetry(
        "drift", lane.layout, lane.rows, sc.dt, lane.imp, info, axis_names(info.n_human)
    )
    return lane_metrics(tel, sc.targets(tuple(lane.x0)), sc.spec.metrics.target_tolerance)


def main() -> None:
    scenario, duration = "paper_time_varying", 9.0
    stock = run_scenario(load_scenario(scenario, [f"duration={duration}"]), lanes=["fixed"])
    fixed = stock.summary()["lanes"]["fixed"]
    drift = run_drift(scenario, DriftParams(tau=0.5), duration)
    print(f"{scenario}, {duration:g} s: the fixed lane against the drifting rest point")
    for key in ("peak_abs_force", "human_work", "overshoot", "settling_error", "rms_jerk"):
        a, b = fixed[key], drift[key]  # floats here (the reaches have targets)
        print(f"  {key:16s} fixed {float(a):10.4g}   drift {float(b):10.4g}")


if __name__ == "__main__":
    main()
