"""The safety layer: whatever a controller computes, what reaches the arm is finite, within
the torque limits and within the torque-rate limit."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from hri_core.errors import ConfigError
from hri_core.safety import (
    FAULT_FLAGS,
    FLAG_JOINT_LIMIT,
    FLAG_NONFINITE_TAU,
    FLAG_RATE_LIMITED,
    FLAG_SATURATED,
    FLAG_VELOCITY_LIMIT,
    JOINT_DAMPING_RAMP,
    SafetyParams,
    flag_names,
    safety_step,
)

NQ = 7
TAU_LIMIT = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])
Q_MIN = np.full(NQ, -2.5)
Q_MAX = np.full(NQ, 2.5)
QD_MAX = np.full(NQ, 2.0)

ANY_TAU = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e12, -1e12, 1e308, -1e308, 0.0]),
)


@st.composite
def _case(draw):
    tau_cmd = draw(arrays(np.float64, NQ, elements=ANY_TAU))
    frac = draw(arrays(np.float64, NQ, elements=st.floats(-1.0, 1.0)))
    tau_prev = frac * TAU_LIMIT
    q = draw(arrays(np.float64, NQ, elements=st.floats(-4.0, 4.0)))
    qd = draw(arrays(np.float64, NQ, elements=st.floats(-10.0, 10.0)))
    rate = draw(st.sampled_from([1.0, 0.01, 5.0]))
    return tau_cmd, tau_prev, q, qd, rate


@settings(max_examples=300, deadline=None)
@given(_case())
def test_output_always_finite_within_limits_and_rate(case) -> None:
    tau_cmd, tau_prev, q, qd, rate = case
    S = SafetyParams().scalars()
    prev = tau_prev.copy()
    flags = safety_step(tau_cmd, q, qd, TAU_LIMIT, Q_MIN, Q_MAX, QD_MAX, rate, S, prev)
    out = prev  # updated in place to the applied torque
    assert np.all(np.isfinite(out))
    assert np.all(np.abs(out) <= TAU_LIMIT)
    assert np.all(np.abs(out - tau_prev) <= rate * (1 + 1e-12))
    if not np.all(np.isfinite(tau_cmd)):
        assert flags & FLAG_NONFINITE_TAU
    else:
        assert not flags & FLAG_NONFINITE_TAU


@settings(max_examples=100, deadline=None)
@given(arrays(np.float64, NQ, elements=ANY_TAU), arrays(np.float64, NQ, elements=st.floats(-4, 4)))
def test_nonfinite_state_never_leaks(tau_cmd, q) -> None:
    q = q.copy()
    q[0] = math.inf
    qd = np.zeros(NQ)
    qd[1] = -math.inf
    prev = np.zeros(NQ)
    safety_step(
        tau_cmd, q, qd, TAU_LIMIT, Q_MIN, Q_MAX, QD_MAX, 1.0, SafetyParams().scalars(), prev
    )
    assert np.all(np.isfinite(prev)) and np.all(np.abs(prev) <= 1.0)


def test_nan_holds_previous_torque_and_flags() -> None:
    S = SafetyParams(joint_margin=None, velocity_fraction=None).scalars()
    tau_prev = np.linspace(-1.0, 1.0, NQ)
    prev = tau_prev.copy()
    cmd = np.full(NQ, 3.0)
    cmd[4] = math.nan
    flags = safety_step(
        cmd, np.zeros(NQ), np.zeros(NQ), TAU_LIMIT, Q_MIN, Q_MAX, QD_MAX, 1.0, S, prev
    )
    assert flags & FLAG_NONFINITE_TAU
    assert flags & FAULT_FLAGS
    assert "nonfinite_torque" in flag_names(flags)
    np.testing.assert_array_equal(prev, tau_prev)  # every joint holds, not only joint 4


def test_saturation_and_rate_limit_flags() -> None:
    S = SafetyParams(joint_margin=None, velocity_fraction=None).scalars()
    zero = np.zeros(NQ)
    prev = zero.copy()
    cmd = np.array([100.0, -100.0, 0.5, 0.0, 13.0, -0.2, 0.0])
    flags = safety_step(cmd, zero, zero, TAU_LIMIT, Q_MIN, Q_MAX, QD_MAX, np.inf, S, prev)
    assert flags == FLAG_SATURATED
    sat = cmd * 87.0 / 100.0  # scaled as a whole: joints 1 and 2 at their 87 N·m
    np.testing.assert_allclose(prev, sat, rtol=1e-15)
    assert np.all(np.abs(prev) <= TAU_LIMIT)
    prev = zero.copy()
    flags = safety_step(cmd, zero, zero, TAU_LIMIT, Q_MIN, Q_MAX, QD_MAX, 1.0, S, prev)
    assert flags == FLAG_SATURATED | FLAG_RATE_LIMITED
    np.testing.assert_allclose(prev, np.clip(sat, -1.0, 1.0), rtol=1e-15)
    # a rate-limited ramp reaches the command after enough steps, never overshooting
    for _ in range(200):
        safety_step(cmd, zero, zero, TAU_LIMIT, Q_MIN, Q_MAX, QD_MAX, 1.0, S, prev)
    np.testing.assert_allclose(prev, sat, rtol=1e-15)
    # within every limit: passes unchanged, no flag
    prev = zero.copy()
    small = np.full(NQ, 0.3)
    assert safety_step(small, zero, zero, TAU_LIMIT, Q_MIN, Q_MAX, QD_MAX, 1.0, S, prev) == 0
    np.testing.assert_array_equal(prev, small)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(-1e4, 1e4, allow_nan=False, allow_subnormal=False), min_size=NQ, max_size=NQ)
)
def test_saturation_keeps_the_torque_direction(cmd_list: list[float]) -> None:
    """Saturated or not, the applied torque is the command times one factor in (0, 1],
    the largest that keeps every joint within its limit (closed form)."""
    S = SafetyParams(joint_margin=None, velocity_fraction=None).scalars()
    cmd = np.array(cmd_list)
    prev = np.zeros(NQ)
    zero = np.zeros(NQ)
    flags = safety_step(cmd, zero, zero, TAU_LIMIT, Q_MIN, Q_MAX, QD_MAX, np.inf, S, prev)
    ratio = float(np.max(np.abs(cmd) / TAU_LIMIT))
    expect = cmd / ratio if ratio > 1.0 else cmd
    np.testing.assert_allclose(prev, expect, rtol=1e-12, atol=1e-12)
    assert np.all(np.abs(prev) <= TAU_LIMIT)
    assert bool(flags & FLAG_SATURATED) == (ratio > 1.0)


def _shaped(q: float, qd: float, **kw) -> tuple[float, int]:
    S = SafetyParams(**kw).scalars()
    inf = np.full(1, np.inf)
    prev = np.zeros(1)
    flags = safety_step(
        np.zeros(1), np.array([q]), np.array([qd]), inf, Q_MIN[:1], Q_MAX[:1], QD_MAX[:1],
        math.inf, S, prev,
    )  # fmt: skip
    return float(prev[0]), flags


def test_joint_limit_shaping_pushes_away() -> None:
    kw = {"joint_margin": 0.1, "joint_stiffness": 50.0, "velocity_damping": 5.0}
    tau, flags = _shaped(-2.45, 0.0, **kw)  # 0.05 rad inside the lower margin
    assert flags & FLAG_JOINT_LIMIT
    assert tau == pytest.approx(50.0 * 0.05)
    tau, _ = _shaped(2.47, 0.0, **kw)
    assert tau == pytest.approx(-50.0 * 0.07)
    # moving further into the limit adds damping; moving away does not
    tau_in, _ = _shaped(-2.45, -1.0, **kw)
    tau_out, _ = _shaped(-2.45, +1.0, **kw)
    assert tau_in == pytest.approx(50.0 * 0.05 + 5.0)
    assert tau_out == pytest.approx(50.0 * 0.05)
    tau_in, _ = _shaped(2.45, 1.0, **kw)
    assert tau_in == pytest.approx(-50.0 * 0.05 - 5.0)
    # outside the margin: nothing; switched off: nothing
    assert _shaped(2.3, 1.0, **kw) == (0.0, 0)
    assert _shaped(-2.45, -1.0, joint_margin=None, velocity_fraction=None) == (0.0, 0)


def test_joint_limit_damper_fades_in_at_the_margin_edge() -> None:
    """Entering the margin at speed is no torque step: the damper grows over the
    margin's outer JOINT_DAMPING_RAMP share (a 0.24 rad/s entry once held the Panda's
    torque at its rate limit for four steps)."""
    kw = {
        "joint_margin": 0.1,
        "joint_stiffness": 50.0,
        "velocity_damping": 5.0,
        "velocity_fraction": None,
    }
    ramp = JOINT_DAMPING_RAMP * 0.1
    edge = Q_MIN[0] + 0.1
    for qd in (-0.5, -2.0):
        # just inside the edge: spring and damper both near 0, then the damper grows
        # linearly with the depth until the ramp's end
        taus = [_shaped(edge - d, qd, **kw)[0] for d in (1e-6, 0.5 * ramp, ramp, 2 * ramp)]
        assert abs(taus[0]) < 2e-3  # against velocity_damping × |q̇| = 2.5-10 N·m
        assert taus[1] == pytest.approx(50.0 * 0.5 * ramp + 0.5 * 5.0 * -qd)
        assert taus[2] == pytest.approx(50.0 * ramp + 5.0 * -qd)
        assert taus[3] == pytest.approx(50.0 * 2 * ramp + 5.0 * -qd)
    # the upper limit alike
    tau, _ = _shaped(Q_MAX[0] - 0.1 + 0.5 * ramp, 1.0, **kw)
    assert tau == pytest.approx(-50.0 * 0.5 * ramp - 0.5 * 5.0)
    # a joint crossing the edge at 2 rad/s, 1 ms steps: without the ramp the damper's
    # 10 N·m would arrive in one step; with it, at most a fifth of that per step
    dq = 2.0 * 1e-3
    taus = [_shaped(edge + 2 * dq - k * dq, -2.0, **kw)[0] for k in range(20)]
    assert max(abs(b - a) for a, b in itertools.pairwise(taus)) < 0.22 * 5.0 * 2.0


def test_velocity_shaping_brakes() -> None:
    kw = {"joint_margin": None, "velocity_fraction": 0.9, "velocity_damping": 5.0}
    tau, flags = _shaped(0.0, 1.9, **kw)  # vmax = 1.8
    assert flags & FLAG_VELOCITY_LIMIT
    assert tau == pytest.approx(-5.0 * 0.1)
    tau, _ = _shaped(0.0, -2.3, **kw)
    assert tau == pytest.approx(5.0 * 0.5)
    assert _shaped(0.0, 1.7, **kw) == (0.0, 0)
    assert _shaped(0.0, 5.0, joint_margin=None, velocity_fraction=None) == (0.0, 0)


@pytest.mark.parametrize(
    "kw, key",
    [
        ({"tau_rate_limit": 0.0}, "safety.tau_rate_limit"),
        ({"tau_rate_limit": math.nan}, "safety.tau_rate_limit"),
        ({"joint_margin": -0.1}, "safety.joint_margin"),
        ({"velocity_fraction": math.inf}, "safety.velocity_fraction"),
        ({"joint_stiffness": 0.0}, "safety.joint_stiffness"),
        ({"velocity_damping": -1.0}, "safety.velocity_damping"),
        ({"max_sensor_force": math.nan}, "safety.max_sensor_force"),
        ({"workspace_min": (0.0,)}, "safety"),
        ({"workspace_min": (0.0,), "workspace_max": (0.0,)}, "safety.workspace_min"),
        ({"workspace_min": (0.0, 0.0), "workspace_max": (1.0,)}, "safety.workspace_min"),
        ({"workspace_min": (math.nan,), "workspace_max": (1.0,)}, "safety.workspace_min"),
    ],
)
def test_safety_params_rejects(kw, key) -> None:
    with pytest.raises(ConfigError) as ei:
        SafetyParams(**kw)
    assert ei.value.key == key


def test_safety_scalars_layout() -> None:
    s = SafetyParams(joint_margin=None, velocity_fraction=0.5).scalars()
    np.testing.assert_array_equal(s, [-1.0, 50.0, 0.5, 5.0, 1000.0])
