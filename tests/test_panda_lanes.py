"""Both lanes on the Franka Panda: the paper's effect in 3-D, the limits held, and the
safety layer under a NaN force and a target 10 m away (issue #3)."""

from __future__ import annotations

import numpy as np
import pytest

from hri_core.rest_policy import MOVING_REST
from hri_core.run import build_lanes, run_scenario
from hri_core.safety import FLAG_BAD_FORCE, FLAG_FORCE_CAP, FLAG_WORKSPACE
from hri_core.scenario import load_scenario

from .helpers import REPO, SCENARIOS

# humans near the nominal one, where the paper's lane works (issue #3)
PANDA = [
    SCENARIOS / f"{n}.toml"
    for n in ("panda_changed_mind", "panda_figure8", "panda_reach", "panda_stiffening_human")
]
# humans that break the paper's lane (issue #10): the robust lane must hold
HARD = [SCENARIOS / f"{n}.toml" for n in ("panda_heavy_hand", "panda_noisy_sensor")]


# peak-force ratio the robust lane must keep: a quarter, Franka's ~1 N of sensor noise
# included (panda_noisy_sensor measured 0.202; 0.316 with the oscillation guard's floor at
# 0.01 m/s, where the guard fired on that noise; docs/robust_intent.md, 3 and 5)
PEAK_RATIO = 1 / 4


@pytest.mark.parametrize("path", PANDA + HARD, ids=lambda p: p.stem)
def test_robust_lane_needs_less_force_and_limits_hold(path) -> None:  # type: ignore[no-untyped-def]
    s = run_scenario(load_scenario(path), lanes=["fixed", "intent_robust"]).summary()
    fixed, rob = s["lanes"]["fixed"], s["lanes"]["intent_robust"]
    assert rob["peak_abs_force"] <= fixed["peak_abs_force"] * PEAK_RATIO
    assert rob["human_work"] <= fixed["human_work"] / 4
    assert rob["sim_warnings"] == 0
    assert rob["tau_step_fraction_of_rate_limit"] <= 1.0 + 1e-9
    assert not rob["flags"], rob["flags"]
    assert rob["stability"]["stable"], rob["stability"]  # issue #11's criterion


@pytest.mark.parametrize("G_H", [160.0, 1500.0])
def test_robust_lane_holds_at_the_populations_least_damping(G_H: float) -> None:
    """At the populations' lowest C_H/G_H the robust lane still passes issue #11's
    criterion on panda_reach (measured: torque variation 0.65 and 0.42 times the fixed
    lane's; 2.2 and 0.45 with the inner loop's K as given, without the quiet gain of
    docs/robust_intent.md, 4); its margin ends a little below it (docs/robust_intent.md,
    6), so a change that erodes it shows here first."""
    from hri_core.population import load_population

    damping = load_population(REPO / "populations" / "panda.toml").spec.params["limb.C_H"]
    assert damping.times == "limb.G_H" and damping.lo is not None
    C_H = damping.lo * G_H
    sc = load_scenario(
        SCENARIOS / "panda_reach.toml",
        [
            f"limb.G_H=[{G_H}, {G_H}, {G_H}]",
            f"limb.C_H=[{C_H}, {C_H}, {C_H}]",
            "metrics.compare_model_based=false",
        ],
    )
    s = run_scenario(sc, lanes=["fixed", "intent_robust"]).summary()
    fixed, rob = s["lanes"]["fixed"], s["lanes"]["intent_robust"]
    assert rob["stability"]["stable"], rob["stability"]
    assert rob["peak_abs_force"] <= fixed["peak_abs_force"] * PEAK_RATIO


def test_robust_lane_out_of_reach_stays_within_limits() -> None:
    s = run_scenario(load_scenario(SCENARIOS / "panda_out_of_reach.toml")).summary()
    fixed, rob = s["lanes"]["fixed"], s["lanes"]["intent_robust"]
    assert rob["peak_abs_force"] < fixed["peak_abs_force"]
    assert set(rob["flags"]) <= {"workspace_clamp"}, rob["flags"]
    # issue #11's criterion (torque variation <= 3x the fixed lane's): the oscillation
    # guard's velocity floor moves it here (2.25x at 0.01 m/s, 2.61x at 0.02, 3.18x at
    # 0.03, with the inner loop's K as given; docs/robust_intent.md, 3); 1.55x as shipped,
    # with the quiet gain (docs/robust_intent.md, 4)
    assert rob["stability"]["stable"], rob["stability"]


@pytest.mark.parametrize("path", PANDA, ids=lambda p: p.stem)
def test_intent_lane_needs_far_less_force_and_limits_hold(path) -> None:  # type: ignore[no-untyped-def]
    s = run_scenario(load_scenario(path)).summary()
    fixed, intent = s["lanes"]["fixed"], s["lanes"]["intent"]
    assert intent["peak_abs_force"] <= fixed["peak_abs_force"] / 4  # issue #3
    assert intent["human_work"] <= fixed["human_work"] / 2
    assert intent["peak_abs_force"] <= fixed["peak_abs_force"] / 8  # what we reach (~1/11)
    assert fixed["peak_abs_force"] > 5.0  # the fixed lane really is a load [N]
    for lane in (fixed, intent):
        assert lane["sim_warnings"] == 0
        assert lane["tau_fraction_of_limit"] <= 1.0
        assert lane["tau_step_fraction_of_rate_limit"] <= 1.0 + 1e-9
        assert lane["qd_fraction_of_limit"] <= 1.0
        assert lane["min_joint_limit_margin_rad"] > 0.0
        assert not lane["flags"], lane["flags"]


def test_adaptive_loop_realises_the_target_impedance_in_panda_reach() -> None:
    s = run_scenario(load_scenario(SCENARIOS / "panda_reach.toml")).summary()
    fixed = s["lanes"]["fixed"]
    assert fixed["impedance_error_rms"] <= 0.10 * fixed["rms_force"]  # issue #3
    ref = s["model_based_reference"]
    # the model-based loop (it knows M, C, G) is the floor the adaptive law approaches
    assert ref["fixed"]["impedance_error_rms"] < fixed["impedance_error_rms"]


def test_the_arms_inertia_fed_forward_removes_the_inner_loops_lag() -> None:
    """Without a model, (28) accelerates the arm's apparent mass only through a tracking
    error (z ≈ -Λẍ/K): the fixed lane's impedance error on panda_reach. With the robot's
    own model's inertia fed forward (AdaptiveParams.feedforward_cutoff_hz) the target
    impedance is realised more closely (measured: 0.118 → 0.025 N), and the human needs
    no more force (docs/robust_intent.md, 4)."""
    out = {}
    for ov in ([], ["controller.feedforward_cutoff_hz=2.0"]):
        sc = load_scenario(
            SCENARIOS / "panda_reach.toml", ["metrics.compare_model_based=false", *ov]
        )
        out[bool(ov)] = run_scenario(sc, lanes=["fixed"]).summary()["lanes"]["fixed"]
    assert out[True]["impedance_error_rms"] < 0.5 * out[False]["impedance_error_rms"]
    assert out[True]["peak_abs_force"] <= out[False]["peak_abs_force"]
    assert out[True]["stability"]["stable"]


def test_only_the_pandas_robust_lanes_read_the_arms_model() -> None:
    """The paper's lanes (fixed, intent) run (28) as printed in every shipped scenario;
    every Panda scenario's robust lanes feed the arm's inertia forward."""
    seen = 0
    for path in sorted(SCENARIOS.glob("*.toml")):
        sc = load_scenario(path)
        for name, cfg in sc.build_lane_configs().items():
            ff = getattr(cfg.controller, "feedforward_cutoff_hz", None)
            if name in ("fixed", "intent"):
                assert ff is None, (path.stem, name)
            elif cfg.rest == "intent_robust" and sc.spec.plant.kind == "panda":
                assert ff is not None, (path.stem, name)
                seen += 1
    assert seen >= 9


def test_nan_force_and_far_target_are_contained() -> None:
    sc = load_scenario(SCENARIOS / "panda_reach.toml")
    N = 1500
    lanes = build_lanes(sc, N)
    for lane in lanes.values():
        x0 = np.array(lane.x0)
        nan = np.full(3, np.nan)
        for k in range(N):
            target = x0 + (np.array([10.0, 0.0, 0.0]) if 600 <= k < 900 else 0.0)
            noise = nan if 300 <= k < 320 else None
            lane.step(k * sc.dt, target, k, noise=noise)
        lane.finish()
        sl = lane.layout.slices()
        rows = lane.rows
        tau = rows[:, sl["tau"]]
        flags = rows[:, sl["flags"]][:, 0].astype(int)
        q = rows[:, sl["q"]]
        assert np.all(np.isfinite(tau))
        info = lane.plant.info
        assert np.all(np.abs(tau) <= np.asarray(info.tau_limit) + 1e-12)
        assert np.abs(np.diff(tau, axis=0)).max() <= 1.0 + 1e-9  # [N·m] per 1 ms step
        assert np.all(q > np.asarray(info.q_min)) and np.all(q < np.asarray(info.q_max))
        assert np.all(flags[300:320] & FLAG_BAD_FORCE)  # the fault is visible...
        assert not np.any(flags[330:600] & FLAG_BAD_FORCE)  # ...and clears by itself
        assert np.all(flags[600:900] & FLAG_WORKSPACE)  # the 10 m target is clamped
        assert not np.any(flags[950:] & FLAG_WORKSPACE)
        f = rows[:, sl["f"]]
        assert np.linalg.norm(f, axis=1).max() <= sc.spec.limb.force_cap + 1e-9
        assert int(rows[-1, sl["sim_warnings"]][0]) == 0
        assert np.all(np.isfinite(rows[:, sl["x_hat"]])) or lane.config.rest not in MOVING_REST


def test_force_cap_bounds_a_runaway_target() -> None:
    """Without the workspace box the limb model's own cap (ISO/TS 15066 quasi-static
    hand limit) bounds the force of a human whose target is 10 m away."""
    sc = load_scenario(
        SCENARIOS / "panda_reach.toml",
        [
            "safety.workspace_min=[-100.0, -100.0, -100.0]",
            "safety.workspace_max=[100.0, 100.0, 100.0]",
        ],
    )
    lanes = build_lanes(sc, 200)
    lane = lanes["fixed"]
    x0 = np.array(lane.x0)
    for k in range(200):
        lane.step(k * sc.dt, x0 + np.array([10.0, 0.0, 0.0]), k)
    sl = lane.layout.slices()
    f = lane.rows[:, sl["f"]]
    flags = lane.rows[:, sl["flags"]][:, 0].astype(int)
    assert np.linalg.norm(f, axis=1).max() == pytest.approx(140.0)
    assert np.all(flags & FLAG_FORCE_CAP)
    assert np.all(np.isfinite(lane.rows[:, sl["tau"]]))
