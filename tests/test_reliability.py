"""Reliability under bad input and faults (issue #6): controller fuzz, sensor faults,
handle faults, a handle dragged 10 m away. Each test prints the figure it measured."""

from __future__ import annotations

import numpy as np
import pytest

from app.session import OVERSPEED_SHOWN_S, LiveSession
from hri_core.errors import ConfigError
from hri_core.fuzz import fuzz_panda
from hri_core.plants.panda import TAU_LIMIT, PandaPlant
from hri_core.run import build_lanes
from hri_core.safety import FLAG_BAD_FORCE, FLAG_BAD_TARGET, FLAG_OVERSPEED, SafetyParams
from hri_core.scenario import load_scenario

from .helpers import SCENARIOS


def test_controller_fuzz() -> None:
    """10^5 random states (the full 10^6: benchmarks/bench_fuzz.py)."""
    res = fuzz_panda(100_000, seed=7)
    print("fuzz:", res)
    assert res["nonfinite_torques"] == 0
    assert res["max_tau_fraction_of_limit"] <= 1.0 + 1e-12
    assert res["max_tau_step_Nm"] <= 1.0 + 1e-9
    assert res["nonfinite_commands_caught"] > 0  # the NaN inputs did reach the layer


def _run_with_faults(plant: str, fault: str, where: str, seed: int) -> dict[str, object]:
    sc = load_scenario(
        SCENARIOS / ("panda_reach.toml" if plant == "panda" else "paper_time_varying.toml")
    )
    N = 3000
    lanes = build_lanes(sc, N)
    x0 = np.array(lanes["fixed"].x0)
    t = np.arange(N) * sc.dt
    path = sc.intention(tuple(x0)).sample(t)
    rng = np.random.default_rng(seed)
    bad_steps = set(rng.choice(np.arange(200, 2500), size=25, replace=False).tolist())
    value = {"nan": np.nan, "+inf": np.inf, "-inf": -np.inf, "spike": 1e4}[fault]
    nh = x0.size
    out: dict[str, object] = {}
    for lane in lanes.values():
        ctrl_finite = True
        for k in range(N):
            target = path[k]
            noise = None
            if k in bad_steps:
                if where == "force":
                    noise = np.full(nh, value)
                else:
                    target = path[k] + value if fault == "spike" else np.full(nh, value)
            lane.step(t[k], target, k, noise=noise)
            d = lane.plant.data
            ctrl_finite &= bool(np.all(np.isfinite(d.ctrl)) and np.all(np.isfinite(d.qfrc_applied)))
        lane.finish()
        sl = lane.layout.slices()
        flags = lane.rows[:, sl["flags"]][:, 0].astype(int)
        out[lane.name] = {
            "ctrl_finite": ctrl_finite,
            "flags_at_faults": [int(flags[k]) for k in sorted(bad_steps)],
            "flags_after": int(np.bitwise_or.reduce(flags[2600:])),
            "warnings": int(lane.rows[-1, sl["sim_warnings"]][0]),
            "f_max": float(np.linalg.norm(lane.rows[:, sl["f"]], axis=1).max()),
        }
    return out


@pytest.mark.parametrize("fault", ["nan", "+inf", "-inf", "spike"])
@pytest.mark.parametrize("where", ["force", "handle"])
@pytest.mark.parametrize("plant", ["wrist", "panda"])
def test_sensor_and_handle_faults(plant: str, where: str, fault: str) -> None:
    res = _run_with_faults(plant, fault, where, seed=hash((plant, where, fault)) % 1000)
    print(
        plant,
        where,
        fault,
        {k: {kk: vv for kk, vv in v.items() if kk != "flags_at_faults"} for k, v in res.items()},
    )
    for lane, r in res.items():
        assert isinstance(r, dict)
        assert r["ctrl_finite"], lane  # no non-finite value reached the simulator
        assert r["warnings"] == 0
        if where == "force":
            assert all(f & FLAG_BAD_FORCE for f in r["flags_at_faults"]), lane  # visible
        elif fault != "spike":
            assert all(f & FLAG_BAD_TARGET for f in r["flags_at_faults"]), lane
        assert not (r["flags_after"] & (FLAG_BAD_FORCE | FLAG_BAD_TARGET))  # recovered
        assert r["f_max"] <= 140.0 + 1e-9


def test_handle_dragged_10_m_away_in_teaching_mode() -> None:
    s = LiveSession("panda")
    s.update_params({"teaching_mode": True})
    for _ in range(100):
        s.tick()
    s.set_handle(s.home + np.array([10.0, 0.0, 0.0]) * 0.999, source="api")
    for _ in range(4000):
        s.tick()
    tel = s.telemetry(4.0)
    for name, t in tel.items():
        f = np.linalg.norm(t["f"], axis=1)
        v = np.linalg.norm(t["xd"], axis=1)
        print(name, "max |f|", f.max(), "N; max speed", v.max(), "m/s")
        assert f.max() <= 140.0 + 1e-9  # ISO/TS 15066 quasi-static hand limit
        assert v.max() <= 0.25  # teaching mode: ISO/TS 15066 reduced speed, measured
        assert not np.any(t["flags"].astype(np.int64) & FLAG_OVERSPEED)  # the alarm is quiet
        assert int(t["sim_warnings"][-1]) == 0
        assert np.all(np.isfinite(t["tau"]))
    assert not [w for w in s.latest()["warnings"] if "speed alarm" in w]


def test_a_stiff_human_overpowering_teaching_mode_raises_the_overspeed_alarm() -> None:
    """A stiff human (G_H = 5000 N/m) jumps the handle 10 m away: the limb pulls with its
    140 N cap at once. At the Panda's home pose the arm cannot resist that (joint 6 would
    need more than its 12 N·m), so no controller can hold 0.25 m/s; the flag and the live
    warning must say so, on exactly the steps the measured speed exceeds the alarm, and the
    warning must stay up long enough to be read (OVERSPEED_SHOWN_S), then go."""
    plant = PandaPlant()
    plant.reset()
    J = plant.kinematics()[2][:3]
    tau = J.T @ np.array([140.0, 0.0, 0.0])  # [N·m] to hold a 140 N pull along x
    print("torque to hold 140 N along x / limit:", np.abs(tau) / np.asarray(TAU_LIMIT))
    assert np.max(np.abs(tau) / np.asarray(TAU_LIMIT)) > 1.0
    s = LiveSession("panda")
    s.update_params({"teaching_mode": True, "G_H": 5000.0, "C_H": 200.0})
    for _ in range(700):  # the stiffness ramps in over 0.5 s
        s.tick()
    s.set_handle(s.home + np.array([10.0, 0.0, 0.0]) * 0.999, source="api")
    warned = set()
    for k in range(2000):
        s.tick()
        if k % 100 == 0:
            warned |= {
                w.split(" arm moved")[0] for w in s.latest()["warnings"] if "speed alarm" in w
            }
    tel = s.telemetry(2.1)
    for name, t in tel.items():
        v = np.linalg.norm(t["xd"], axis=1)
        over = (t["flags"].astype(np.int64) & FLAG_OVERSPEED) != 0
        print(name, "max speed", v.max(), "m/s; overspeed steps", int(over.sum()))
        assert v.max() > 0.25
        np.testing.assert_array_equal(over, v > 0.25)
        assert np.all(np.isfinite(t["tau"]))
        last_over = float(t["t"][over][-1])
        assert float(t["t"][-1]) - last_over > 1.0  # the drag is over: pinned, still
    assert warned == {lane.name for lane in s.lanes.values()}

    def shown() -> int:
        return sum("speed alarm" in w for w in s.latest()["warnings"])

    dt = s.dt
    for _ in range(round((OVERSPEED_SHOWN_S - 2.0) / dt)):
        s.tick()
    assert shown() == 2  # still on screen, seconds after the arm came to rest
    for _ in range(round(2.5 / dt)):
        s.tick()
    assert shown() == 0


YANKS = {  # [-] directions of the 0.35 m yank (normalised below)
    "+x": (1.0, 0.0, 0.0),
    "-z": (0.0, 0.0, -1.0),
    "+z": (0.0, 0.0, 1.0),
    "diagonal": (0.6, -0.6, 0.5),
}


@pytest.mark.parametrize("direction", sorted(YANKS))
@pytest.mark.parametrize("teaching", [False, True])
def test_an_arm_overpowered_by_a_stiff_human_comes_back(teaching: bool, direction: str) -> None:
    """The GUI's stiffest human (G_H = 5000 N/m) and the handle moved 0.35 m at once: the
    limb pulls with its 140 N cap, more than the wrist joints can resist. When the handle
    comes back the arm must follow it home and hold still there. (With the torque clipped
    joint by joint it folded about the wrist and stayed pinned 0.26 m (free) or 0.58 m
    (teaching mode) from home, the human pulling with 140 N. Without the lower bound on the
    robust term's gain after a clipped step (controller.clipped_gain_max: 100 N·s/m instead
    of 40), after the yanks along -z, +z and the diagonal (free) the arm stayed in a
    saturated 2 Hz cycle about the hand, the wrist pitching ±0.4 rad at its 12 N·m limit
    and the joints past their speed limits: torque variation about 1100 N·m/s in the fixed
    lane, and in the robust lane after the diagonal one.)"""
    d = np.asarray(YANKS[direction])
    s = LiveSession("panda")
    s.update_params({"teaching_mode": teaching, "G_H": 5000.0, "C_H": 200.0})
    for _ in range(700):
        s.tick()
    s.set_handle(s.home + 0.35 * d / np.linalg.norm(d), source="api")
    for _ in range(3000):
        s.tick()
    s.set_handle(s.home.copy(), source="api")
    for _ in range(5000):
        s.tick()
    for name, t in s.telemetry(8.0).items():
        f = np.linalg.norm(t["f"], axis=1)
        gap = float(np.linalg.norm(t["x"][-1] - s.home))
        last = t["t"] > t["t"][-1] - 2.0
        tv = float(np.abs(np.diff(t["tau"][last], axis=0)).sum()) / 2.0  # [N·m/s]
        qd = float(np.abs(t["qd"][last]).max())
        mode = "teaching" if teaching else "free"
        print(name, mode, direction, "peak force", f.max(), "N; end", gap, "m")
        print("  last 2 s: torque variation", tv, "N·m/s; joint speed", qd, "rad/s")
        assert f.max() > 57.0  # the pull did exceed what the arm can resist
        assert gap < 0.005
        assert f[-1] < 1.0
        assert tv < 1.0 and qd < 0.01  # at rest: no cycle
        assert np.all(np.isfinite(t["tau"]))


def test_the_speed_alarm_may_not_sound_below_the_speed_bound() -> None:
    with pytest.raises(ConfigError, match=r"safety\.speed_alarm"):
        SafetyParams(max_speed=0.25, speed_alarm=0.2)
    assert SafetyParams(max_speed=0.225, speed_alarm=0.25).speed_alarm == 0.25
