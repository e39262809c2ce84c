"""The robust policy's joint-limit band (AssistParams.joint_limit_band): the rows that
say which way a near joint limit lies, what they do to the rest point, and the Panda
arm stopping short of a limit its human pushes toward."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hri_core.controllers import damped_pinv
from hri_core.errors import ConfigError
from hri_core.rest_policy import (
    JL_PINV_DAMPING,
    JL_SHARE,
    JL_STOP_SHARE,
    JL_VMAX,
    AssistParams,
    joint_limit_rows,
)
from hri_core.run import build_lanes, run_scenario
from hri_core.scenario import load_scenario

from .helpers import drive_panda_policy

Q_MIN = np.array([-2.0, -2.0, -2.0])
Q_MAX = np.array([2.0, 2.0, 2.0])
MARGIN, BAND, TAU = 0.1, 0.2, 0.1  # [rad], [rad], [s]


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(-1.0, 1.0), min_size=9, max_size=9),
    st.floats(0.0, BAND * 0.999),
    st.booleans(),
)
def test_rows_point_toward_the_nearer_limit_with_the_closed_form_bound(
    entries: list[float], d: float, upper: bool
) -> None:
    """For a joint a distance d inside its band: u is the unit handle direction along
    which the joint moves toward its nearer limit, the speed bound along u moves the
    joint at exactly max(d - d_s, 0)/τ, the share is d/band; far joints get inf and 1."""
    J = np.array(entries).reshape(3, 3) + 3.0 * np.eye(3)  # well conditioned
    Jp = damped_pinv(J, JL_PINV_DAMPING)
    q = np.zeros(3)  # joints 1 and 2 far from their limits
    q[0] = Q_MAX[0] - MARGIN - d if upper else Q_MIN[0] + MARGIN + d
    out = np.empty((3, 5))
    assert joint_limit_rows(J, q, Q_MIN, Q_MAX, MARGIN, BAND, TAU, out)
    u = out[0, :3]
    assert np.linalg.norm(u) == pytest.approx(1.0)
    rate = float(Jp[0] @ u)  # the joint's speed per unit handle speed along u
    assert (rate > 0) == upper and abs(rate) == pytest.approx(np.linalg.norm(Jp[0]))
    stop = JL_STOP_SHARE * BAND
    assert abs(rate) * out[0, 3 + JL_VMAX] == pytest.approx(max(d - stop, 0.0) / TAU)
    assert out[0, 3 + JL_SHARE] == pytest.approx(d / BAND)
    for j in (1, 2):
        assert out[j, 3 + JL_VMAX] == np.inf and out[j, 3 + JL_SHARE] == 1.0
    q[0] = 0.0
    assert not joint_limit_rows(J, q, Q_MIN, Q_MAX, MARGIN, BAND, TAU, out)
    assert np.all(out[:, 3 + JL_VMAX] == np.inf)


def _drive(jl: np.ndarray, f0: np.ndarray, v0: np.ndarray | None, steps: int) -> np.ndarray:
    """The Panda's robust rest policy driven by a constant force ``f0`` [N] with the
    joint-limit rows ``jl`` (the rest point's velocity reset to ``v0`` each step when
    given); returns the rest point's velocity [m/s]."""
    sc = load_scenario("panda_reach", ["assist.tare_s=0.0", "assist.oscillation_threshold=0.0"])
    assist = sc.build_lane_configs()["intent_robust"].assist
    e, _ = drive_panda_policy(sc, assist, f0, steps, v0=v0, jl=jl)
    return e.ref[1].copy()


def _row(u: tuple[float, float, float], vmax: float, share: float) -> np.ndarray:
    return np.array([[*u, vmax, share]])


def test_a_near_limit_fades_the_push_toward_it_and_only_that() -> None:
    """With the limit along +x and no share left, a push along +x no longer moves the rest
    point; a push along y moves it as without the row; half the share, a slower rest
    point; a push toward the limit still brakes a rest point that moves away from it."""
    none = np.empty((0, 5))
    push_x, push_y = np.array([2.0, 0.0, 0.0]), np.array([0.0, 2.0, 0.0])
    wall = _row((1.0, 0.0, 0.0), 1e9, 0.0)
    assert np.all(_drive(wall, push_x, None, 200) == 0.0)
    np.testing.assert_array_equal(_drive(wall, push_y, None, 200), _drive(none, push_y, None, 200))
    free = _drive(none, push_x, None, 200)[0]
    half = _drive(_row((1.0, 0.0, 0.0), 1e9, 0.5), push_x, None, 200)[0]
    assert 0.0 < half < free
    # moving away (v < 0 along u): the push is the human's braking, kept whole
    away = np.array([-0.1, 0.0, 0.0])
    np.testing.assert_array_equal(_drive(wall, push_x, away, 1), _drive(none, push_x, away, 1))


def test_a_near_limit_bounds_the_rest_points_speed_toward_it() -> None:
    """A rest point coasting toward the limit faster than the row's bound is slowed to it
    in one step, along u only; one moving away, or slower, is left alone; at the stop
    (bound 0) it halts along u."""
    diag = np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0)
    row = _row(tuple(diag), 0.05, 1.0)
    zero = np.zeros(3)
    v = _drive(row, zero, np.array([0.3, 0.0, 0.1]), 1)
    assert float(v @ diag) == pytest.approx(0.05, abs=1e-9)
    # the part across u is what the step without the row leaves
    v_free = _drive(np.empty((0, 5)), zero, np.array([0.3, 0.0, 0.1]), 1)
    across, across_free = v - (v @ diag) * diag, v_free - (v_free @ diag) * diag
    np.testing.assert_allclose(across, across_free, atol=1e-12)
    slow = np.array([0.01, 0.01, 0.0])
    np.testing.assert_array_equal(
        _drive(row, zero, slow, 1), _drive(np.empty((0, 5)), zero, slow, 1)
    )
    v = _drive(_row(tuple(diag), 0.0, 1.0), zero, np.array([0.3, 0.0, 0.1]), 1)
    assert float(v @ diag) == pytest.approx(0.0, abs=1e-12)


def test_joint_limit_params_are_validated() -> None:
    for kw, key in (
        ({"joint_limit_band": -0.1}, "assist.joint_limit_band"),
        ({"joint_limit_band": float("nan")}, "assist.joint_limit_band"),
        ({"joint_limit_time": 0.0}, "assist.joint_limit_time"),
    ):
        with pytest.raises(ConfigError) as err:
            AssistParams(**kw)  # type: ignore[arg-type]
        assert err.value.key == key


# a soft human tracing a 35 cm figure-eight in the x-z plane, ideal sensor: the elbow
# (joint 4) bends toward its limit at the loop's near end (issue #11's probes of other
# motions found it); the fixed lane lags and keeps away from it
FIGURE_EIGHT_XZ = [
    'intention.kind="figure8"',
    "intention.center=[0.0, 0.0, 0.0]",
    "intention.size=0.35",
    "intention.period=7.8",
    "intention.axes=[0, 2]",
    "intention.ramp=2.0",
    "duration=12.0",
    "limb.G_H=[30.0, 30.0, 30.0]",
    "limb.C_H=[0.6, 0.6, 0.6]",
    "limb.M_H=[0.7, 0.7, 0.7]",
    "metrics.compare_model_based=false",
    'lanes={fixed={rest="fixed"}, intent_robust={rest="intent_robust"}}',
]


def test_the_robust_arm_is_not_carried_into_a_joint_limit() -> None:
    """Without the band the light rest point carries the elbow into the safety layer's
    joint margin where the fixed lane stays clear of it; with the band the robust arm
    stops short, with no safety flag, and assists as much (peak ratio within 0.02)."""
    sc = load_scenario("panda_reach", FIGURE_EIGHT_XZ)
    margin = float(build_lanes(sc, 1, ["intent_robust"])["intent_robust"].saf[0])
    band = sc.build_lane_configs()["intent_robust"].assist.joint_limit_band
    no_band = [*FIGURE_EIGHT_XZ, "assist.joint_limit_band=0.0"]
    off = run_scenario(load_scenario("panda_reach", no_band)).summary()["lanes"]
    on = run_scenario(sc).summary()["lanes"]
    assert "joint_limit" in off["intent_robust"]["flags"]
    for lanes in (off, on):
        assert lanes["fixed"]["min_joint_limit_margin_rad"] > margin
    m = on["intent_robust"]
    assert m["stability"]["stable"], m["stability"]
    assert margin < m["min_joint_limit_margin_rad"] < margin + 0.5 * band

    def ratio(lanes: dict) -> float:  # type: ignore[type-arg]
        return lanes["intent_robust"]["peak_abs_force"] / lanes["fixed"]["peak_abs_force"]

    assert ratio(on) < 0.2 and abs(ratio(on) - ratio(off)) < 0.02
