"""The simulated human limb (paper eq. 8/9) and the force sensor at the handle.

Sign convention (paper eq. 4, 8): ``f`` is the force of the human *on the robot*;
``f > 0`` when the intended position ``x_Hd`` lies ahead of the handle ``x``.

Default values are ours, chosen from the human-arm impedance literature; each is cited
where it is set (``scenarios/*.toml`` and :data:`WRIST_LIMB_DEFAULTS`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ._jit import kernel
from .errors import ConfigError


def _check_nonneg(name: str, values: tuple[float, ...]) -> None:
    for v in values:
        if not math.isfinite(v) or v < 0.0:
            raise ConfigError(f"must be finite and >= 0, got {v!r}", key=name)


@dataclass(frozen=True)
class GainSchedule:
    """Piecewise-linear multiplier s(t) of the limb's C_H and G_H (Remark 3: the human
    may stiffen). ``times: [s]`` strictly increasing, ``factors: [-]`` > 0; s(t) holds the
    end values outside the range. The default is the constant 1."""

    times: tuple[float, ...] = (0.0,)
    factors: tuple[float, ...] = (1.0,)

    def __post_init__(self) -> None:
        if len(self.times) != len(self.factors) or not self.times:
            raise ConfigError(
                "times and factors must be non-empty and equally long", key="limb.schedule"
            )
        if any(not math.isfinite(t) for t in self.times) or any(
            b <= a for a, b in zip(self.times, self.times[1:], strict=False)
        ):
            raise ConfigError("times must be finite and strictly increasing", key="limb.schedule")
        if any(not math.isfinite(f) or f <= 0.0 for f in self.factors):
            raise ConfigError("factors must be finite and > 0", key="limb.schedule")

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        return np.asarray(np.interp(t, self.times, self.factors))


# Upper bound of the response delay [s]: long-latency reflexes end by ~100 ms and
# voluntary reactions start at 150-250 ms (see DESIGN notes, "The human in numbers").
MAX_DELAY_S = 0.25
# Co-contraction raises stiffness at most this many times (G_H <= 3 G_0): with f = G_H e
# and G_H = G_0 + κ|f|, f = G_0 e / (1 - κ e) grows without bound as κe → 1, which no
# muscle does (stiffness saturates with activation).
EFFORT_MAX_GAIN = 3.0


@dataclass(frozen=True)
class LimbParams:
    """The simulated human limb per axis: paper eq. (8), eq. (9) when ``M_H = 0``.

    - ``G_H: [N/m]`` or ``[N·m/rad]`` stiffness and ``C_H: [N·s/m]`` or ``[N·m·s/rad]``
      damping toward the intended position x_Hd, one value per human axis.
    - ``M_H: [kg]`` (Panda) or ``[kg·m²]`` (wrist): the hand, a rigid body that moves
      with the handle. It is simulated by the plant (the robot carries it), so f = the
      interaction force at the sensor = f_limb - M_H ẍ; on the Panda it is one point
      mass, so every axis must give the same value.
    - ``delay: [s]`` response delay (reflex/transport, 0-150 ms in the literature) of the
      share ``delayed_fraction`` of the response: f_limb(t) = (1 - ρ) f_0(t) + ρ f_0(t - d)
      with f_0 = G_H (x_Hd - x) - C_H ẋ. ``delayed_fraction = 1`` delays the whole force
      (a pure shift); real limbs keep an undelayed intrinsic part (muscle visco-
      elasticity) beside the delayed reflex part.
    - ``effort_stiffness: [1/m]`` or ``[1/rad]`` κ: co-contraction with effort,
      G_H = G_0 s(t) + κ |f_limb| (|f_limb| of the previous step), at most
      :data:`EFFORT_MAX_GAIN` × G_0 s(t); C_H scales in the same proportion (damping rises
      with stiffness).
    - ``force_cap: [N]`` or ``[N·m]`` bounds the norm of the force (a person cannot push
      with 10 kN; ISO/TS 15066 quasi-static hand limit 140 N).
    - ``stiffness_schedule`` scales G_H(t) and ``damping_schedule`` C_H(t) (Remark 3).
    """

    G_H: tuple[float, ...]
    C_H: tuple[float, ...]
    M_H: tuple[float, ...] | None = None
    force_cap: float = 140.0
    stiffness_schedule: GainSchedule = field(default_factory=GainSchedule)
    damping_schedule: GainSchedule = field(default_factory=GainSchedule)
    delay: float = 0.0
    delayed_fraction: float = 1.0
    effort_stiffness: float = 0.0

    def __post_init__(self) -> None:
        n = len(self.G_H)
        if n == 0 or len(self.C_H) != n or (self.M_H is not None and len(self.M_H) != n):
            raise ConfigError("G_H, C_H (and M_H) need one value per human axis", key="limb")
        _check_nonneg("limb.G_H", self.G_H)
        _check_nonneg("limb.C_H", self.C_H)
        if self.M_H is not None:
            _check_nonneg("limb.M_H", self.M_H)
        if not math.isfinite(self.force_cap) or self.force_cap <= 0.0:
            raise ConfigError(
                f"must be finite and > 0, got {self.force_cap!r}", key="limb.force_cap"
            )
        if not (math.isfinite(self.delay) and 0.0 <= self.delay <= MAX_DELAY_S):
            raise ConfigError(
                f"must be in [0, {MAX_DELAY_S}] s, got {self.delay!r}", key="limb.delay"
            )
        if not (math.isfinite(self.delayed_fraction) and 0.0 <= self.delayed_fraction <= 1.0):
            raise ConfigError(
                f"must be in [0, 1], got {self.delayed_fraction!r}", key="limb.delayed_fraction"
            )
        _check_nonneg("limb.effort_stiffness", (self.effort_stiffness,))

    @property
    def n(self) -> int:
        return len(self.G_H)

    @property
    def hand_mass(self) -> float:
        """[kg] or [kg·m²] the rigid hand the plant carries (0 without one)."""
        if self.M_H is None:
            return 0.0
        if max(self.M_H) - min(self.M_H) > 1e-12 * max(1.0, max(self.M_H)):
            raise ConfigError(
                f"the hand is one rigid body: give the same M_H on every axis, got {self.M_H}",
                key="limb.M_H",
            )
        return float(self.M_H[0])

    def delay_steps(self, dt: float) -> int:
        """The delay in whole steps of ``dt: [s]``."""
        return round(self.delay / dt)

    def gains_at(self, t: float) -> np.ndarray:
        """``(3, n)`` rows M_H, C_H(t), G_H(t) at time ``t: [s]``."""
        m = np.zeros(self.n) if self.M_H is None else np.asarray(self.M_H, float)
        c = np.asarray(self.C_H, float) * float(self.damping_schedule(t))
        g = np.asarray(self.G_H, float) * float(self.stiffness_schedule(t))
        return np.vstack([m, c, g])

    def scaled(self, stiffness_factor: float) -> LimbParams:
        """A copy with G_H multiplied by ``stiffness_factor`` (robustness studies)."""
        return replace(self, G_H=tuple(g * stiffness_factor for g in self.G_H))


# Sensor presets (per axis, SI). Values are orders of magnitude from their sources; a
# scenario may override any of them.
SENSOR_PRESETS: dict[str, dict[str, float]] = {
    # A dedicated 6-axis F/T sensor at the flange, e.g. ATI Mini45 (SI-145-5): resolution
    # 1/16 N in Fx, Fy (ATI Industrial Automation, Mini45 datasheet); sampled noise of
    # that order; temperature drift small over minutes; internal filtering far above
    # the control bandwidth.
    "ft_sensor": {"noise_std": 0.06, "drift_rate": 0.001, "cutoff_hz": 0.0},
    # Franka's external wrench estimated from joint torque sensors and the arm's model:
    # noise of the order of 1 N and biases of a few N that drift as the model error
    # changes with posture (DESIGN notes, "The human in numbers"; Franka Control
    # Interface documentation: O_F_ext_hat_K is an estimate). Low-pass as the user would
    # apply it.
    "franka_estimate": {"noise_std": 1.0, "drift_rate": 0.05, "cutoff_hz": 30.0},
}


@dataclass(frozen=True)
class SensorParams:
    """The force sensor at the handle (docs/design.md, E9): what the controller and the
    estimator measure is ``lowpass(f + bias + drift_rate·t + noise)``.

    ``noise_std: [N]`` white noise per sample, ``bias: [N]`` per axis,
    ``drift_rate: [N/s]`` slow drift of the bias (every axis, the same sign),
    ``cutoff_hz: [Hz]`` first-order low-pass (0 disables it). ``seed`` makes noise
    reproducible. All off by default: an ideal sensor. :data:`SENSOR_PRESETS` gives
    the values of a dedicated F/T sensor and of Franka's estimated wrench.
    """

    noise_std: float = 0.0
    bias: tuple[float, ...] | None = None
    cutoff_hz: float = 0.0
    seed: int = 0
    drift_rate: float = 0.0

    def __post_init__(self) -> None:
        for key, v in (("sensor.noise_std", self.noise_std), ("sensor.cutoff_hz", self.cutoff_hz)):
            if not math.isfinite(v) or v < 0.0:
                raise ConfigError(f"must be finite and >= 0, got {v!r}", key=key)
        if self.bias is not None and any(not math.isfinite(b) for b in self.bias):
            raise ConfigError("must be finite", key="sensor.bias")
        if not math.isfinite(self.drift_rate):
            raise ConfigError(f"must be finite, got {self.drift_rate!r}", key="sensor.drift_rate")

    @staticmethod
    def preset(name: str, **overrides: float | int | tuple[float, ...] | None) -> SensorParams:
        if name not in SENSOR_PRESETS:
            raise ConfigError(f"one of {sorted(SENSOR_PRESETS)}, got {name!r}", key="sensor.preset")
        values: dict[str, Any] = {**SENSOR_PRESETS[name], **overrides}
        return SensorParams(**values)

    def filter_coefficient(self, dt: float) -> float:
        """Exact discretisation of the first-order low-pass: y += k (u - y)."""
        if self.cutoff_hz <= 0.0:
            return 1.0
        return 1.0 - math.exp(-2.0 * math.pi * self.cutoff_hz * dt)


@kernel
def limb_force(
    gains: np.ndarray,  # (3, n): M_H, C_H, G_H
    x_Hd: np.ndarray,  # (n,) intended position
    x: np.ndarray,  # (n,) handle position
    xd: np.ndarray,  # (n,) handle velocity
    xdd: np.ndarray,  # (n,) handle acceleration (used by the M_H term only)
    force_cap: float,  # [N] bound on the norm of f
    out: np.ndarray,  # (n,) force of the human on the robot [N]
) -> bool:
    """Paper eq. (8): f = -M_H ẍ - C_H ẋ + G_H (x_Hd - x), then capped in norm.

    The lane passes a zero M_H row: the hand's mass is simulated by the plant
    (:class:`LimbParams`), so this computes the limb's own force (9). With M_H it is the
    textbook (8), as lab 1 asks for. Returns True when the cap acted. Non-finite inputs
    give a non-finite ``out``; the lane detects that.
    """
    n = x.shape[0]
    norm2 = 0.0
    for i in range(n):
        fi = -gains[0, i] * xdd[i] - gains[1, i] * xd[i] + gains[2, i] * (x_Hd[i] - x[i])
        out[i] = fi
        norm2 += fi * fi
    norm = math.sqrt(norm2)
    if norm > force_cap:
        s = force_cap / norm
        for i in range(n):
            out[i] *= s
        return True
    return False


@kernel
def sensor_step(
    f_true: np.ndarray,  # (n,)
    bias: np.ndarray,  # (n,)
    noise: np.ndarray,  # (n,) this sample's noise
    k_lp: float,  # low-pass coefficient from SensorParams.filter_coefficient
    state: np.ndarray,  # (n,) filter state, updated in place; it is the measurement
) -> None:
    """Measured force = first-order low-pass of (true force + bias + noise)."""
    for i in range(f_true.shape[0]):
        u = f_true[i] + bias[i] + noise[i]
        state[i] += k_lp * (u - state[i])
