"""Rest policies: where the rest position x_d of the target impedance (7) comes from.

- ``fixed``: x_d = x(0), fixed-rest impedance (the paper's baseline).
- ``intent``: the paper's method, x_d from the RBF-network estimate x̂_Hd (11)-(18)
  (:mod:`hri_core.rbfnn`, complementary construction of x_d, ẋ_d).
- ``intent_robust``: the same network and update law, but its rate Ŵ̇ᵀS = β f drives a
  *passive rest point*: a virtual mass M_a on a damper 1/β pushed by the measured force
  (M_a v̇ = f - v/β), in series with the target impedance. The rendered admittance stays
  passive for any M_a > 0 and β ≥ 0 (docs/robust_intent.md, 2); a leash and the
  workspace margin bound x_d, adaptation stops while it presses on them (anti-windup),
  an oscillation guard lowers β toward 0 (the fixed lane) when the handle oscillates
  above the voluntary band, and the force is low-passed, lightly where it drives the
  admittance and more where the inner loop compensates it and feeds ẍ_r forward. A brake adds
  damping to the rest point while the force opposes its motion, the push fades as
  the joints near their speed limits (measured q̇ over the robot's own limits), and
  toward a joint limit it nears (measured q, the robot's own Jacobian and limits).
- ``variable_admittance``: a baseline without estimator (Duchaine & Gosselin, WHC 2007;
  Lecours, St-Onge & Gosselin, ICRA 2012): x_d stays at x(0), as in ``fixed``, and the
  target damping C of (7) is scheduled on the measured motion, lowered while the human
  accelerates and raised while they decelerate (:func:`va_damping`). It needs G_d = 0
  (a pure admittance, the only form those papers use).

:func:`rest_step` is the whole policy for one step. It is given what a robot measures (the
force f, the handle position x and velocity ẋ, its joints' speed as a fraction of
their limits, and which way its near joint limits lie, from its measured q and its own
model: :func:`joint_limit_rows`), its own parameters and its own state, never the human's
parameters or x_Hd.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ._jit import kernel
from .controllers import damped_pinv
from .errors import ConfigError
from .limb import SensorParams
from .rbfnn import RbfParams, estimator_step
from .safety import FLAG_DEAD_ZONE

# The code of each policy, as the lane kernel knows it.
REST_POLICIES = {"fixed": 0, "intent": 1, "intent_robust": 2, "variable_admittance": 3}
RestPolicy = Literal["fixed", "intent", "intent_robust", "variable_admittance"]
R_FIXED, R_INTENT, R_ROBUST, R_VA = (
    REST_POLICIES[k] for k in ("fixed", "intent", "intent_robust", "variable_admittance")
)
# the policies whose rest point x_d moves (from the RBF network); the others keep x(0)
MOVING_REST = frozenset({"intent", "intent_robust"})

# Indices into the policy's packed parameters (pack_rest_params).
RP_DT, RP_DEAD, RP_DERIV, RP_OMEGA, RP_NORMB, RP_LEASH, RP_WSM, RP_FLP = range(8)
RP_OSC_ON, RP_OSC_HP, RP_OSC_T, RP_OSC_DOWN, RP_OSC_UP, RP_OSC_VF, RP_EDGE_DECEL = range(8, 15)
RP_GAIN, RP_TARE_N = 15, 16
RP_VA_ACC, RP_VA_DEC, RP_VA_LO, RP_VA_HI, RP_VA_K, RP_VA_RATE = range(17, 23)
RP_BRAKE_RATE, RP_BRAKE_GAIN, RP_FADE0, RP_FADE1, RP_BRAKE_V, RP_BRAKE_T = range(23, 29)
RP_ALP = 29  # the admittance's force filter coefficient (RP_FLP: the inner loop's)
RP_RING_V, RP_RING_TLO, RP_RING_THI, RP_RING_K, RP_RING_LP = range(30, 35)
# the band damper: [-] × C_d, its corner [rad/s], its engagement's rise and fall times [s]
RP_BAND_C, RP_BAND_W, RP_BAND_ON, RP_BAND_OFF = range(35, 39)
# the joint-limit band [rad] and its time constant [s] (AssistParams)
RP_JL_BAND, RP_JL_TIME = 39, 40
RP_QUIET_K, RP_QUIET_LO, RP_QUIET_HI = 41, 42, 43  # AssistParams.quiet_gain_ratio, its band
# the oscillation guard on the measured force (AssistParams.force_band_hz): its high-pass
# corner [rad/s], the floor [N or N·m] and the factor on the sensor's noise at the tare [-]
RP_FG_HP, RP_FG_F0, RP_FG_K = 44, 45, 46
# the admittance's force filter coefficient with a noisy sensor (AssistParams.
# noisy_admittance_cutoff_hz; RP_ALP with a quiet one, scheduled over the quiet band)
RP_ALP_N = 47
N_RP = 48
# Columns of the joint-limit rows (joint_limit_rows: one row per joint, nh + 2 entries):
# the first nh are the handle's unit direction that moves the joint toward its nearer
# limit; column nh + JL_VMAX the bound on the rest point's speed along it [m/s or rad/s]
# (inf: the joint is outside its band), nh + JL_SHARE the push's share left there, in
# [0, 1]
JL_VMAX, JL_SHARE = 0, 1
# [-] the rest point stops this share of the band before the safety margin
JL_STOP_SHARE = 0.1
# [-] damping λ of the pseudo-inverse that maps a handle velocity to joint velocities for
# the joint-limit band (well conditioned away from singularities, bounded near them)
JL_PINV_DAMPING = 1e-2
# Rows of the policy's state array ``state`` (N_STATE, nh).
S_HP1, S_HP2, S_VPREV, S_PBAND, S_PALL, S_FLP, S_TARE, S_TARE_N = range(8)
# S_DAMP: the target damping this step over the nominal C_d, minus 1 (0: unchanged); the
# lane kernel applies it to (7) for every policy. S_VA_A: the filtered acceleration.
S_DAMP, S_VA_A = 8, 9
# S_BRAKE: the brake's damping [N·s/m or N·m·s/rad] from the opposing force (lagged);
# S_BRAKE_ON: the damping it adds to the rest point this step (with the speed fade's)
S_BRAKE, S_BRAKE_ON = 10, 11
# S_FLP (above): the force the inner loop (28) compensates, low-passed at force_cutoff_hz;
# S_FADM: the force the admittance integrates; S_XRDD: the fed-forward ẍ_r, low-passed at
# force_cutoff_hz by the lane kernel
S_FADM, S_XRDD = 12, 13
# the ring detector (AssistParams): the sign of the last excursion of the handle's
# high-passed velocity beyond ±ring_speed (0: none yet), the time since it changed [s],
# how many changes in a row came within the ring band's half-periods, and the velocity's
# low-pass (the high-pass is the velocity minus it)
S_RING_S, S_RING_T, S_RING_K, S_RING_LP = 14, 15, 16, 17
# S_BAND_U, S_BAND_E: the velocity of the band damper's floating mass and the damper's
# engagement in [0, 1] (AssistParams)
S_BAND_U, S_BAND_E = 18, 19
# S_TARE_M2: the sum of squared deviations of the force over the tare (Welford), from
# which the sensor's noise is estimated (AssistParams.quiet_gain_ratio)
S_TARE_M2 = 20
# the force guard (AssistParams.force_band_hz): the tared force's rows for band_power, in
# the order of the velocity's S_HP1 ... S_PALL
S_FHP1 = 21
# S_TARE_SD (column 0): the sensor's noise [N or N·m] measured over the tare (tare_noise),
# stored the step the tare ends; 0 before (it no longer changes after)
S_TARE_SD = 26
N_STATE = 27


@dataclass(frozen=True)
class AssistParams:
    """The robust intention policy's own parameters (rest policy ``intent_robust``;
    docs/robust_intent.md).

    - ``mass_ratio: [-]`` virtual mass of the passive rest point, M_a = ratio × M_d per
      axis. Passive at any ratio; it sets the inertia the robot renders, M_d M_a/(M_d +
      M_a) at high frequency (the theory note, 2 and 5).
    - ``gain_ratio: [-]`` the rest point moves at gain_ratio × the network's rate
      (β = gain_ratio·α SᵀS; passivity holds for any β ≥ 0, so it may assist more than
      the paper's lane can); the network itself adapts at the estimator's α.
    - ``leash: [m or rad]`` the rest point stays within this distance of the handle
      (None: no leash); adaptation stops while it pulls on the leash (anti-windup).
    - ``workspace_margin: [m or rad]`` with a workspace box, the rest point stays within
      the box grown by this margin; it brakes toward the edge at most
      ``edge_deceleration: [m/s² or rad/s²]`` (v² <= 2 a d), so it stops there smoothly.
    - oscillation guard: ``oscillation_threshold: [-]`` ratio of the handle's velocity
      power above ``oscillation_band_hz: [Hz]`` (2nd-order high-pass; voluntary motion
      lies below ~2 Hz) to its whole power, averaged over ``oscillation_window: [s]``;
      above it the assist gain falls with time constant ``gain_fall_time: [s]``; it recovers at rate
      1/``gain_recovery_time: [s]``. ``velocity_floor: [m/s or rad/s]`` keeps the share
      near 0 at rest. A threshold of 0 switches the guard off.
    - ``tare_s: [s]`` the sensor offset is averaged over the first tare_s of a run, as a
      robot application zeroes its force sensor at start, and subtracted (0: no tare).
    - ``force_cutoff_hz: [Hz]`` first-order low-pass of the force the inner loop (28)
      compensates and of the reference acceleration ẍ_r it feeds forward (0: none), so
      that sensor noise does not reach the torque at the rate limit.
    - ``admittance_cutoff_hz: [Hz]`` first-order low-pass of the force that drives the
      admittance, the rest point and the target impedance (7) (0: none). It sits above
      ``force_cutoff_hz``: a lag in this path delays the rendered admittance's answer
      to the human's force, which made a light rest point diverge with stiff, very
      damped humans (docs/robust_intent.md, 4); in the feed-forward paths it does not.
    - ``noisy_admittance_cutoff_hz: [Hz] | None`` the admittance filter's corner with a
      noisy sensor: from admittance_cutoff_hz where the force's standard deviation over
      the tare is at most quiet_noise_band's lo to this one from its hi, the filter's
      coefficient linear between (0: none; None: admittance_cutoff_hz throughout, and
      before the tare is over). A noisy sensor moves the light rest point, and the hand's
      inertia turns that motion into force; a quiet one leaves the stiff, very damped
      humans the admittance's fast answer (docs/robust_intent.md, 5).
    - brake: while the measured force opposes the rest point's motion (the human slows
      it down), the rest point gets a second damper whose force is ``brake_gain: [-]`` ×
      the opposing force (the human's braking is amplified by 1 + brake_gain), at most
      ``brake_rate: [1/s]`` × M_a of damping (its speed then decays at the rate
      brake_rate). The force counts as opposing in proportion to
      v/(|v| + ``brake_speed: [m/s or rad/s]``), so the brake fades out as the rest point
      comes to rest, and the damping follows with a first-order lag of
      ``brake_time: [s]``, so that it cannot switch at the rate of a stiff human's
      force. Added damping only dissipates, so passivity holds for any brake
      (docs/robust_intent.md, 2). ``brake_rate`` 0 switches it off.
    - band damper (off by default): a damper of ``band_damping_ratio: [-]`` × C_d between
      the rest point and a floating virtual mass of e C_b/ω_b, ω_b = 2π
      ``band_damping_hz: [Hz]``. Engaged (e = 1) its impedance C_b s/(s + ω_b) is
      positive real: it damps the rest point's motion above ω_b, where a human's
      delayed reflex acts as a negative damping, and costs slow motion little more than
      a mass C_b/ω_b. The engagement e in [0, 1] follows a ring detector: the handle's
      velocity on an axis, high-passed (first order) at ``ring_highpass_hz: [Hz]``,
      counts as reversed when it crosses from beyond +``ring_speed: [m/s or rad/s]``
      to beyond -ring_speed or back; ``ring_reversals: [-]`` reversals in a row, each
      within a half-period of the ``ring_band_hz: [Hz]`` (lo, hi) band, raise e to 1 in
      ``band_attack_time: [s]``; without them e falls to 0 in ``band_release_time: [s]``.
      A reach is one lobe, a hesitant reach lobes of one sign, a sinusoid below lo
      reverses too slowly. ``ring_speed`` 0 keeps the damper engaged. Changing e never
      adds energy (the floating mass keeps its momentum as it grows, its velocity as it
      shrinks), so passivity holds for any e(t) (docs/robust_intent.md, 2). A ratio of 0
      switches the damper off.
    - ``joint_limit_band: [rad]``: as a joint comes within this distance of the safety
      layer's joint margin (SafetyParams.joint_margin), the push that drives the rest
      point toward that limit fades linearly to 0 at the margin, and the rest point's
      speed toward it is bounded so that the joint's share of it stays below
      max(d - d_s, 0)/τ, d the joint's distance to the margin, d_s = JL_STOP_SHARE ×
      band, τ = ``joint_limit_time: [s]``: the rest point slows exponentially and
      stops at d_s. Along that direction the arm is then the fixed-rest impedance, as at
      the joint speed fade: it reaches the limit only as far as the human's own force
      drives the target impedance, as in the fixed lane. A push is faded only while the
      rest point does not move away from the limit, so the human's braking is never
      removed (docs/robust_intent.md, 4). A band of 0 switches it off.
    - ``joint_speed_fade: [-]`` (start, end): as the fastest joint's measured speed rises
      from start to end × its limit, the force that pushes the rest point fades to 0, so
      the assist stops speeding the arm up before the safety layer's joint-speed damping
      (90 % of the limit) acts, and the brake comes on in proportion, fully at the end;
      above it the human drives the target impedance alone.
    - ``quiet_gain_ratio: [-]`` and ``quiet_noise_band: [N or N·m]`` (lo, hi): the
      inner loop's velocity gain K of (28) on the human axes is multiplied by
      quiet_gain_ratio when the force's standard deviation over the tare (the human at
      rest: what remains is the sensor's noise), largest over the axes, is at most lo,
      by 1 from hi up, and linearly between. A stiffer velocity loop renders the light
      rest point with less lag at a stiff human's coupled resonance (5-10 Hz on the
      Panda), and it multiplies the sensor's noise into the torque; the robot measures
      which one it has (docs/robust_intent.md, 4). Ratio 1, or no tare: K as given.
    - force guard: the oscillation guard also reads the measured force, tared. Its power
      above ``force_band_hz: [Hz]`` (the same 2nd-order high-pass and window as the
      velocity's) over its whole power plus (``force_floor: [N or N·m]`` +
      ``force_noise_factor: [-]`` × the sensor's noise measured at the tare)² is
      compared with ``oscillation_threshold`` as the velocity's ratio is. It sees a
      coupled mode above the voluntary and tremor bands that moves the handle too little
      for the velocity's floor while its force grows (stiff, very damped humans with a
      delayed reflex: docs/robust_intent.md, 3); the sensor's own noise stays below the
      threshold by the noise term. A band of 0 switches it off.
    """

    mass_ratio: float = 1.0
    gain_ratio: float = 1.0
    leash: float | None = None
    workspace_margin: float = 0.02
    oscillation_threshold: float = 0.2
    oscillation_band_hz: float = 2.5
    oscillation_window: float = 0.15
    gain_fall_time: float = 0.05
    gain_recovery_time: float = 1.0
    velocity_floor: float = 0.01
    edge_deceleration: float = 2.0
    force_cutoff_hz: float = 20.0
    admittance_cutoff_hz: float = 100.0
    noisy_admittance_cutoff_hz: float | None = None
    tare_s: float = 0.1
    brake_rate: float = 0.0
    brake_gain: float = 1.0
    brake_speed: float = 0.01
    brake_time: float = 0.2
    joint_speed_fade: tuple[float, float] = (0.5, 0.75)
    joint_limit_band: float = 0.2
    joint_limit_time: float = 0.1
    band_damping_ratio: float = 0.0
    band_damping_hz: float = 0.5
    ring_speed: float = 0.01
    ring_band_hz: tuple[float, float] = (1.25, 4.0)
    ring_reversals: int = 2
    ring_highpass_hz: float = 0.7
    band_attack_time: float = 0.1
    band_release_time: float = 10.0
    quiet_gain_ratio: float = 1.0
    quiet_noise_band: tuple[float, float] = (0.25, 0.5)
    force_band_hz: float = 0.0
    force_floor: float = 0.05
    force_noise_factor: float = 3.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mass_ratio) and self.mass_ratio > 0):
            raise ConfigError(f"must be > 0, got {self.mass_ratio!r}", key="assist.mass_ratio")
        if not (math.isfinite(self.gain_ratio) and self.gain_ratio >= 0):
            raise ConfigError(f"must be >= 0, got {self.gain_ratio!r}", key="assist.gain_ratio")
        if self.leash is not None and not (math.isfinite(self.leash) and self.leash > 0):
            raise ConfigError(f"must be > 0, got {self.leash!r}", key="assist.leash")
        for name in ("force_cutoff_hz", "admittance_cutoff_hz", "noisy_admittance_cutoff_hz"):
            fc = getattr(self, name)
            if fc is not None and not (math.isfinite(fc) and fc >= 0):
                raise ConfigError(f"must be finite and >= 0 [Hz], got {fc!r}", key="assist." + name)
        if not (math.isfinite(self.tare_s) and 0 <= self.tare_s <= 5.0):
            raise ConfigError(f"must be in [0, 5] s, got {self.tare_s!r}", key="assist.tare_s")
        lo, hi = self.joint_speed_fade
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
            raise ConfigError(
                f"needs 0 < start < end, got {self.joint_speed_fade!r}",
                key="assist.joint_speed_fade",
            )
        if not (math.isfinite(self.brake_rate) and self.brake_rate >= 0):
            raise ConfigError(
                f"must be >= 0 [1/s], got {self.brake_rate!r}", key="assist.brake_rate"
            )
        if not (math.isfinite(self.brake_speed) and self.brake_speed > 0):
            raise ConfigError(
                f"must be > 0 [m/s or rad/s], got {self.brake_speed!r}", key="assist.brake_speed"
            )
        if not (math.isfinite(self.brake_time) and self.brake_time > 0):
            raise ConfigError(f"must be > 0 [s], got {self.brake_time!r}", key="assist.brake_time")
        if not (math.isfinite(self.brake_gain) and self.brake_gain >= 0):
            raise ConfigError(f"must be >= 0, got {self.brake_gain!r}", key="assist.brake_gain")
        for key, strict, unit in (
            ("band_damping_ratio", False, ""),
            ("band_damping_hz", True, " [Hz]"),
            ("band_attack_time", True, " [s]"),
            ("band_release_time", True, " [s]"),
            ("ring_speed", False, " [m/s or rad/s]"),
            ("ring_highpass_hz", True, " [Hz]"),
            ("force_band_hz", False, " [Hz]"),
            ("force_floor", True, " [N or N·m]"),
            ("force_noise_factor", False, ""),
        ):
            val = getattr(self, key)
            if not (math.isfinite(val) and (val > 0 if strict else val >= 0)):
                bound = "> 0" if strict else ">= 0"
                raise ConfigError(f"must be {bound}{unit}, got {val!r}", key=f"assist.{key}")
        if not (math.isfinite(self.quiet_gain_ratio) and self.quiet_gain_ratio > 0):
            raise ConfigError(
                f"must be > 0, got {self.quiet_gain_ratio!r}", key="assist.quiet_gain_ratio"
            )
        qlo, qhi = self.quiet_noise_band
        if not (math.isfinite(qlo) and math.isfinite(qhi) and 0 <= qlo < qhi):
            raise ConfigError(
                f"needs 0 <= lo < hi [N or N·m], got {self.quiet_noise_band!r}",
                key="assist.quiet_noise_band",
            )
        rlo, rhi = self.ring_band_hz
        if not (math.isfinite(rlo) and math.isfinite(rhi) and 0 < rlo < rhi):
            raise ConfigError(
                f"needs 0 < lo < hi [Hz], got {self.ring_band_hz!r}", key="assist.ring_band_hz"
            )
        if not (isinstance(self.ring_reversals, int) and self.ring_reversals >= 1):
            raise ConfigError(
                f"must be an integer >= 1, got {self.ring_reversals!r}",
                key="assist.ring_reversals",
            )
        if not (math.isfinite(self.joint_limit_band) and self.joint_limit_band >= 0):
            raise ConfigError(
                f"must be >= 0 [rad], got {self.joint_limit_band!r}",
                key="assist.joint_limit_band",
            )
        if not (math.isfinite(self.joint_limit_time) and self.joint_limit_time > 0):
            raise ConfigError(
                f"must be > 0 [s], got {self.joint_limit_time!r}", key="assist.joint_limit_time"
            )
        if not (math.isfinite(self.workspace_margin) and self.workspace_margin >= 0):
            raise ConfigError(
                f"must be >= 0, got {self.workspace_margin!r}", key="assist.workspace_margin"
            )


@dataclass(frozen=True)
class VariableAdmittanceParams:
    """The variable-admittance baseline's own parameters (rest policy
    ``variable_admittance``; :func:`va_damping`).

    - ``accel_gain: [N·s³/m or N·m·s³/rad]`` α_a, damping removed per unit of
      acceleration along the motion while the human speeds up;
    - ``decel_gain: [N·s³/m or N·m·s³/rad]`` α_d, damping added per unit of
      deceleration while they slow down (or brake to a hold);
    - ``min_ratio, max_ratio: [-]`` the damping stays within [min, max] × the nominal C_d
      of the target impedance (the papers bound it likewise: c_min > 0 keeps the
      admittance passive, c_max limits the effort of a stop);
    - ``accel_cutoff_hz: [Hz]`` the acceleration is the measured ẋ differentiated and
      first-order low-passed at this cutoff (the robot measures x and ẋ, not ẍ);
    - ``damping_rate: [1/s]`` C/C_d changes by at most this much per second (ours: a
      damping step is a torque step, and the schedule closes a positive loop, lower
      damping, more acceleration, lower damping, that the bounds alone would let switch).

    With both gains 0 the lane is the fixed-rest lane at C_d exactly.
    """

    accel_gain: float = 0.0
    decel_gain: float = 0.0
    min_ratio: float = 0.1
    max_ratio: float = 3.0
    accel_cutoff_hz: float = 5.0
    damping_rate: float = 2.0

    def __post_init__(self) -> None:
        k = "rest_params.variable_admittance."
        for name in ("accel_gain", "decel_gain"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise ConfigError(f"must be finite and >= 0, got {v!r}", key=k + name)
        lo, hi = self.min_ratio, self.max_ratio
        if not (math.isfinite(lo) and 0 < lo <= 1):
            raise ConfigError(f"must be in (0, 1], got {lo!r}", key=k + "min_ratio")
        if not (math.isfinite(hi) and hi >= 1):
            raise ConfigError(f"must be finite and >= 1, got {hi!r}", key=k + "max_ratio")
        r = self.damping_rate
        if not (math.isfinite(r) and r > 0):
            raise ConfigError(f"must be finite and > 0 [1/s], got {r!r}", key=k + "damping_rate")
        fc = self.accel_cutoff_hz
        if not (math.isfinite(fc) and fc > 0):
            raise ConfigError(f"must be finite and > 0 [Hz], got {fc!r}", key=k + "accel_cutoff_hz")


@dataclass(frozen=True)
class RestParams:
    """The parameters of the rest policies that have a table of their own in a scenario's
    ``[rest_params]`` (``[rest_params.variable_admittance]``). A new policy adds its
    dataclass as one field here (docs/design.md, "Adding a rest policy")."""

    variable_admittance: VariableAdmittanceParams = VariableAdmittanceParams()

    @staticmethod
    def from_tables(tables: dict[str, dict[str, Any]]) -> RestParams:
        """From the scenario's ``[rest_params]`` tables; an unknown table or key is a
        :class:`ConfigError` naming it."""
        fields = {f.name: f for f in dataclasses.fields(RestParams)}
        given: dict[str, Any] = {}
        for name, table in tables.items():
            if name not in fields:
                raise ConfigError(
                    f"no rest policy has parameters {name!r}; known: {', '.join(fields)}",
                    key=f"rest_params.{name}",
                )
            cls = type(getattr(RestParams(), name))
            known = {f.name for f in dataclasses.fields(cls)}
            for key in table:
                if key not in known:
                    raise ConfigError(
                        f"unknown key; known: {', '.join(sorted(known))}",
                        key=f"rest_params.{name}.{key}",
                    )
            given[name] = cls(**table)
        return RestParams(**given)


def pack_rest_params(
    est: RbfParams, assist: AssistParams, dt: float, rest: RestParams | None = None
) -> np.ndarray:
    """The policy's parameters as the kernel reads them (RP_* indices)."""
    from .rbfnn import DERIVATIVES

    va = (rest or RestParams()).variable_admittance
    p = np.zeros(N_RP)
    p[RP_VA_ACC] = va.accel_gain
    p[RP_VA_DEC] = va.decel_gain
    p[RP_VA_LO] = va.min_ratio
    p[RP_VA_HI] = va.max_ratio
    p[RP_VA_K] = SensorParams(cutoff_hz=va.accel_cutoff_hz).filter_coefficient(dt)
    p[RP_VA_RATE] = va.damping_rate
    p[RP_DT] = dt
    p[RP_DEAD] = est.dead_zone
    p[RP_DERIV] = DERIVATIVES[est.derivative]
    p[RP_OMEGA] = est.omega_c
    p[RP_NORMB] = 1.0 if est.normalized_basis else 0.0
    p[RP_LEASH] = assist.leash if assist.leash is not None else -1.0
    p[RP_WSM] = assist.workspace_margin
    p[RP_FLP] = SensorParams(cutoff_hz=assist.force_cutoff_hz).filter_coefficient(dt)
    p[RP_ALP] = SensorParams(cutoff_hz=assist.admittance_cutoff_hz).filter_coefficient(dt)
    fn = assist.noisy_admittance_cutoff_hz
    p[RP_ALP_N] = p[RP_ALP] if fn is None else SensorParams(cutoff_hz=fn).filter_coefficient(dt)
    p[RP_OSC_ON] = assist.oscillation_threshold
    p[RP_OSC_HP] = 2.0 * math.pi * assist.oscillation_band_hz
    p[RP_OSC_T] = assist.oscillation_window
    p[RP_OSC_DOWN] = assist.gain_fall_time
    p[RP_OSC_UP] = assist.gain_recovery_time
    p[RP_OSC_VF] = assist.velocity_floor
    p[RP_RING_V] = assist.ring_speed
    p[RP_RING_TLO] = 0.5 / assist.ring_band_hz[1]  # [s] the band's shortest half-period
    p[RP_RING_THI] = 0.5 / assist.ring_band_hz[0]  # [s] its longest
    p[RP_RING_K] = assist.ring_reversals
    p[RP_BAND_C] = assist.band_damping_ratio
    p[RP_BAND_W] = 2.0 * math.pi * assist.band_damping_hz
    p[RP_BAND_ON] = assist.band_attack_time
    p[RP_BAND_OFF] = assist.band_release_time
    p[RP_RING_LP] = SensorParams(cutoff_hz=assist.ring_highpass_hz).filter_coefficient(dt)
    p[RP_EDGE_DECEL] = assist.edge_deceleration
    p[RP_GAIN] = assist.gain_ratio
    p[RP_TARE_N] = round(assist.tare_s / dt)
    p[RP_QUIET_K] = assist.quiet_gain_ratio
    p[RP_QUIET_LO], p[RP_QUIET_HI] = assist.quiet_noise_band
    p[RP_FG_HP] = 2.0 * math.pi * assist.force_band_hz
    p[RP_FG_F0] = assist.force_floor
    p[RP_FG_K] = assist.force_noise_factor
    p[RP_BRAKE_RATE] = assist.brake_rate
    p[RP_BRAKE_GAIN] = assist.brake_gain
    p[RP_FADE0], p[RP_FADE1] = assist.joint_speed_fade
    p[RP_BRAKE_V] = assist.brake_speed
    p[RP_BRAKE_T] = assist.brake_time
    p[RP_JL_BAND] = assist.joint_limit_band
    p[RP_JL_TIME] = assist.joint_limit_time
    return p


@kernel
def va_damping(
    c0: float, accel_gain: float, decel_gain: float, lo: float, hi: float, v: float, a: float
) -> float:
    """The variable-admittance damping schedule [N·s/m or N·m·s/rad], from the nominal
    damping ``c0``, the handle's velocity ``v`` and acceleration ``a``.

    With s = a·sgn(v) (> 0: the speed grows, < 0: it falls),
    c = c0 - α_a s while accelerating (s > 0) and c = c0 - α_d s = c0 + α_d |s| while
    decelerating, then c is clipped to [lo·c0, hi·c0]. This is the acceleration-driven
    schedule of Lecours, St-Onge & Gosselin (ICRA 2012), who lower the damping when the
    operator accelerates (intent to move) and raise it when they decelerate (intent to
    stop), after Duchaine & Gosselin (WHC 2007), who schedule it on the derivative of the
    force, the same sign in a damper-dominated admittance. Written from the papers'
    description; its gains and bounds are ours (VariableAdmittanceParams). At rest or
    in a steady hold (a = 0) c = c0; with α_a = α_d = 0, c = c0 always."""
    s = a if v > 0.0 else (-a if v < 0.0 else 0.0)
    c = c0 - (accel_gain if s > 0.0 else decel_gain) * s
    return min(max(c, lo * c0), hi * c0)


@kernel
def band_damper_step(
    c_b: float,  # [N·s/m or N·m·s/rad] the damper
    m_full: float,  # [kg or kg·m²] the floating mass when engaged (C_b/ω_b)
    e_old: float,  # [-] the engagement last step, in [0, 1]
    e_new: float,  # [-] this step's
    m_a: float,  # [kg or kg·m²] the rest point's mass M_a
    dt: float,  # [s]
    v: float,  # [m/s or rad/s] the rest point's velocity
    u: float,  # [m/s or rad/s] the floating mass's
) -> tuple[float, float]:
    """One implicit step of the band damper (AssistParams); returns (v, u) after it.

    The floating mass e m_full keeps its momentum as e grows and its velocity as e falls,
    so a change of e never adds energy; the implicit damper step keeps the momentum of
    the two masses and shrinks their relative velocity, so it only dissipates. With
    e = 0 there is no floating mass: it moves with the rest point and stores nothing."""
    if e_new <= 0.0:
        return v, v
    if e_new > e_old:
        u *= e_old / e_new
    m_b = e_new * m_full
    w = (v - u) / (1.0 + dt * c_b * (1.0 / m_a + 1.0 / m_b))
    return v - dt * c_b * w / m_a, u + dt * c_b * w / m_b


@kernel
def joint_limit_rows(
    J: np.ndarray,  # (nt, nq) the task Jacobian, handle axes first (the robot's own model)
    q: np.ndarray,  # (nq,) [rad] measured joint positions
    q_min: np.ndarray,  # (nq,) [rad] the robot's own limits
    q_max: np.ndarray,
    margin: float,  # [rad] the safety layer's joint margin (SafetyParams.joint_margin)
    band: float,  # [rad] AssistParams.joint_limit_band
    tau: float,  # [s] AssistParams.joint_limit_time
    out: np.ndarray,  # (nq, nh + 2) written: see JL_VMAX, JL_SHARE
) -> bool:
    """For each joint at a distance d < ``band`` from the safety layer's margin: the
    unit handle direction u that takes it toward its nearer limit (first order: the joint
    moves at Jp[j, :nh]·ẋ with the held axes still, Jp the damped pseudo-inverse of J,
    λ = JL_PINV_DAMPING, computed only when a joint is near), the bound on the rest
    point's speed along u, max(d - d_s, 0)/(τ |Jp[j, :nh]|) (AssistParams.joint_limit_band),
    and the push's share left, d/band. The other joints' rows get bound inf and share 1.
    Returns whether any joint is in its band."""
    nq = q.shape[0]
    nh = out.shape[1] - 2
    near = False
    stop = JL_STOP_SHARE * band
    Jp = np.empty((0, 0))
    for j in range(nq):
        out[j, :] = 0.0
        out[j, nh + JL_VMAX] = math.inf
        out[j, nh + JL_SHARE] = 1.0
        d_lo = q[j] - (q_min[j] + margin)
        d_hi = (q_max[j] - margin) - q[j]
        d = min(d_lo, d_hi)
        if not d < band:
            continue
        if Jp.shape[0] == 0:
            Jp = damped_pinv(J, JL_PINV_DAMPING)
        norm = 0.0
        for i in range(nh):
            norm += Jp[j, i] * Jp[j, i]
        norm = math.sqrt(norm)
        if norm < 1e-9:  # the handle's axes do not move this joint
            continue
        sign = -1.0 if d_lo < d_hi else 1.0  # toward the lower limit: q falls
        for i in range(nh):
            out[j, i] = sign * Jp[j, i] / norm
        out[j, nh + JL_VMAX] = max(d - stop, 0.0) / (tau * norm)
        out[j, nh + JL_SHARE] = min(max(d / band, 0.0), 1.0)
        near = True
    return near


@kernel
def band_power(
    state: np.ndarray, row: int, i: int, u: float, kh: float, kp: float
) -> tuple[float, float]:
    """The oscillation guard's filter of a signal ``u`` on axis ``i`` (AssistParams): a
    2nd-order high-pass (two backward-Euler stages of coefficient ``kh``, rows ``row`` and
    ``row + 1``; u's previous value in ``row + 2``) and the powers of its output and of u,
    averaged at rate ``kp`` (rows ``row + 3`` and ``row + 4``), which it returns."""
    h1 = kh * (state[row, i] + u - state[row + 2, i])
    h2 = kh * (state[row + 1, i] + h1 - state[row, i])
    state[row, i] = h1
    state[row + 1, i] = h2
    state[row + 2, i] = u
    state[row + 3, i] += kp * (h2 * h2 - state[row + 3, i])
    state[row + 4, i] += kp * (u * u - state[row + 4, i])
    return state[row + 3, i], state[row + 4, i]


@kernel
def tare_noise(state: np.ndarray) -> float:
    """[N or N·m] the force's standard deviation over the tare so far, largest over the
    axes (Welford's sums; 0 before two samples)."""
    n = state[S_TARE_N, 0]
    if n < 2.0:
        return 0.0
    sd = 0.0
    for i in range(state.shape[1]):
        sd = max(sd, math.sqrt(max(state[S_TARE_M2, i], 0.0) / (n - 1.0)))
    return sd


@kernel
def quiet_share(rp: np.ndarray, state: np.ndarray) -> float:
    """[-] how quiet the sensor is, from the force's standard deviation over the tare
    (AssistParams.quiet_noise_band): 1 at and below lo, 0 from hi, linear between; -1
    before the tare is over or without a tare."""
    n = state[S_TARE_N, 0]
    if n < rp[RP_TARE_N] or n < 2.0:
        return -1.0
    lo, hi = rp[RP_QUIET_LO], rp[RP_QUIET_HI]
    return min(max((hi - state[S_TARE_SD, 0]) / (hi - lo), 0.0), 1.0)


@kernel
def quiet_gain(rp: np.ndarray, state: np.ndarray) -> float:
    """[-] the share of the inner loop's K on the human axes (AssistParams.quiet_gain_ratio):
    from the force's standard deviation over the tare, once the tare is over; 1 before
    it, without a tare or with ratio 1."""
    ratio = rp[RP_QUIET_K]
    if ratio == 1.0:
        return 1.0
    w = quiet_share(rp, state)
    return 1.0 if w < 0.0 else 1.0 + (ratio - 1.0) * w


@kernel
def admittance_coefficient(rp: np.ndarray, state: np.ndarray) -> float:
    """[-] this step's coefficient of the admittance's force filter (AssistParams.
    noisy_admittance_cutoff_hz): RP_ALP with a quiet sensor, before the tare is over and
    without a noisy corner; RP_ALP_N with a noisy one."""
    if rp[RP_ALP_N] == rp[RP_ALP]:
        return rp[RP_ALP]
    w = quiet_share(rp, state)
    return rp[RP_ALP] if w < 0.0 else rp[RP_ALP_N] + (rp[RP_ALP] - rp[RP_ALP_N]) * w


@kernel
def ring_detect(rp: np.ndarray, state: np.ndarray, i: int, xd: float, dt: float) -> bool:
    """The band damper's ring detector on axis ``i`` (AssistParams), fed the handle's
    velocity ``xd`` [m/s or rad/s]; updates its rows of ``state`` and returns whether
    ring_reversals sign reversals in a row came within the ring band's half-periods."""
    state[S_RING_LP, i] += rp[RP_RING_LP] * (xd - state[S_RING_LP, i])
    v = xd - state[S_RING_LP, i]  # the high-passed velocity
    sgn = 1.0 if v > rp[RP_RING_V] else (-1.0 if v < -rp[RP_RING_V] else 0.0)
    state[S_RING_T, i] += dt
    if sgn != 0.0 and sgn != state[S_RING_S, i]:
        in_band = rp[RP_RING_TLO] <= state[S_RING_T, i] <= rp[RP_RING_THI]
        state[S_RING_K, i] = (
            state[S_RING_K, i] + 1.0 if state[S_RING_S, i] != 0.0 and in_band else 0.0
        )
        state[S_RING_S, i] = sgn
        state[S_RING_T, i] = 0.0
    elif state[S_RING_T, i] > rp[RP_RING_THI]:
        state[S_RING_K, i] = 0.0  # no reversal within the band: no ring
    return state[S_RING_K, i] >= rp[RP_RING_K]


@kernel
def rest_step(
    rest: int,  # REST_POLICIES[...], not "fixed"
    rp: np.ndarray,  # (N_RP,) pack_rest_params
    alpha: float,  # [position/(force·s)] signed adaptation rate for this step
    box: np.ndarray,  # (2, nh) workspace box [lower; upper], or (2, 0) for none
    W: np.ndarray,  # (nh, p) network weights (in/out)
    centers: np.ndarray,
    inv_w2: np.ndarray,
    inv_scale: np.ndarray,
    offset: np.ndarray,
    ref: np.ndarray,  # (4, nh) x_d, ẋ_d, ẍ_d, x̂_Hd (in/out)
    assist_mass: np.ndarray,  # (nh,) [kg or kg·m²] M_a
    state: np.ndarray,  # (N_STATE, nh) the robust policy's filters (in/out)
    aw: np.ndarray,  # (3,) [anti-windup share, oscillation-guard gain (in/out), joint speed
    # as a fraction of the limits (in)]
    f: np.ndarray,  # (nh,) measured force (the robust policy low-passes it in place)
    x: np.ndarray,  # (nh,) handle position
    xd: np.ndarray,  # (nh,) handle velocity
    S: np.ndarray,  # (p,) scratch
    r: np.ndarray,  # (3,) scratch
    imp: np.ndarray,  # (2, nh) the policy's own target impedance (7): rows M_d, C_d
    jl: np.ndarray,  # (nq, nh + 2) joint_limit_rows, or (0, nh + 2) when no joint is near
) -> int:
    """One step of a rest policy other than ``fixed``; returns flag bits."""
    nh = x.shape[0]
    dt = rp[RP_DT]
    flags = 0
    if rest == R_VA:  # x_d stays; the damping follows the motion (va_damping)
        for i in range(nh):
            # ẍ: the measured ẋ differentiated, low-passed (the first step: 0)
            a_raw = (xd[i] - state[S_VPREV, i]) / dt if state[S_TARE_N, i] > 0.0 else 0.0
            state[S_VPREV, i] = xd[i]
            state[S_TARE_N, i] = 1.0  # a previous velocity is known
            state[S_VA_A, i] += rp[RP_VA_K] * (a_raw - state[S_VA_A, i])
            c = va_damping(
                imp[1, i],
                rp[RP_VA_ACC],
                rp[RP_VA_DEC],
                rp[RP_VA_LO],
                rp[RP_VA_HI],
                xd[i],
                state[S_VA_A, i],
            )
            # slew limit: C/C_d changes by at most damping_rate per second (a damping
            # step is a torque step through (21); VariableAdmittanceParams)
            step = rp[RP_VA_RATE] * dt
            ratio = c / imp[1, i] - 1.0
            state[S_DAMP, i] += min(max(ratio - state[S_DAMP, i], -step), step)
        return flags
    robust = rest == R_ROBUST
    has_box = box.shape[1] == nh
    leash = rp[RP_LEASH]
    taring = False
    fratio = 0.0  # the force guard's ratio (AssistParams), from the tared force before its filters
    if robust:
        # tare: the first tare_s of a run, the sensor's offset is averaged (the human
        # at rest) and the rest point waits; afterwards it is subtracted
        if state[S_TARE_N, 0] < rp[RP_TARE_N]:
            taring = True
            for i in range(nh):  # mean and squared deviations (Welford)
                d = f[i] - state[S_TARE, i]
                state[S_TARE, i] += d / (state[S_TARE_N, i] + 1.0)
                state[S_TARE_M2, i] += d * (f[i] - state[S_TARE, i])
                state[S_TARE_N, i] += 1.0
            if state[S_TARE_N, 0] >= rp[RP_TARE_N]:  # the tare's last step
                state[S_TARE_SD, 0] = tare_noise(state)
        for i in range(nh):
            f[i] -= state[S_TARE, i]
        if rp[RP_OSC_ON] > 0.0 and rp[RP_FG_HP] > 0.0:
            kh = 1.0 / (1.0 + rp[RP_FG_HP] * dt)
            kp = dt / rp[RP_OSC_T]
            floor = rp[RP_FG_F0] + rp[RP_FG_K] * state[S_TARE_SD, 0]  # read after the tare
            for i in range(nh):
                pband, pall = band_power(state, S_FHP1, i, f[i], kh, kp)
                if not taring:
                    fratio = max(fratio, pband / (pall + floor * floor))
        # two low-passes of the force (AssistParams): the inner loop's (S_FLP, read by the
        # lane kernel) and the admittance's, which replaces f in place
        alp = admittance_coefficient(rp, state)
        for i in range(nh):
            state[S_FLP, i] += rp[RP_FLP] * (f[i] - state[S_FLP, i])
            state[S_FADM, i] += alp * (f[i] - state[S_FADM, i])
            f[i] = state[S_FADM, i]
        # conditional integration (below): no push and no adaptation on an axis whose
        # rest point sits on its leash or on the workspace margin while the force pushes
        # it further out
        if rp[RP_OSC_ON] > 0.0:
            # oscillation guard (after Dimeas & Aspragathos 2016): the ratio of the
            # handle's velocity power above the voluntary band (2nd-order high-pass) to
            # its whole power; above the threshold the assist gain falls fast, below it
            # recovers slowly. At gain 0 the force no longer drives the rest point and the
            # lane tends to the fixed-rest impedance.
            kh = 1.0 / (1.0 + rp[RP_OSC_HP] * dt)
            kp = dt / rp[RP_OSC_T]
            ratio = fratio
            for i in range(nh):
                pband, pall = band_power(state, S_HP1, i, xd[i], kh, kp)
                ratio = max(ratio, pband / (pall + rp[RP_OSC_VF] ** 2))
            if ratio > rp[RP_OSC_ON]:
                aw[1] -= dt / rp[RP_OSC_DOWN] * aw[1]
            else:
                aw[1] = min(1.0, aw[1] + dt / rp[RP_OSC_UP])
    # the guard scales the force that drives the network and the rest point (not β: the
    # rest point then coasts to rest on its own damper instead of stopping with a jolt)
    g = aw[1] if robust else 1.0
    headroom = 1.0  # the joints' speed headroom: 1 below the fade, 0 at its end
    if robust:  # the push fades as the joints near their speed limits (AssistParams)
        headroom = min(max((rp[RP_FADE1] - aw[2]) / (rp[RP_FADE1] - rp[RP_FADE0]), 0.0), 1.0)
        g *= headroom
    fin = np.empty(nh)
    for i in range(nh):
        fin[i] = 0.0 if taring else g * f[i]
        if robust:
            out = ref[0, i] - x[i]
            if leash > 0.0 and abs(out) >= leash * 0.999 and out * f[i] > 0.0:
                fin[i] = 0.0
            if has_box:
                lo = box[0, i] - rp[RP_WSM]
                hi = box[1, i] + rp[RP_WSM]
                if (ref[0, i] <= lo and f[i] < 0.0) or (ref[0, i] >= hi and f[i] > 0.0):
                    fin[i] = 0.0
    if robust:  # the joint-limit band (AssistParams): the push toward a near limit fades,
        # unless the rest point moves away from it (then the push brakes it: kept)
        for j in range(jl.shape[0]):
            if jl[j, nh + JL_VMAX] == math.inf:
                continue
            fu = 0.0
            vu = 0.0
            for i in range(nh):
                fu += fin[i] * jl[j, i]
                vu += ref[1, i] * jl[j, i]
            if fu > 0.0 and vu >= 0.0:
                cut = (1.0 - jl[j, nh + JL_SHARE]) * fu
                for i in range(nh):
                    fin[i] -= cut * jl[j, i]
    brake = state[S_BRAKE_ON]
    if robust:
        # brake (AssistParams): while the force opposes the rest point's motion, a
        # damper whose force is brake_gain × the opposing force (lagged by brake_time),
        # and, as the joints near their speed limits, up to the full brake_rate × M_a;
        # v/(|v| + v_b) is a smooth sign, so a rest point at rest has nothing to brake
        kb = min(dt / rp[RP_BRAKE_T], 1.0)
        for i in range(nh):
            v = ref[1, i]
            speed = abs(v) + rp[RP_BRAKE_V]
            opposing = max(-f[i] * v / speed, 0.0)
            full = rp[RP_BRAKE_RATE] * assist_mass[i]
            b = min(rp[RP_BRAKE_GAIN] * opposing / speed, full)
            state[S_BRAKE, i] += kb * (b - state[S_BRAKE, i])
            brake[i] = max(state[S_BRAKE, i], full * (1.0 - headroom))
    paused = estimator_step(
        W,
        centers,
        inv_w2,
        inv_scale,
        offset,
        rp[RP_NORMB] > 0.0,
        alpha,
        rp[RP_DEAD],
        int(rp[RP_DERIV]),
        rp[RP_OMEGA],
        dt,
        fin,
        x,
        xd,
        S,
        r,
        ref,
        assist_mass,
        rp[RP_GAIN] if robust else 1.0,
        brake,
    )
    if paused > 0:
        flags |= FLAG_DEAD_ZONE
    if robust:
        if rp[RP_BAND_C] > 0.0:  # the band damper (AssistParams), before the braking
            # zones below, so that they bound the rest point's final speed
            for i in range(nh):
                e_old = state[S_BAND_E, i]
                e_new = 1.0
                if rp[RP_RING_V] > 0.0:
                    ringing = ring_detect(rp, state, i, xd[i], dt)
                    step_e = dt / rp[RP_BAND_ON] if ringing else -dt / rp[RP_BAND_OFF]
                    e_new = min(max(e_old + step_e, 0.0), 1.0)
                cb = rp[RP_BAND_C] * imp[1, i]
                v = ref[1, i]
                v_new, state[S_BAND_U, i] = band_damper_step(
                    cb, cb / rp[RP_BAND_W], e_old, e_new, assist_mass[i], dt, v, state[S_BAND_U, i]
                )
                state[S_BAND_E, i] = e_new
                ref[0, i] += dt * (v_new - v)
                ref[2, i] += (v_new - v) / dt
                ref[1, i] = v_new
        # braking zones: the rest point slows to a stop at the box edge (grown by the
        # margin) and at the end of its leash ahead of the handle, decelerating at most
        # edge_deceleration (v² <= 2 a d) instead of stopping dead (a torque step)
        for i in range(nh):
            v = ref[1, i]
            room = math.inf
            if has_box:
                edge = box[1, i] + rp[RP_WSM] if v > 0.0 else box[0, i] - rp[RP_WSM]
                room = abs(edge - ref[0, i]) if (edge - ref[0, i]) * v >= 0.0 else 0.0
            if leash > 0.0:
                ahead = (ref[0, i] - x[i]) * (1.0 if v > 0.0 else -1.0)
                room = min(room, max(leash - ahead, 0.0))
            vmax = math.sqrt(2.0 * rp[RP_EDGE_DECEL] * room)
            if abs(v) > vmax:
                v_new = math.copysign(vmax, v)
                ref[2, i] += (v_new - v) / dt
                ref[1, i] = v_new
        # and toward a near joint limit, along the direction that moves the joint there
        # (joint_limit_rows): its speed toward it falls to 0 short of the safety margin
        for j in range(jl.shape[0]):
            if jl[j, nh + JL_VMAX] == math.inf:
                continue
            vmax = jl[j, nh + JL_VMAX]
            vu = 0.0
            for i in range(nh):
                vu += ref[1, i] * jl[j, i]
            if vu > vmax:
                for i in range(nh):
                    dv = (vmax - vu) * jl[j, i]
                    ref[2, i] += dv / dt
                    ref[1, i] += dv
        # hard bounds: the box and the leash (a rest point left behind a fast handle is
        # pulled along; its velocity is kept)
        for i in range(nh):
            lo = -math.inf
            hi = math.inf
            if leash > 0.0:
                lo = x[i] - leash
                hi = x[i] + leash
            if has_box:
                lo = max(lo, box[0, i] - rp[RP_WSM])
                hi = min(hi, box[1, i] + rp[RP_WSM])
            ref[0, i] = min(max(ref[0, i], lo), hi)
    return flags
