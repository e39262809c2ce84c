"""The robust intention policy (issue #11): it acts on measurements only, its rest point
stays bounded when the target is out of reach, and its rendered admittance is passive."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

from hri_core.rest_policy import (
    N_STATE,
    REST_POLICIES,
    AssistParams,
    pack_rest_params,
    rest_step,
)
from hri_core.run import build_lanes, run_scenario
from hri_core.scenario import load_scenario

HUMAN_WORDS = ("limb", "G_H", "C_H", "M_H", "x_Hd", "target", "human", "gains", "delay")


def test_rest_policy_is_given_no_human_parameter_and_no_x_Hd() -> None:
    names = list(inspect.signature(rest_step.py_func).parameters)
    assert not [n for n in names if any(w.lower() in n.lower() for w in HUMAN_WORDS)], names
    assert {"f", "x", "xd"} <= set(names)


def test_rest_point_is_a_function_of_the_measurements_only() -> None:
    """Replaying the measured f, x, ẋ of a run through a fresh rest policy reproduces
    the lane's rest trajectory x_d exactly, whatever the human was (here: stiff, heavy,
    delayed, noisy)."""
    human = [
        "limb.G_H=[12.0]",
        "limb.C_H=[0.9]",
        "limb.M_H=[0.002]",
        "limb.delay=0.05",
        "limb.delayed_fraction=0.3",
        "sensor.noise_std=0.005",
        "duration=3.0",
    ]
    sc = load_scenario("paper_time_varying", human)
    steps = round(sc.duration / sc.dt)
    lane = build_lanes(sc, steps, ["intent_robust"])["intent_robust"]
    t = np.arange(steps) * sc.dt
    xhd = np.ascontiguousarray(sc.intention(tuple(lane.x0)).sample(t))
    for k in range(steps):
        lane.step(t[k], xhd[k], k)
    sl = lane.layout.slices()
    rows = lane.rows
    # a fresh policy with the lane's own parameters, fed only the measurements
    cfg = lane.config
    est = type(lane.estimator)(lane.estimator.params, 1, sc.dt)
    est.assist_mass[:] = lane.estimator.assist_mass
    est.reset(lane.x0)
    rp = pack_rest_params(est.params, cfg.assist, sc.dt)
    state = np.zeros((N_STATE, 1))
    aw = np.ones(2)
    alpha = est.alpha_signed
    S, r = np.zeros(est.params.p), np.zeros(3)
    x_d = np.empty(steps)
    for k in range(steps):
        f = rows[k, sl["f_meas"]].copy()
        x, xd = rows[k, sl["x"]].copy(), rows[k, sl["xd"]].copy()
        rest_step(
            REST_POLICIES["intent_robust"], rp, alpha, np.empty((2, 0)), est.W, est.centers,
            est.inv_width2, est.inv_scale, est.offset, est.ref, est.assist_mass, state, aw,
            f, x, xd, S, r,
        )  # fmt: skip
        x_d[k] = est.ref[0, 0]
    np.testing.assert_array_equal(x_d, rows[:, sl["x_d"]][:, 0])


def test_out_of_reach_rest_point_stays_within_its_leash() -> None:
    """A target 1.5 m sideways, beyond what the Panda can reach (~0.85 m) and with no
    workspace box to clamp it: the arm stretches and stops, the human keeps pulling. The
    robust rest point stays within its leash (0.1 m) of the handle, so within 0.1 m of
    the reachable set, and the network's weights stop growing; the paper's lane winds
    up without bound."""
    sc = load_scenario(
        "panda_reach",
        [
            "intention.reaches.0.target=[0.0, 1.5, 0.0]",
            "intention.reaches.0.duration=3.0",
            "safety.workspace_min=[-5.0, -5.0, -5.0]",
            "safety.workspace_max=[5.0, 5.0, 5.0]",
            "duration=5.0",
        ],
    )
    res = run_scenario(sc, lanes=["intent", "intent_robust"])
    leash = sc.spec.assist.leash
    assert leash is not None
    rob = res.lanes["intent_robust"]
    x_d, x = rob["x_d"], rob["x"]
    assert np.abs(x_d - x).max() <= leash + 1e-9
    w = rob["W_norm"]
    k = len(w)
    assert w[-1].max() <= 1.05 * w[4 * k // 5].max() + 1e-9  # bounded, not winding up
    paper = res.lanes["intent"]
    assert np.abs(paper["x_d"] - paper["x"]).max() > 3 * leash


@pytest.mark.parametrize("robot", ["paper_time_varying", "panda_reach"])
def test_rendered_admittance_is_passive_at_the_bound(robot: str) -> None:
    """The series rest point (mass M_a, damper 1/β) beside the target impedance
    (M_d, C_d, G_d = 0): with M_a >= M_d the admittance Y(jω) = 1/(M_d jω + C_d) +
    1/(M_a jω + 1/β) has Re Y >= 0 at every ω (docs/robust_intent.md), and the shipped
    scenarios use M_a = M_d."""
    sc = load_scenario(robot)
    cfg = sc.build_lane_configs()["intent_robust"]
    assert cfg.assist.mass_ratio >= 1.0
    M_d, C_d = cfg.impedance.M_d[0], cfg.impedance.C_d[0]
    M_a = cfg.assist.mass_ratio * M_d
    for beta in (1e-3, 0.3, 3.0, 300.0):
        w = np.logspace(-2, 4, 400)
        Y = 1 / (M_d * 1j * w + C_d) + 1 / (M_a * 1j * w + 1 / beta)
        assert np.all(Y.real >= 0)


def test_assist_params_are_validated() -> None:
    for bad in ({"mass_ratio": 0.0}, {"leash": -1.0}, {"gain_ratio": float("nan")}):
        with pytest.raises(Exception, match="assist"):
            AssistParams(**bad)  # type: ignore[arg-type]


def test_live_view_warns_when_a_lane_oscillates_or_winds_up() -> None:
    """The demo's warning (issue #11): a stiff wrist human (30 N·m/rad) makes the paper's
    lane chatter and its estimate run ahead; with the robust policy on the right arm the
    same human raises no warning."""
    from app.session import LiveSession

    s = LiveSession("wrist")
    s.update_params({"right_lane": "intent", "G_H": 30.0, "C_H": 0.6, "ramp_s": 0.0})
    s.set_handle([0.3])
    for _ in range(2000):
        s.tick()
    warnings = s.latest()["warnings"]
    assert any("intent lane oscillates" in w for w in warnings), warnings
    s.update_params({"right_lane": "intent_robust"})
    s.set_handle([0.3])
    for _ in range(2000):
        s.tick()
    assert s.latest()["warnings"] == []
