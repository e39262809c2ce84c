"""The safety layer between every controller and every plant.

Whatever a controller computes, what reaches the simulated arm is finite, within the
joint torque limits and within the torque-rate limit; each measure is switchable and
reports in the telemetry flags when it acted.

Order: joint position/velocity limit shaping → non-finite guard → saturation → rate limit
(last, so the rate bound always holds; both ends of a rate-limited step are within the
saturation limits, so saturation holds too).

Saturation scales the whole torque vector until every joint is within its limit, so the
torque keeps its direction. Clipping joint by joint turns it instead: when a human pulls
harder than one joint can resist, the other joints go on resisting in full, the arm folds
about the weak one, and it can end pinned in a pose it does not leave (docs/design.md,
"Teaching mode").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._jit import kernel
from .errors import ConfigError

# Telemetry flag bits (one integer per step and lane).
FLAG_SATURATED = 1 << 0  # torque clipped to the joint limits
FLAG_RATE_LIMITED = 1 << 1  # torque change clipped to the rate limit
FLAG_NONFINITE_TAU = 1 << 2  # the controller produced NaN/Inf; previous torque held
FLAG_BAD_FORCE = 1 << 3  # measured force non-finite or implausible; controller saw 0
FLAG_BAD_TARGET = 1 << 4  # x_Hd non-finite; last good target held
FLAG_WORKSPACE = 1 << 5  # x_Hd clamped to the workspace box
FLAG_FORCE_CAP = 1 << 6  # the human force cap acted
FLAG_JOINT_LIMIT = 1 << 7  # joint position limit shaping acted
FLAG_VELOCITY_LIMIT = 1 << 8  # joint velocity limit shaping acted
FLAG_DEAD_ZONE = 1 << 9  # estimator adaptation paused (Remark 5)
FLAG_SIM_WARNING = 1 << 10  # MuJoCo raised a warning this step
FLAG_BAD_STATE = 1 << 11  # plant state non-finite
FLAG_STALE_INPUT = 1 << 12  # handle input older than the timeout; human force faded
FLAG_SPEED_LIMIT = 1 << 13  # the handle's reference speed was bounded
FLAG_OVERSPEED = 1 << 14  # the handle's measured speed exceeded SafetyParams.speed_alarm

FLAG_NAMES = {
    FLAG_SATURATED: "saturated",
    FLAG_RATE_LIMITED: "rate_limited",
    FLAG_NONFINITE_TAU: "nonfinite_torque",
    FLAG_BAD_FORCE: "bad_force",
    FLAG_BAD_TARGET: "bad_target",
    FLAG_WORKSPACE: "workspace_clamp",
    FLAG_FORCE_CAP: "force_cap",
    FLAG_JOINT_LIMIT: "joint_limit",
    FLAG_VELOCITY_LIMIT: "velocity_limit",
    FLAG_DEAD_ZONE: "dead_zone",
    FLAG_SIM_WARNING: "sim_warning",
    FLAG_BAD_STATE: "bad_state",
    FLAG_STALE_INPUT: "stale_input",
    FLAG_SPEED_LIMIT: "speed_limit",
    FLAG_OVERSPEED: "overspeed",
}
FAULT_FLAGS = (
    FLAG_NONFINITE_TAU | FLAG_BAD_FORCE | FLAG_BAD_TARGET | FLAG_SIM_WARNING | FLAG_BAD_STATE
)


# [-] the joint-limit damper grows from 0 to velocity_damping over this share of
# joint_margin, measured from the margin's edge (safety_step)
JOINT_DAMPING_RAMP = 0.1


def flag_names(flags: int) -> list[str]:
    return [name for bit, name in FLAG_NAMES.items() if flags & bit]


@dataclass(frozen=True)
class SafetyParams:
    """Switchable safety measures. ``None`` switches a measure off.

    - ``tau_rate_limit: [N·m/s]`` (Franka: 1000, i.e. 1 N·m per 1 ms step);
    - ``saturate``: scale the torque into the plant's torque limits, direction kept;
    - ``joint_margin: [rad]``: within this distance of a joint limit a spring
      ``joint_stiffness: [N·m/rad]`` pushes back, and ``velocity_damping`` brakes motion
      toward the limit, faded in over the margin's outer :data:`JOINT_DAMPING_RAMP`;
    - ``velocity_fraction: [-]``: above this fraction of the joint speed limit a damper
      ``velocity_damping: [N·m·s/rad]`` brakes;
    - ``workspace_min/max``: box for the human's target x_Hd (per human axis);
    - ``max_sensor_force``: a measured force above this norm is a sensor fault [N];
    - ``max_speed``: bound on the norm of the handle's reference velocity ẋ_r [m/s or
      rad/s]: beyond it the robot stops yielding and the human feels it. ISO/TS 15066's
      reduced speed for collaborative operation is 0.25 m/s.
    - ``speed_alarm``: a monitor, not a limit: a measured handle speed above this norm
      [m/s or rad/s] raises ``FLAG_OVERSPEED``. Bounding the reference cannot bound the
      arm's speed when the human pulls harder than the joint torque limits can resist
      (docs/design.md, "Teaching mode"); the flag says so. At least ``max_speed``.
    """

    saturate: bool = True
    tau_rate_limit: float | None = 1000.0
    joint_margin: float | None = 0.1
    joint_stiffness: float = 50.0
    velocity_fraction: float | None = 0.9
    velocity_damping: float = 5.0
    workspace_min: tuple[float, ...] | None = None
    workspace_max: tuple[float, ...] | None = None
    max_sensor_force: float = 1000.0
    max_speed: float | None = None
    speed_alarm: float | None = None

    def __post_init__(self) -> None:
        for key, v in (
            ("safety.tau_rate_limit", self.tau_rate_limit),
            ("safety.joint_margin", self.joint_margin),
            ("safety.velocity_fraction", self.velocity_fraction),
            ("safety.joint_stiffness", self.joint_stiffness),
            ("safety.velocity_damping", self.velocity_damping),
            ("safety.max_sensor_force", self.max_sensor_force),
            ("safety.max_speed", self.max_speed),
            ("safety.speed_alarm", self.speed_alarm),
        ):
            if v is not None and (not math.isfinite(v) or v <= 0):
                raise ConfigError(f"must be finite and > 0 (or absent), got {v!r}", key=key)
        if (
            self.speed_alarm is not None
            and self.max_speed is not None
            and self.speed_alarm < self.max_speed
        ):
            raise ConfigError(
                f"must be >= safety.max_speed ({self.max_speed!r}): below it the alarm "
                f"would sound while the bound holds, got {self.speed_alarm!r}",
                key="safety.speed_alarm",
            )
        lo, hi = self.workspace_min, self.workspace_max
        if (lo is None) != (hi is None):
            raise ConfigError("give both workspace_min and workspace_max", key="safety")
        if lo is not None and hi is not None:
            if len(lo) != len(hi) or any(
                not (math.isfinite(a) and math.isfinite(b) and a < b)
                for a, b in zip(lo, hi, strict=True)
            ):
                raise ConfigError(
                    "finite bounds with min < max per axis", key="safety.workspace_min"
                )

    def scalars(self) -> np.ndarray:
        """``(5,)``: joint_margin, joint_stiffness, velocity_fraction, velocity_damping,
        max_sensor_force (-1 = off)."""
        return np.array(
            [
                self.joint_margin if self.joint_margin is not None else -1.0,
                self.joint_stiffness,
                self.velocity_fraction if self.velocity_fraction is not None else -1.0,
                self.velocity_damping,
                self.max_sensor_force,
            ]
        )


@kernel
def safety_step(
    tau_cmd: np.ndarray,  # (nq,) controller output (may be non-finite)
    q: np.ndarray,
    qd: np.ndarray,
    tau_limit: np.ndarray,  # (nq,) [N·m] (inf = off)
    q_min: np.ndarray,
    q_max: np.ndarray,
    qd_max: np.ndarray,
    rate_step: float,  # [N·m] per step (inf = off)
    S: np.ndarray,  # (5,) SafetyParams.scalars()
    tau_prev: np.ndarray,  # (nq,) last applied torque, updated in place to the new one
) -> int:
    """Shape, guard, saturate and rate-limit the torque. Returns flag bits."""
    flags = 0
    nq = tau_cmd.shape[0]
    margin = S[0]
    # the joint-limit damper grows over the margin's outer JOINT_DAMPING_RAMP share, so
    # that a joint entering at speed meets no torque step (a step of velocity_damping × q̇
    # held the torque at its rate limit)
    ramp = JOINT_DAMPING_RAMP * margin
    vfrac = S[2]
    finite = True
    for i in range(nq):
        if not math.isfinite(tau_cmd[i]):
            finite = False
    shaped = np.empty(nq)
    sat = 0.0
    for i in range(nq):
        tau = tau_cmd[i] if finite else tau_prev[i]
        if margin > 0.0:
            lo = q_min[i] + margin
            hi = q_max[i] - margin
            if q[i] < lo:
                w = min((lo - q[i]) / ramp, 1.0)
                tau += S[1] * (lo - q[i]) - w * S[3] * min(qd[i], 0.0)
                flags |= FLAG_JOINT_LIMIT
            elif q[i] > hi:
                w = min((q[i] - hi) / ramp, 1.0)
                tau += S[1] * (hi - q[i]) - w * S[3] * max(qd[i], 0.0)
                flags |= FLAG_JOINT_LIMIT
        if vfrac > 0.0:
            vmax = vfrac * qd_max[i]
            if qd[i] > vmax:
                tau -= S[3] * (qd[i] - vmax)
                flags |= FLAG_VELOCITY_LIMIT
            elif qd[i] < -vmax:
                tau -= S[3] * (qd[i] + vmax)
                flags |= FLAG_VELOCITY_LIMIT
        if not math.isfinite(tau):  # shaping on a non-finite state
            tau = tau_prev[i]
            finite = False
        shaped[i] = tau
        sat = max(sat, abs(tau) / tau_limit[i])
    scale = 1.0 / sat if sat > 1.0 else 1.0
    if sat > 1.0:
        flags |= FLAG_SATURATED
    for i in range(nq):
        tau = min(max(shaped[i] * scale, -tau_limit[i]), tau_limit[i])  # rounding guard
        d = tau - tau_prev[i]
        if d > rate_step:
            tau = tau_prev[i] + rate_step
            flags |= FLAG_RATE_LIMITED
        elif d < -rate_step:
            tau = tau_prev[i] - rate_step
            flags |= FLAG_RATE_LIMITED
        tau_prev[i] = tau
    if not finite:
        flags |= FLAG_NONFINITE_TAU
    return flags
