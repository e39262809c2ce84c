"""``hri bench``: what one lane step costs and how fast a two-lane run goes.

Timing belongs here, not in the tests (machines are shared and noisy): the figures are
medians over many calls measured in one run, printed and returned as JSON.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np

from .controllers import adaptive_torque, model_based_torque
from .impedance import impedance_reference
from .lane import Lane, lane_kernel
from .limb import limb_force, sensor_step
from .rbfnn import estimator_step
from .run import build_lanes, run_scenario
from .safety import safety_step
from .scenario import Scenario, load_scenario


def _median_us(samples: list[int]) -> float:
    return statistics.median(samples) / 1000.0


def _component_times(lane: Lane, n: int) -> dict[str, float]:
    """Median µs of each block of one lane step, each timed around its own call."""
    plant = lane.plant
    x_Hd = np.array(lane.x0, dtype=float) + 0.05
    noise = np.zeros(lane.layout.nh)
    parts: dict[str, list[int]] = {
        k: [] for k in ("simulator", "kinematics", "dynamics", "lane_kernel", "lane_step")
    }
    pc = time.perf_counter_ns
    for k in range(n):
        t = k * lane.dt
        t0 = pc()
        plant.kinematics()
        plant.handle_acceleration()
        t1 = pc()
        if lane.model_based:
            plant.dynamics()
        t2 = pc()
        lane_kernel(lane.buffers, t, k % lane.rows.shape[0], x_Hd, noise)
        t3 = pc()
        plant.step(lane.tau, lane.f_true)
        t4 = pc()
        lane.step(t, x_Hd, k % lane.rows.shape[0])
        t5 = pc()
        parts["kinematics"].append(t1 - t0)
        parts["dynamics"].append(t2 - t1)
        parts["lane_kernel"].append(t3 - t2)
        parts["simulator"].append(t4 - t3)
        parts["lane_step"].append(t5 - t4)
    out = {k: _median_us(v) for k, v in parts.items()}
    # blocks inside the kernel, each called alone on the lane's own arrays (these include
    # a call overhead of ~0.3-0.5 µs each that the fused kernel does not pay)
    est = lane.estimator
    f = np.array(lane.f_sens)
    x = np.array(plant.kinematics()[0][: lane.layout.nh])
    xd = np.zeros(lane.layout.nh)
    nt = lane.layout.nt
    e = np.zeros(nt)
    z = np.zeros(nt)
    xr = np.zeros(nt)
    xrr = np.zeros(nt)
    f_l = np.zeros(nt)
    f_task = np.zeros(nt)
    blocks: dict[str, list[int]] = {
        "limb+sensor": [],
        "estimator": [],
        "impedance_ref": [],
        "controller": [],
        "safety": [],
    }
    _, _, J, Jdot = plant.kinematics()
    theta = np.array(lane.theta)
    u = np.zeros(nt)
    phi = np.zeros(4)
    f_out = np.zeros(lane.layout.nh)
    tau_prev = np.zeros(lane.layout.nq)
    tau_cmd = np.zeros(lane.layout.nq)
    sens = np.zeros(lane.layout.nh)
    for _ in range(n):
        t0 = pc()
        limb_force(lane.limb_gains, x_Hd, x, xd, xd, 100.0, f_out)
        sensor_step(f_out, lane.bias, noise, 1.0, sens)
        t1 = pc()
        estimator_step(
            est.W,
            est.centers,
            est.inv_width2,
            est.inv_scale,
            est.offset,
            False,
            est.alpha_signed,
            0.0,
            est.derivative,
            2.0,
            lane.dt,
            f,
            x,
            xd,
            lane._S,
            lane._r,
            est.ref,
            est.assist_mass,
            1.0,
            np.zeros(lane.layout.nh),
        )
        t2 = pc()
        impedance_reference(lane.imp, lane.dt, e, e, e, e, f_task, f_l, z, xr, xrr)
        t3 = pc()
        if lane.model_based:
            M, nle = plant.dynamics()
            model_based_torque(
                100.0,
                1e-3,
                10.0,
                2.0,
                M,
                nle,
                J,
                Jdot,
                plant.q,
                plant.qd,
                lane.q_home,
                z,
                xrr,
                f_task,
                u,
            )
        else:
            adaptive_torque(
                lane.P,
                lane.K,
                0.0,
                lane.dt,
                J,
                Jdot,
                plant.q,
                plant.qd,
                lane.q_home,
                z,
                xr,
                xrr,
                f_task,
                theta,
                u,
                phi,
                False,
            )
        t3b = pc()
        safety_step(
            tau_cmd,
            plant.q,
            plant.qd,
            lane.lims[0],
            lane.lims[1],
            lane.lims[2],
            lane.lims[3],
            1.0,
            lane.saf,
            tau_prev,
        )
        t4 = pc()
        blocks["limb+sensor"].append(t1 - t0)
        blocks["estimator"].append(t2 - t1)
        blocks["impedance_ref"].append(t3 - t2)
        blocks["controller"].append(t3b - t3)
        blocks["safety"].append(t4 - t3b)
    out.update({f"block:{k}": _median_us(v) for k, v in blocks.items()})
    return out


def bench(scenario: Scenario, duration: float = 20.0, calls: int = 20000) -> dict[str, Any]:
    """Per-step breakdown for both lanes, then a ``duration`` two-lane run."""
    lanes = build_lanes(scenario, steps=min(calls, 100000))
    result: dict[str, Any] = {
        "scenario": scenario.name,
        "plant": scenario.spec.plant.kind,
        "dt_s": scenario.dt,
        "calls": calls,
        "lanes": {},
    }
    for name, lane in lanes.items():
        _component_times(lane, 2000)  # warm-up: compile and settle caches
        result["lanes"][name] = _component_times(lane, calls)
    runs = []
    for _ in range(3):
        t0 = time.perf_counter()
        once = scenario.with_overrides(
            [f"duration={duration}", "metrics.compare_model_based=false"]
        )
        run = run_scenario(once, duration=duration)
        runs.append(time.perf_counter() - t0)
        warnings = sum(int(tel["sim_warnings"][-1]) for tel in run.lanes.values())
    wall = statistics.median(runs)
    result["two_lane_run"] = {
        "sim_duration_s": duration,
        "wall_time_s_median_of_3": wall,
        "wall_times_s": runs,
        "real_time_factor": duration / wall,
        "sim_warnings": warnings,
    }
    return result


def format_bench(res: dict[str, Any]) -> str:
    lines = [
        f"benchmark: {res['scenario']} ({res['plant']}), dt = {res['dt_s'] * 1e3:g} ms, "
        f"medians over {res['calls']} calls [µs]"
    ]
    names = list(res["lanes"])
    keys = list(next(iter(res["lanes"].values())).keys())
    lines.append(f"{'part':<22}" + "".join(f"{n:>12}" for n in names))
    for k in keys:
        lines.append(f"{k:<22}" + "".join(f"{res['lanes'][n][k]:>12.2f}" for n in names))
    r = res["two_lane_run"]
    lines.append(
        f"two-lane run: {r['sim_duration_s']:g} s simulated in "
        f"{r['wall_time_s_median_of_3']:.3f} s (median of 3) → "
        f"{r['real_time_factor']:.1f}x real time; MuJoCo warnings: {r['sim_warnings']}"
    )
    return "\n".join(lines)


def default_scenario(root: Path) -> Scenario:
    return load_scenario(root / "scenarios" / "paper_time_varying.toml")
