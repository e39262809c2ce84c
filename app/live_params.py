"""Parameters a user may change while the demo runs (GUI and REST share this model).

Every value is validated on the server: NaN, ±inf, out-of-range or wrong-typed values
are rejected with a message naming the field, and the running state stays unchanged.
Continuous values are ramped in over ``ramp_s``; structural ones (robot, p, inner loop)
rebuild both lanes, which restarts them from rest.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

Finite = Annotated[float, Field(allow_inf_nan=False)]
# A lane's name as scenarios spell it ([lanes] keys); the session checks it exists.
LaneName = Annotated[str, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_]{0,39}$")]


def _rng(lo: float, hi: float, *, lo_open: bool = False) -> object:
    return (
        Field(gt=lo, le=hi, allow_inf_nan=False)
        if lo_open
        else Field(ge=lo, le=hi, allow_inf_nan=False)
    )


class LiveParams(BaseModel):
    """Per human axis values are one number applied to every axis. Ranges are generous
    for teaching but keep the simulation physical; units in each description."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    robot: Literal["panda", "wrist"] = "panda"
    G_H: Annotated[float, _rng(0.0, 5000.0)] = Field(
        150.0, description="human limb stiffness [N/m] (wrist: [N·m/rad])"
    )
    C_H: Annotated[float, _rng(0.0, 500.0)] = Field(
        7.0, description="human limb damping [N·s/m] (wrist: [N·m·s/rad])"
    )
    M_d: Annotated[float, _rng(1e-3, 50.0)] = Field(
        2.0, description="target inertia [kg] (wrist: [kg·m²])"
    )
    C_d: Annotated[float, _rng(1e-3, 1000.0)] = Field(
        30.0, description="target damping [N·s/m] (wrist: [N·m·s/rad])"
    )
    G_d: Annotated[float, _rng(0.0, 5000.0)] = Field(
        0.0, description="target stiffness [N/m] (wrist: [N·m/rad])"
    )
    alpha: Annotated[float, _rng(0.0, 1000.0)] = Field(
        3.5, description="estimator adaptation rate α [m/(N·s)] (wrist: [rad/(N·m·s)])"
    )
    p: Annotated[int, Field(ge=1, le=512)] = Field(10, description="RBF nodes")
    dead_zone: Annotated[float, _rng(0.0, 100.0)] = Field(
        0.0, description="adaptation dead zone |f| [N] (Remark 5)"
    )
    inner_loop: Literal["adaptive", "model_based"] = "adaptive"
    left_lane: LaneName = Field(
        "fixed",
        description="the lane the left-hand arm runs: any lane of the robot's base "
        "scenario ([lanes]; GET /api/lanes lists them)",
    )
    right_lane: LaneName = Field(
        "intent_robust",
        description="the lane the right-hand arm runs (default: the robust intention "
        "policy, docs/robust_intent.md; 'intent' is the paper's (11)-(18) as printed)",
    )
    M_H: Annotated[float, _rng(0.0, 3.0)] = Field(
        0.0, description="the human hand's mass, carried by the arm [kg] (wrist: [kg·m²])"
    )
    delay: Annotated[float, _rng(0.0, 0.15)] = Field(
        0.0, description="human response delay of the reflex share [s] (0-150 ms)"
    )
    teaching_mode: bool = Field(
        False,
        description="bound the handle speed to 0.25 m/s (ISO/TS 15066 reduced speed); Panda only",
    )
    ramp_s: Annotated[float, _rng(0.0, 10.0)] = Field(
        0.5, description="time over which continuous changes are ramped in [s]"
    )

    @model_validator(mode="after")
    def _target_not_oscillatory(self) -> LiveParams:
        if self.C_d**2 < 4.0 * self.M_d * self.G_d:
            raise ValueError(
                f"C_d² >= 4·M_d·G_d is needed (eq. 20): with M_d = {self.M_d} and "
                f"G_d = {self.G_d}, C_d must be >= {2 * (self.M_d * self.G_d) ** 0.5:.4g}"
            )
        return self


class ParamsUpdate(BaseModel):
    """A partial update: any subset of :class:`LiveParams`' fields. Strict: ``true`` or
    ``"150"`` is not a number."""

    model_config = ConfigDict(extra="forbid", strict=True)

    robot: Literal["panda", "wrist"] | None = None
    G_H: Finite | None = None
    C_H: Finite | None = None
    M_d: Finite | None = None
    C_d: Finite | None = None
    G_d: Finite | None = None
    alpha: Finite | None = None
    p: int | None = None
    dead_zone: Finite | None = None
    inner_loop: Literal["adaptive", "model_based"] | None = None
    left_lane: LaneName | None = None
    right_lane: LaneName | None = None
    M_H: Finite | None = None
    delay: Finite | None = None
    teaching_mode: bool | None = None
    ramp_s: Finite | None = None


STRUCTURAL = frozenset(
    {"robot", "p", "inner_loop", "teaching_mode", "left_lane", "right_lane", "M_H", "delay"}
)
# The live demo's reflex share of a delayed response (LimbParams.delayed_fraction):
# about the largest reflex share of joint stiffness reported (Mirbagheri et al. 2000).
LIVE_DELAYED_FRACTION = 0.4
TEACHING_SPEED = 0.25  # [m/s] ISO/TS 15066 reduced speed for collaborative operation
# The safety layer bounds the *reference* speed; the arm tracks it with a small lag and
# overshoot (0.256 m/s measured at a 0.25 m/s bound, tests/test_reliability.py), so the
# reference is bounded 10 % lower to keep the measured end-effector speed <= 0.25 m/s.
TEACHING_REFERENCE_SPEED = 0.9 * TEACHING_SPEED  # [m/s]
CONTINUOUS = frozenset({"G_H", "C_H", "M_d", "C_d", "G_d", "alpha", "dead_zone"})
