"""Helpers the checks share: hidden scenarios (built from the shipped ones with values the
handouts do not give), array coercion with helpful messages, small statistics."""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np

from hri_core.run import run_scenario
from hri_core.scenario import SCENARIO_DIR, Scenario, load_scenario_data
from hri_core.telemetry import RunResult

from .channel import Foreign
from .errors import CheckFailed

_BASE_CACHE: dict[str, dict[str, Any]] = {}


# The lanes the labs' checks are about: the paper's comparison. The shipped scenarios
# also run the robust policy and the baselines, which no check grades.
LAB_LANES = ("fixed", "intent")


def base_data(name: str) -> dict[str, Any]:
    """A deep copy of a shipped scenario's table (``base`` resolved), with the lanes
    :data:`LAB_LANES` only."""
    if name not in _BASE_CACHE:
        data = load_scenario_data(SCENARIO_DIR / name)
        lanes = data.get("lanes", {})
        data["lanes"] = {k: lanes[k] for k in LAB_LANES if k in lanes} or lanes
        _BASE_CACHE[name] = data
    return copy.deepcopy(_BASE_CACHE[name])


def build(data: dict[str, Any]) -> Scenario:
    return Scenario.from_dict(data, SCENARIO_DIR)


def reaches(
    targets: list[list[float]], duration: float, starts: list[float], lengths: list[float]
) -> list[dict[str, Any]]:
    """Minimum-jerk reaches whose start times and lengths are fractions of ``duration``,
    so a shortened run (``--duration``) keeps every movement."""
    return [
        {"target": [float(v) for v in tg], "start": s * duration, "duration": ln * duration}
        for tg, s, ln in zip(targets, starts, lengths, strict=True)
    ]


def wrist_data(duration: float, rng: np.random.Generator) -> dict[str, Any]:
    """A hidden wrist scenario: paper plant and controller, a human (G_H, C_H) and a
    forward-and-back motion drawn from ``rng``, relative to a random start angle."""
    d = base_data("paper_time_varying.toml")
    d["name"] = "lab_hidden_wrist"
    d["description"] = "hidden grader scenario"
    d["duration"] = float(duration)
    g_h = float(rng.uniform(2.0, 5.0))
    d["limb"]["G_H"] = [g_h]
    # C_H <= 0.16: at the paper's α the intent lane oscillates from C_H ≈ 0.2 N·m·s/rad on
    d["limb"]["C_H"] = [float(rng.uniform(0.08, 0.16))]
    a = float(rng.uniform(0.35, 0.6)) * float(rng.choice([-1.0, 1.0]))
    b = -float(rng.uniform(0.15, 0.4)) * a  # back past the start
    d["plant"]["q0"] = [float(rng.uniform(-0.3, 0.3))]
    d["intention"] = {
        "kind": "min_jerk",
        "relative": True,
        "initial": [0.0],
        "reaches": reaches([[a], [b]], duration, [0.08, 0.55], [0.35, 0.3]),
    }
    d.setdefault("metrics", {})["compare_model_based"] = False
    return d


def panda_data(duration: float, rng: np.random.Generator) -> dict[str, Any]:
    """A hidden Panda scenario: a reach on all three axes and a partial return."""
    d = base_data("panda_reach.toml")
    d["name"] = "lab_hidden_panda"
    d["description"] = "hidden grader scenario"
    d["duration"] = float(duration)
    g_h = float(rng.uniform(120.0, 250.0))
    d["limb"]["G_H"] = [g_h] * 3
    d["limb"]["C_H"] = [float(0.05 * g_h)] * 3
    t1 = [float(rng.uniform(0.05, 0.12)), float(rng.uniform(0.12, 0.22)), -0.12]
    t2 = [-0.04, float(rng.uniform(-0.12, -0.05)), 0.05]
    d["intention"] = {
        "kind": "min_jerk",
        "relative": True,
        "reaches": reaches([t1, t2], duration, [0.08, 0.55], [0.35, 0.35]),
    }
    d.setdefault("metrics", {})["compare_model_based"] = False
    return d


def run(data: dict[str, Any]) -> RunResult:
    return run_scenario(build(data))


def rms(a: Any) -> float:
    a = np.asarray(a, float)
    return float(np.sqrt(np.mean(a * a))) if a.size else 0.0


def as_array(value: Any, shape: tuple[int, ...], what: str) -> np.ndarray:
    """``value`` as a float array of ``shape`` (a (1,)-shaped target also accepts a
    scalar), or a failed check that says what came back."""
    if value is None:
        raise CheckFailed(f"{what} returned None", "end the function with `return ...`")
    if isinstance(value, Foreign):
        raise CheckFailed(
            f"{what} returned {value.type_name}, not numbers",
            f"return a numpy array of shape {shape}",
        )
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise CheckFailed(
            f"{what} returned {type(value).__name__}, not numbers",
            f"return a numpy array of shape {shape}",
        ) from None
    if arr.shape != shape:
        if arr.size == math.prod(shape):
            arr = arr.reshape(shape)
        else:
            raise CheckFailed(
                f"{what} returned shape {arr.shape}, expected {shape}",
                "work element-wise on the numpy arrays you are given",
            )
    if not np.all(np.isfinite(arr)):
        raise CheckFailed(f"{what} returned NaN or inf", "check for a division by zero")
    return arr


def fmt(v: float) -> str:
    return f"{v:.4g}"
