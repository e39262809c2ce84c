"""The robust intention policy (issue #11): it acts on measurements only, its rest point
stays bounded when the target is out of reach, and its rendered admittance is passive."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest

from hri_core.rest_policy import (
    N_STATE,
    REST_POLICIES,
    S_BRAKE_ON,
    AssistParams,
    pack_rest_params,
    rest_step,
)
from hri_core.run import build_lanes, run_scenario
from hri_core.scenario import load_scenario

from .helpers import drive_panda_policy

HUMAN_WORDS = ("limb", "G_H", "C_H", "M_H", "x_Hd", "target", "human", "gains", "delay")


def test_rest_policy_is_given_no_human_parameter_and_no_x_Hd() -> None:
    names = list(inspect.signature(rest_step.py_func).parameters)
    assert not [n for n in names if any(w.lower() in n.lower() for w in HUMAN_WORDS)], names
    assert {"f", "x", "xd"} <= set(names)


def test_rest_point_is_a_function_of_the_measurements_only() -> None:
    """Replaying the measured f, x, ẋ of a run through a fresh rest policy reproduces
    the lane's rest trajectory x_d exactly, whatever the human was (here: stiff, heavy,
    delayed, noisy). (The policy also reads the measured joint speeds, as a fraction of
    the robot's own limits, for its speed fade.)"""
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
    aw = np.array([1.0, 1.0, 0.0])
    qd_max = np.asarray(lane.plant.info.qd_max, float)
    alpha = est.alpha_signed
    S, r = np.zeros(est.params.p), np.zeros(3)
    x_d = np.empty(steps)
    for k in range(steps):
        f = rows[k, sl["f_meas"]].copy()
        x, xd = rows[k, sl["x"]].copy(), rows[k, sl["xd"]].copy()
        aw[2] = float(np.max(np.abs(rows[k, sl["qd"]]) / qd_max))  # the measured joint speed
        rest_step(
            REST_POLICIES["intent_robust"], rp, alpha, np.empty((2, 0)), est.W, est.centers,
            est.inv_width2, est.inv_scale, est.offset, est.ref, est.assist_mass, state, aw,
            f, x, xd, S, r, lane.imp[3:5, :1], np.empty((0, 3)),
        )  # fmt: skip
        x_d[k] = est.ref[0, 0]
    np.testing.assert_array_equal(x_d, rows[:, sl["x_d"]][:, 0])


def test_out_of_reach_rest_point_stays_within_its_leash() -> None:
    """A target 1.5 m sideways, beyond what the Panda can reach (~0.85 m) and with no
    workspace box to clamp it: the arm stretches and stops, the human keeps pulling. The
    robust rest point stays within its leash (0.3 m) of the handle, so within 0.3 m of
    the reachable set, and the network's weights stop growing; the paper's lane winds
    up without bound. (The stretched elbow nears its limit, and the joint-limit band
    holds the rest point back from the leash for a while: the weights settle at about
    4.5 s, against 4 s without the band, hence the run's 7 s.)"""
    sc = load_scenario(
        "panda_reach",
        [
            "intention.reaches.0.target=[0.0, 1.5, 0.0]",
            "intention.reaches.0.duration=3.0",
            "safety.workspace_min=[-5.0, -5.0, -5.0]",
            "safety.workspace_max=[5.0, 5.0, 5.0]",
            "duration=7.0",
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
def test_rendered_admittance_is_passive_for_any_rest_mass(robot: str) -> None:
    """The series rest point (mass M_a, damper 1/β) beside the target impedance
    (M_d, C_d, G_d = 0): Y(jω) = 1/(M_d jω + C_d) + 1/(M_a jω + 1/β) has Re Y >= 0 at every
    ω for every M_a > 0 and β >= 0 (a sum of positive-real functions; docs/robust_intent.md,
    2), the shipped mass included, and at high frequency the robot renders the two
    masses in series, M_d M_a/(M_d + M_a)."""
    sc = load_scenario(robot)
    cfg = sc.build_lane_configs()["intent_robust"]
    M_d, C_d = cfg.impedance.M_d[0], cfg.impedance.C_d[0]
    w = np.logspace(-2, 4, 400)
    for ratio in (0.05, cfg.assist.mass_ratio, 1.0, 5.0):
        M_a = ratio * M_d
        for beta in (1e-3, 0.3, 3.0, 300.0):
            Y = 1 / (M_d * 1j * w + C_d) + 1 / (M_a * 1j * w + 1 / beta)
            assert np.all(Y.real >= 0)
        wh = 1e6  # [rad/s]
        Yh = 1 / (M_d * 1j * wh + C_d) + 1 / (M_a * 1j * wh + 1 / 3.0)
        assert (1 / (Yh * 1j * wh)).real == pytest.approx(M_d * M_a / (M_d + M_a), rel=1e-3)


def test_assist_params_are_validated() -> None:
    for bad in (
        {"mass_ratio": 0.0},
        {"leash": -1.0},
        {"gain_ratio": float("nan")},
        {"brake_rate": -1.0},
        {"brake_gain": -1.0},
        {"brake_time": 0.0},
        {"brake_speed": 0.0},
        {"joint_speed_fade": (0.8, 0.6)},
        {"force_cutoff_hz": -1.0},
        {"admittance_cutoff_hz": float("nan")},
        {"noisy_admittance_cutoff_hz": -1.0},
        {"noisy_admittance_cutoff_hz": float("inf")},
        {"quiet_gain_ratio": 0.0},
        {"quiet_noise_band": (0.5, 0.25)},
        {"quiet_noise_band": (-0.1, 0.5)},
        {"force_band_hz": -1.0},
        {"force_floor": 0.0},
        {"force_noise_factor": float("nan")},
    ):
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
    for _ in range(5000):  # the handle settles (~1.6 s), then OSCILLATION_HOLD_S held
        s.tick()
    warnings = s.latest()["warnings"]
    assert any("intent lane oscillates" in w for w in warnings), warnings
    assert any("intent lane's torque was at its rate limit" in w for w in warnings), warnings
    # the arms swapped: the fixed-rest lane is the reference wherever it is shown
    s.update_params({"left_lane": "intent", "right_lane": "fixed"})
    s.set_handle([0.3])
    for _ in range(5000):  # the handle settles (~1.6 s), then OSCILLATION_HOLD_S held
        s.tick()
    warnings = s.latest()["warnings"]
    assert any("intent lane oscillates" in w for w in warnings), warnings
    assert not any(w.startswith("fixed lane") for w in warnings), warnings
    s.update_params({"left_lane": "fixed", "right_lane": "intent_robust"})
    s.set_handle([0.3])
    for _ in range(5000):  # the handle settles (~1.6 s), then OSCILLATION_HOLD_S held
        s.tick()
    assert s.latest()["warnings"] == []


def test_a_drag_sent_in_steps_is_not_called_an_oscillation() -> None:
    """A browser without a GPU sends a drag as a few handle steps per second; the robust
    lane answers each step with one torque swing and its torque varies several times the
    fixed lane's, which stays put; after the hand stops, the robust arm settles. That is
    following, not oscillating: the warning waits until the handle has been held for
    OSCILLATION_HOLD_S (metrics.live_warnings), and a lane that truly chatters keeps on
    then (the test above)."""
    from app.session import LiveSession

    s = LiveSession("panda")
    home = np.asarray(s.home, dtype=float)
    for _ in range(1000):
        s.tick()
    seen: set[str] = set()
    per_step = round(1.0 / (3.0 * s.dt))  # [ticks] 3 handle updates per second
    for k in range(4000):
        if k % per_step == 0:
            y = 0.15 * np.sin(2 * np.pi * 0.25 * k * s.dt)  # [m] a slow side-to-side drag
            s.set_handle(home + np.array([0.0, y, 0.0]), source="browser", hold=True)
        s.tick()
        if k >= 1000 and k % 100 == 0:
            seen.update(s.latest()["warnings"])
    last = np.arange(s.tick_count - 3000, s.tick_count) % s.capacity  # the drag's last 3 s
    held = s.handle.copy()
    for k in range(5000):  # then the hand stops and holds while the arms settle
        if k % 100 == 0:
            s.set_handle(held, source="browser", hold=True)
        s.tick()
        if k % 100 == 0:
            seen.update(s.latest()["warnings"])
    assert seen == set(), seen
    tv = {}
    for name, lane in s.lanes.items():
        tau = lane.rows[last][:, lane.layout.slices()["tau"]]
        tv[name] = float(np.abs(np.diff(tau, axis=0)).sum())
    assert tv["intent"] > 3.0 * tv["fixed"]  # the criterion alone would have fired


def test_a_lane_held_at_its_torque_rate_limit_is_warned_of_even_the_fixed_one() -> None:
    """The rate-limit warning needs no reference lane: a fixed lane whose torque the safety
    layer held at its rate limit on more than RATE_LIMITED_SHARE_WARN of the last second
    (a saturated cycle, docs/design.md "The robust term's gain") is named; one at the
    share or below is not, and neither is a lane that never hit the limit."""
    from hri_core.metrics import RATE_LIMITED_SHARE_WARN, LiveWindow, live_warnings
    from hri_core.safety import FLAG_RATE_LIMITED, FLAG_SATURATED

    T = 1000
    still = np.zeros((T, 1))

    def window(name: str, rest: str, share: float) -> LiveWindow:
        flags = np.zeros(T)
        flags[: round(share * T)] = FLAG_RATE_LIMITED | FLAG_SATURATED
        tau = np.zeros((T, 7))
        return LiveWindow(name, rest, tau, still, np.full((T, 1), np.nan), still, flags, 0.0)

    def named(share_fixed: float, share_robust: float) -> list[str]:
        lanes = {
            "fixed": window("fixed", "fixed", share_fixed),
            "intent": window("intent_robust", "intent_robust", share_robust),
        }
        return [w.split(" ")[0] for w in live_warnings(lanes, still, 0.001, 0.5)]

    assert named(0.6, 0.0) == ["fixed"]
    assert named(0.6, 0.6) == ["fixed", "intent_robust"]
    assert named(RATE_LIMITED_SHARE_WARN, 0.0) == []
    assert named(0.0, 0.0) == []


def test_the_oscillation_warning_gives_the_torque_variation_and_a_readable_ratio() -> None:
    """Against a fixed lane at rest (torque all but constant) the ratio of torque variation
    is astronomic; the warning names the lane's own variation [N·m/s] and says "over
    1000x" instead, and against a fixed lane that moves it gives the ratio."""
    from hri_core.metrics import OSCILLATION_HOLD_S, LiveWindow, live_warnings

    T, dt = 1000, 0.001
    still = np.zeros((T, 1))
    ring = np.zeros((T, 7))
    ring[:, 3] = 0.05 * np.sin(2 * np.pi * 8.0 * np.arange(T) * dt)  # 8 Hz, 0.05 N·m

    def lanes(fixed_tau: np.ndarray) -> dict[str, LiveWindow]:
        def win(name: str, rest: str, tau: np.ndarray) -> LiveWindow:
            return LiveWindow(name, rest, tau, still, still, still, np.zeros(T), 0.0)

        return {
            "fixed": win("fixed", "fixed", fixed_tau),
            "intent": win("intent_robust", "intent_robust", ring),
        }

    tv = float(np.abs(np.diff(ring, axis=0)).sum() / ((T - 1) * dt))  # ≈ 4 × 8 × 0.05
    quiet = np.full((T, 7), 0.3) + 1e-12 * np.arange(T)[:, None]
    held = np.zeros((round(OSCILLATION_HOLD_S / dt), 1))  # the hand still long enough
    (w,) = live_warnings(lanes(quiet), held, dt, 0.5)
    head = f"intent_robust lane oscillates (torque varies {tv:.3g} N·m/s, "
    assert w == head + "over 1000x the fixed lane's)"
    moving = np.zeros((T, 7))
    moving[:, 0] = np.linspace(0.0, tv / 4 * (T - 1) * dt, T)  # a quarter of the ring's
    (w,) = live_warnings(lanes(moving), held, dt, 0.5)
    assert w.endswith("N·m/s, 4x the fixed lane's)"), w


def _passive_rest_point(brake: np.ndarray, f: np.ndarray, m_a: float = 0.5) -> np.ndarray:
    """Drive one passive rest point (estimator derivative "passive") with the force
    sequence ``f`` and the brake damping sequence ``brake``; returns its velocity."""
    from hri_core.rbfnn import DERIVATIVES, Estimator, RbfParams, estimator_step

    dt = 0.001
    est = Estimator(RbfParams(p=10, normalized_basis=True, alpha=3.5), 1, dt)
    est.reset(np.zeros(1))
    est.assist_mass[:] = m_a
    v = np.empty(f.size)
    S, r = np.zeros(10), np.zeros(3)
    for k in range(f.size):
        estimator_step(
            est.W, est.centers, est.inv_width2, est.inv_scale, est.offset, True,
            est.alpha_signed, 0.0, DERIVATIVES["passive"], 2.0, dt, f[k : k + 1],
            est.ref[0].copy(), est.ref[1].copy(), S, r, est.ref, est.assist_mass, 3.0,
            brake[k : k + 1],
        )  # fmt: skip
        v[k] = est.ref[1, 0]
    return v


def test_braked_rest_point_never_returns_more_energy_than_it_was_given() -> None:
    """Discrete passivity of the implicit rest point for any brake b(t) >= 0: with
    M(v⁺ - v) = dt (f - (1/β + b) v⁺), ½M v⁺² - ½M v² <= dt f v⁺ at every step, so its
    kinetic energy never exceeds the work the force did on it (docs/robust_intent.md)."""
    rng = np.random.default_rng(7)
    m_a, dt = 0.5, 0.001
    f = np.cumsum(rng.normal(0.0, 0.3, 4000))  # a wandering force [N]
    brake = np.abs(rng.normal(0.0, 10.0, 4000)) * (rng.random(4000) < 0.5)  # switching
    v = _passive_rest_point(brake, f, m_a)
    energy = 0.5 * m_a * v**2
    work = np.cumsum(f * v) * dt
    assert np.all(energy <= work + 1e-12)
    assert work[-1] > 0.01  # the test drove it


def test_brake_stops_a_coasting_rest_point_sooner() -> None:
    """A push, then a small opposing force: the braked rest point comes to rest in a
    fraction of the time the unbraked one (its own damper 1/β) takes, and with no brake
    the trajectory is the unbraked one exactly."""
    f = np.r_[np.full(500, 2.0), np.full(2500, -0.2)]
    free = _passive_rest_point(np.zeros(f.size), f)
    braked = _passive_rest_point(np.r_[np.zeros(500), np.full(2500, 5.0)], f)
    np.testing.assert_array_equal(free[:500], braked[:500])

    def stop(v: np.ndarray) -> int:
        return int(np.argmax(v[500:] <= 0.0))

    assert stop(braked) < 0.5 * stop(free)


def test_rest_point_is_not_pushed_when_the_joints_near_their_speed_limit() -> None:
    """The speed fade: with the fastest joint at the end of ``joint_speed_fade`` the
    force no longer pushes the rest point; below its start the push is whole."""
    sc = load_scenario("panda_reach", ["assist.tare_s=0.0", "assist.oscillation_threshold=0.0"])
    cfg = sc.build_lane_configs()["intent_robust"]
    lo, hi = cfg.assist.joint_speed_fade

    def rest_speed(frac: float) -> float:
        est, _ = drive_panda_policy(sc, cfg.assist, [5.0, 0.0, 0.0], 200, frac)
        return float(est.ref[1, 0])

    assert rest_speed(hi) == 0.0
    assert rest_speed(1.0) == 0.0
    whole = rest_speed(0.5 * lo)
    assert whole > 0.0
    assert 0.0 < rest_speed(0.5 * (lo + hi)) < whole


def test_brake_acts_only_against_the_motion() -> None:
    """The brake's damping grows while the force opposes the rest point's motion, toward
    brake_gain × the opposing force over the speed (with its lag), and stays 0 while the
    force pushes along the motion or the rest point is at rest."""
    sc = load_scenario("panda_reach", ["assist.tare_s=0.0", "assist.oscillation_threshold=0.0"])
    cfg = sc.build_lane_configs()["intent_robust"].assist
    assert cfg.brake_rate > 0 and cfg.brake_gain > 0

    lag = round(cfg.brake_time / sc.dt)  # [steps] the brake's lag

    def brake_after(f0: float, v0: float, steps: int = 2 * lag) -> float:
        _, state = drive_panda_policy(sc, cfg, [f0, 0.0, 0.0], steps, v0=[v0, 0.0, 0.0])
        return float(state[S_BRAKE_ON, 0])

    assert brake_after(+1.0, 0.1) == 0.0  # pushing along the motion
    assert brake_after(-1.0, 0.0) == 0.0  # at rest
    b = brake_after(-1.0, 0.1)  # the human slows it down
    full = cfg.brake_rate * 2.0 * cfg.mass_ratio
    target = min(cfg.brake_gain * 1.0 / (0.1 + cfg.brake_speed), full)
    assert 0.7 * target < b <= target + 1e-9  # two lag times (and the force filter) in
    assert brake_after(-1.0, 0.1, steps=max(lag // 10, 1)) < 0.5 * b  # it follows with a lag


def test_hold_speed_counts_only_settled_holds_of_the_intention() -> None:
    """hold_speed_rms (metrics): a 2 Hz ring of amplitude A during a hold gives A/√2; the
    motion before it and the first HOLD_SETTLE_S of the hold do not count; an intention
    that never holds gives None."""
    from hri_core.metrics import HOLD_SETTLE_S, hold_speed_rms

    dt = 1e-3
    t = np.arange(9000) * dt
    x_Hd = np.zeros((t.size, 3))
    x_Hd[:2000, 0] = np.linspace(0.0, 0.1, 2000)  # a 2 s move, then a hold at 0.1 m
    x_Hd[2000:, 0] = 0.1
    amp = 0.02  # [m/s]
    xd = np.zeros((t.size, 3))
    xd[:, 1] = amp * np.sin(2 * np.pi * 2.0 * t)
    assert hold_speed_rms(t, x_Hd, xd) == pytest.approx(amp / np.sqrt(2), rel=1e-3)
    fast = xd.copy()
    fast[: 2000 + round(HOLD_SETTLE_S / dt) - 10, 1] = 5.0  # motion and settling: ignored
    assert hold_speed_rms(t, x_Hd, fast) == pytest.approx(amp / np.sqrt(2), rel=1e-3)
    assert hold_speed_rms(t, x_Hd, 3.0 * xd) == pytest.approx(3.0 * amp / np.sqrt(2), rel=1e-3)
    moving = np.sin(t)[:, None] * np.ones((1, 3))  # never still
    assert hold_speed_rms(t, moving, xd) is None


def test_a_lag_in_the_admittance_path_is_what_destabilises_a_stiff_damped_human() -> None:
    """A stiff, very damped human with a reflex delay (panda-00078 of the shipped
    population: G_H 1449 N/m, C_H 284 N·s/m): the robust lane as shipped runs stably; the
    same lane with its admittance's force filtered at 10 Hz diverges, and so does one
    with both the admittance's and the inner loop's force at 20 Hz (the earlier design;
    docs/robust_intent.md, 4: why the cutoffs differ)."""
    from hri_core.metrics import stability

    human = [
        "limb.G_H=[1449.0, 1449.0, 1449.0]",
        "limb.C_H=[284.0, 284.0, 284.0]",
        "limb.M_H=[0.135, 0.135, 0.135]",
        "limb.delay=0.093",
        "limb.delayed_fraction=0.155",
        "intention.reaches.0.target=[0.0, -0.266, -0.155]",
        "intention.reaches.0.duration=2.2",
        "duration=4.0",
        "metrics.compare_model_based=false",
    ]
    shipped = load_scenario("panda_reach").build_lane_configs()["intent_robust"].assist
    cases = {  # (admittance cutoff, inner loop's cutoff) [Hz]
        "shipped": (shipped.admittance_cutoff_hz, shipped.force_cutoff_hz),
        "lagged admittance": (10.0, shipped.force_cutoff_hz),
        "one 20 Hz filter": (20.0, 20.0),
    }
    verdict = {}
    for name, (fa, fc) in cases.items():
        sets = [f"assist.admittance_cutoff_hz={fa}", f"assist.force_cutoff_hz={fc}"]
        sc = load_scenario("panda_reach", [*human, *sets])
        lanes = run_scenario(sc, lanes=["fixed", "intent_robust"]).summary()["lanes"]
        verdict[name] = stability(lanes["intent_robust"], lanes["fixed"])["stable"]
    assert shipped.admittance_cutoff_hz > 10.0 and shipped.force_cutoff_hz < 20.0
    assert verdict == {"shipped": True, "lagged admittance": False, "one 20 Hz filter": False}


STIFF_DELAYED = [  # inside the Panda population's box: C_H/G_H = 0.02 s, a short reflex
    "limb.G_H=[1200.0, 1200.0, 1200.0]",
    "limb.C_H=[24.0, 24.0, 24.0]",
    "limb.delay=0.05",
    "limb.delayed_fraction=0.2",
    "metrics.compare_model_based=false",
]


def test_a_quiet_sensor_stiffens_the_velocity_loop_for_a_stiff_delayed_human() -> None:
    """A stiff, lightly damped human with a short reflex delay and an ideal sensor: with
    the inner loop's K as given the robust lane rings at the holds (measured: torque
    variation 7.7 times the fixed lane's); with the Panda's quiet gain (K x 1.5 while the
    tare measures a quiet sensor) it runs stably (2.0 times; docs/robust_intent.md, 4)."""
    from hri_core.metrics import stability

    shipped = load_scenario("panda_reach").build_lane_configs()["intent_robust"].assist
    verdict = {}
    for name, sets in (("shipped", []), ("K as given", ["assist.quiet_gain_ratio=1.0"])):
        sc = load_scenario("panda_reach", [*STIFF_DELAYED, *sets])
        lanes = run_scenario(sc, lanes=["fixed", "intent_robust"]).summary()["lanes"]
        verdict[name] = stability(lanes["intent_robust"], lanes["fixed"])["stable"]
    assert shipped.quiet_gain_ratio > 1.0
    assert verdict == {"shipped": True, "K as given": False}


@pytest.mark.parametrize("noise", [0.0, 0.35, 0.8])
def test_the_quiet_gain_follows_the_noise_measured_at_the_tare(noise: float) -> None:
    """The policy's running sums over the tare (Welford) agree with numpy's standard
    deviation of the force it measured there, and the share of K is the band's linear
    map of it, the largest over the axes: x ratio at or below lo, x 1 from hi."""
    from hri_core.lane import C_RP0
    from hri_core.rest_policy import N_RP, admittance_coefficient, quiet_gain

    sc = load_scenario("panda_reach", [f"sensor.noise_std={noise}", *STIFF_DELAYED[-1:]])
    lane = build_lanes(sc, 300, ["intent_robust"])["intent_robust"]
    x0 = np.array(lane.x0)
    a = lane.config.assist
    n_tare = round(a.tare_s / sc.dt)
    share, alp = [], []
    for k in range(300):
        lane.step(k * sc.dt, x0, k)
        share.append(quiet_gain(lane.cfg[C_RP0 : C_RP0 + N_RP], lane.osc))
        alp.append(admittance_coefficient(lane.cfg[C_RP0 : C_RP0 + N_RP], lane.osc))
    f = lane.rows[:n_tare, lane.layout.slices()["f_meas"]]
    sd = float(np.max(np.std(f, axis=0, ddof=1)))
    lo, hi = a.quiet_noise_band
    expected = 1.0 + (a.quiet_gain_ratio - 1.0) * min(max((hi - sd) / (hi - lo), 0.0), 1.0)
    assert share[: n_tare - 1] == [1.0] * (n_tare - 1)  # K as given during the tare
    assert share[-1] == pytest.approx(expected, rel=1e-9)
    assert all(s == share[-1] for s in share[n_tare:])  # measured once, then kept
    if noise == 0.0:
        assert share[-1] == a.quiet_gain_ratio
    if noise == 0.8:
        assert share[-1] == 1.0
    # the admittance's filter (AssistParams.noisy_admittance_cutoff_hz) on the same map:
    # its quiet corner before the tare is over, k = 1 - exp(-2π f dt) at either end
    assert a.noisy_admittance_cutoff_hz is not None
    k_quiet, k_noisy = (
        1.0 - math.exp(-2.0 * math.pi * fc * sc.dt)
        for fc in (a.admittance_cutoff_hz, a.noisy_admittance_cutoff_hz)
    )
    w = min(max((hi - sd) / (hi - lo), 0.0), 1.0)
    assert alp[: n_tare - 1] == [pytest.approx(k_quiet, rel=1e-12)] * (n_tare - 1)
    assert alp[-1] == pytest.approx(k_noisy + (k_quiet - k_noisy) * w, rel=1e-9)
    ends = {0.0: k_quiet, 0.8: k_noisy}
    if noise in ends:
        assert alp[-1] == pytest.approx(ends[noise], rel=1e-12)
    else:
        assert k_noisy < alp[-1] < k_quiet


VERY_DAMPED_DELAYED = [  # the corner of the Panda population's box: the stiffest, most
    # damped human (C_H/G_H = 0.2 s) with the largest reflex share, a light hand, an
    # ideal sensor
    "limb.G_H=[1500.0, 1500.0, 1500.0]",
    "limb.C_H=[300.0, 300.0, 300.0]",
    "limb.M_H=[0.0, 0.0, 0.0]",
    "limb.delay=0.05",
    "limb.delayed_fraction=0.4",
    "duration=5.0",
    "metrics.compare_model_based=false",
]


def test_the_noisy_admittance_filter_spares_a_quiet_sensor() -> None:
    """The Panda's admittance filter falls to 50 Hz only with a noisy sensor. Applied
    with this human's ideal sensor too (the corner of the population's box), the slower
    filter makes the robust lane chatter (measured: torque variation 3.18 times the fixed
    lane's, against 2.0 as shipped; docs/robust_intent.md, 5)."""
    from hri_core.metrics import stability

    shipped = load_scenario("panda_reach").build_lane_configs()["intent_robust"].assist
    assert shipped.noisy_admittance_cutoff_hz is not None
    everywhere = f"assist.admittance_cutoff_hz={shipped.noisy_admittance_cutoff_hz}"
    verdict = {}
    for name, sets in (("shipped", []), ("slow filter always", [everywhere])):
        sc = load_scenario("panda_reach", [*VERY_DAMPED_DELAYED, *sets])
        lanes = run_scenario(sc, lanes=["fixed", "intent_robust"]).summary()["lanes"]
        verdict[name] = stability(lanes["intent_robust"], lanes["fixed"])["stable"]
    assert shipped.noisy_admittance_cutoff_hz < shipped.admittance_cutoff_hz
    assert verdict == {"shipped": True, "slow filter always": False}


def test_the_force_guard_holds_a_very_damped_delayed_human() -> None:
    """With the velocity guard alone the robust lane diverges against this human: a
    20-25 Hz mode grows while the handle barely moves (below the velocity floor) until
    the torque saturates (measured: torque variation 317 times the fixed lane's; with
    the brake's lag and gains of before December 2026, 207 times at a 0.02 s delay,
    which now rings without diverging). The Panda's guard also reads the force above
    10 Hz, and the lane runs stably (2.0 times; docs/robust_intent.md, 3)."""
    from hri_core.metrics import stability

    shipped = load_scenario("panda_reach").build_lane_configs()["intent_robust"].assist
    verdict = {}
    for name, sets in (("shipped", []), ("velocity guard only", ["assist.force_band_hz=0"])):
        sc = load_scenario("panda_reach", [*VERY_DAMPED_DELAYED, *sets])
        lanes = run_scenario(sc, lanes=["fixed", "intent_robust"]).summary()["lanes"]
        verdict[name] = stability(lanes["intent_robust"], lanes["fixed"])
    assert shipped.force_band_hz > 0.0
    assert verdict["shipped"]["stable"], verdict["shipped"]
    assert verdict["velocity guard only"]["diverged"]


@pytest.mark.parametrize("noise", [0.0, 1.0])
def test_the_force_guard_does_not_fire_on_the_sensors_noise_or_a_reach(noise: float) -> None:
    """The nominal human reaching with up to 1 N of sensor noise (the populations'
    most): the force guard never lowers the assist, so the rest point moves exactly as
    with the force guard off."""
    sets = [f"sensor.noise_std={noise}", "sensor.seed=3", "metrics.compare_model_based=false"]
    x_d = {}
    for name, extra in (("on", []), ("off", ["assist.force_band_hz=0"])):
        sc = load_scenario("panda_reach", [*sets, "duration=4.0", *extra])
        res = run_scenario(sc, lanes=["intent_robust"])
        x_d[name] = res.lanes["intent_robust"]["x_d"]
    assert np.ptp(x_d["on"][:, 1]) > 0.1  # the reach moved the rest point
    np.testing.assert_array_equal(x_d["on"], x_d["off"])
