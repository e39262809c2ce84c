"""The simulated human of issue #10 against closed forms: response delay, tremor, sensor
drift, the physical hand mass, populations (reproducible, within range, validated) and a
subject written out as a scenario."""

from __future__ import annotations

import numpy as np
import pytest

from hri_core.errors import ConfigError
from hri_core.intention import MinJerkSequence, Reach, Tremor
from hri_core.population import Population, load_population
from hri_core.run import build_lanes, run_scenario
from hri_core.scenario import load_scenario

from .helpers import REPO as ROOT

POPULATIONS = ROOT / "populations"


def _run_lane(overrides: list[str], lane: str = "fixed", T: float = 2.0) -> dict[str, np.ndarray]:
    sc = load_scenario("paper_time_varying", [*overrides, f"duration={T}"])
    steps = round(T / sc.dt)
    lanes = build_lanes(sc, steps, [lane])
    ln = lanes[lane]
    t = np.arange(steps) * sc.dt
    xhd = np.ascontiguousarray(sc.intention(tuple(ln.x0)).sample(t))
    for k in range(steps):
        ln.step(t[k], xhd[k], k)
    ln.finish()
    sl = ln.layout.slices()
    return {name: ln.rows[:, s] for name, s in sl.items()} | {"dt": np.array(sc.dt)}


def test_delay_shifts_the_force_by_exactly_the_delay() -> None:
    """With the whole response delayed (ρ = 1), f_limb(t) = f_0(t - d): the limb force
    equals G_H (x_Hd - x) - C_H ẋ evaluated d earlier, sample for sample."""
    d = 0.05
    r = _run_lane([f"limb.delay={d}", "limb.delayed_fraction=1.0"])
    n = round(d / float(r["dt"]))
    f0 = 3.0 * (r["x_Hd"][:, 0] - r["x"][:, 0]) - 0.15 * r["xd"][:, 0]
    np.testing.assert_allclose(r["f_limb"][n:, 0], f0[:-n], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(r["f_limb"][:n, 0], 0.0)  # nothing before the delay


def test_delayed_fraction_mixes_now_and_then() -> None:
    d, rho = 0.03, 0.4
    r = _run_lane([f"limb.delay={d}", f"limb.delayed_fraction={rho}"])
    n = round(d / float(r["dt"]))
    f0 = 3.0 * (r["x_Hd"][:, 0] - r["x"][:, 0]) - 0.15 * r["xd"][:, 0]
    want = (1 - rho) * f0[n:] + rho * f0[:-n]
    np.testing.assert_allclose(r["f_limb"][n:, 0], want, atol=1e-12)


def test_tremor_has_the_declared_frequency_and_amplitude() -> None:
    base = MinJerkSequence((0.0,), (Reach((0.5,), 1.0, 2.0),))
    tr = Tremor(base, (0.004,), 9.5)
    t = np.arange(0, 4.0, 1e-3)
    wave = tr.sample(t)[:, 0] - base.sample(t)[:, 0]
    spec = np.abs(np.fft.rfft(wave)) * 2 / t.size
    freqs = np.fft.rfftfreq(t.size, 1e-3)
    assert freqs[spec.argmax()] == pytest.approx(9.5, abs=0.25)
    assert np.max(np.abs(wave)) == pytest.approx(0.004, rel=1e-3)


def test_sensor_drift_has_the_declared_rate() -> None:
    """At rest the measured force is the bias drifting at drift_rate [N·m/s]."""
    rate = 0.02
    r = _run_lane(['intention.kind="hold"', f"sensor.drift_rate={rate}"], T=1.0)
    t = r["t"][:, 0]
    slope = np.polyfit(t[100:], r["f_meas"][100:, 0], 1)[0]
    assert slope == pytest.approx(rate, rel=0.05)


def test_sensor_preset_and_bad_preset() -> None:
    sc = load_scenario("panda_reach", ['sensor.preset="franka_estimate"'])
    cfg = sc.build_lane_configs()["fixed"]
    assert cfg.sensor.noise_std == 1.0 and cfg.sensor.cutoff_hz == 30.0
    with pytest.raises(ConfigError, match=r"sensor\.preset"):
        load_scenario("panda_reach", ['sensor.preset="nope"'])


def test_hand_mass_is_the_rigid_body_dynamics() -> None:
    """The wrist carrying a hand of inertia M_H under the same torque history accelerates
    as a wrist of inertia I + M_H, and the sensor reads f_limb - M_H ẍ."""
    M_H = 0.003
    r = _run_lane([f"limb.M_H=[{M_H}]"], T=2.0)
    np.testing.assert_allclose(
        r["f"][:-1, 0], r["f_limb"][:-1, 0] - M_H * r["xdd"][:-1, 0], atol=1e-12
    )
    # equivalent rigid body: the plant's own equation with inertia I + M_H
    from hri_core.plants.wrist import WristParams, WristPlant

    sc = load_scenario("paper_time_varying")
    w = sc.spec.plant.wrist.model_dump()
    plain = WristPlant(WristParams(dt=sc.dt, **{**w, "friction": 0.0, "damping": 0.0}))
    heavy = WristPlant(
        WristParams(dt=sc.dt, hand_inertia=M_H, **{**w, "friction": 0.0, "damping": 0.0})
    )
    I0 = plain.params.inertia_about_axis
    for p in (plain, heavy):
        p.reset()
        p.step(np.array([0.02]), np.array([0.01]))
    assert plain.handle_acceleration()[0] == pytest.approx(0.03 / I0, rel=1e-6)
    assert heavy.handle_acceleration()[0] == pytest.approx(0.03 / (I0 + M_H), rel=1e-6)


def test_panda_hand_mass_must_be_one_value() -> None:
    sc = load_scenario("panda_reach", ["limb.M_H=[1.0, 1.0, 0.5]"])
    with pytest.raises(ConfigError, match=r"limb\.M_H"):
        sc.build_lane_configs()["fixed"].limb.hand_mass  # noqa: B018


@pytest.mark.parametrize("name", ["wrist", "panda", "panda_motions", "panda_drag", "wrist_motions"])
def test_population_is_reproducible_and_in_range(name: str) -> None:
    pop = load_population(POPULATIONS / f"{name}.toml")
    a, b = pop.sample(60), load_population(POPULATIONS / f"{name}.toml").sample(60)
    assert [s.values for s in a] == [s.values for s in b]
    assert pop.subject(17).values == a[17].values  # independent of how many are drawn
    behaviours = {s.behaviour for s in pop.sample()}
    assert behaviours == {b.name for b in pop.spec.behaviours}
    for s in a:
        for key, d in {**pop.spec.params}.items():
            v = np.asarray(s.values[key], float)
            if d.times is None and d.lo is not None and d.hi is not None:
                assert np.all((v >= d.lo) & (v <= d.hi)), (key, v)
        ratio = np.asarray(s.values["limb.C_H"]) / np.asarray(s.values["limb.G_H"])
        assert np.all((ratio >= 0.02 - 1e-12) & (ratio <= 0.2 + 1e-12))


@pytest.mark.parametrize(
    ("patch", "key"),
    [
        ({"params": {"limb.G_HH": {"dist": "uniform", "lo": 1.0, "hi": 2.0}}}, "limb.G_HH"),
        ({"params": {"limb.G_H": {"dist": "uniform", "lo": 3.0, "hi": 2.0}}}, "params.limb.G_H"),
        ({"params": {"limb.G_H": {"dist": "gamma", "lo": 1.0, "hi": 2.0}}}, "params.limb.G_H"),
        ({"seeed": 3}, "seeed"),
    ],
)
def test_bad_population_file_names_the_key(patch: dict, key: str) -> None:  # type: ignore[type-arg]
    data = {"name": "p", "base": str(ROOT / "scenarios" / "paper_time_varying.toml"), **patch}
    with pytest.raises(ConfigError) as exc:
        Population.from_dict(data)
    msg = str(exc.value)
    assert "\n" not in msg and key in msg, msg


def test_humans_key_takes_another_files_params_under_its_own(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """``humans = "panda.toml"``: the Panda population's distributions, drawn with this
    file's seed and behaviours; a key of the file's own [params] replaces the other's;
    a missing file or a chain of humans files is a one-line error naming ``humans``."""
    motions = load_population(POPULATIONS / "panda_motions.toml")
    assert motions.spec.params == load_population(POPULATIONS / "panda.toml").spec.params
    base = str(ROOT / "scenarios" / "panda_reach.toml")
    (tmp_path / "own.toml").write_text(
        f'name = "own"\nbase = "{base}"\nhumans = "{POPULATIONS / "panda.toml"}"\n'
        '[params]\n"limb.M_H" = { dist = "constant", value = 0.25 }\n'
    )
    own = load_population(tmp_path / "own.toml")
    assert own.spec.params["limb.M_H"].value == 0.25
    assert own.spec.params["limb.G_H"] == motions.spec.params["limb.G_H"]
    assert all(s.values["limb.M_H"] == [0.25] * 3 for s in own.sample(5))
    # own.toml takes its humans from panda.toml itself: a chain
    for humans, match in (("nowhere.toml", "cannot read"), ("own.toml", "another file")):
        (tmp_path / "bad.toml").write_text(f'name = "bad"\nbase = "{base}"\nhumans = "{humans}"\n')
        with pytest.raises(ConfigError, match=match) as exc:
            load_population(tmp_path / "bad.toml")
        assert exc.value.key == "humans" and "\n" not in str(exc.value)


def test_subject_as_scenario_reruns_to_the_same_metrics(tmp_path) -> None:  # type: ignore[no-untyped-def]
    pop = load_population(POPULATIONS / "wrist.toml")
    subj = pop.subject(3)
    path = tmp_path / f"{subj.id}.toml"
    path.write_text(subj.to_toml())
    a = run_scenario(subj.scenario(), duration=1.5).summary()["lanes"]
    b = run_scenario(load_scenario(path), duration=1.5).summary()["lanes"]
    for lane in a:
        for k in ("peak_abs_force", "human_work", "tau_total_variation_per_s"):
            assert a[lane][k] == b[lane][k], (lane, k)


def test_sensor_noise_is_there_from_the_first_step_and_repeats_after_a_reset() -> None:
    """The sensor's noise is drawn in blocks; the first block is drawn at the first step
    (an empty start block once left every run's first 4.1 s noise-free), and a lane's
    reset replays the same noise."""
    sets = ["sensor.noise_std=0.5", "sensor.cutoff_hz=0.0", "sensor.seed=7", "duration=6.0"]
    sc = load_scenario("panda_reach", sets)
    tel = run_scenario(sc, lanes=["fixed"]).lanes["fixed"]
    err = tel["f_meas"] - tel["f"]
    early = err[50:4000].std(axis=0)  # [N] before the second block
    late = err[4200:].std(axis=0)
    assert np.all(early > 0.4) and np.all(np.abs(early / late - 1.0) < 0.2), (early, late)
    lane = build_lanes(sc, 300, ["fixed"])["fixed"]
    x0 = np.asarray(lane.x0, float)
    seen = []
    for _ in range(2):  # the same 0.3 s, before and after a reset
        lane.reset()
        rows = []
        for k in range(300):
            lane.step(k * sc.dt, x0, k)
            rows.append(lane.f_sens.copy())
        seen.append(np.array(rows))
    np.testing.assert_array_equal(seen[0], seen[1])
    assert seen[0].std() > 0.1


@pytest.mark.parametrize("name", ["panda_motions", "panda_drag", "wrist_motions"])
def test_every_subject_of_the_motion_populations_is_a_valid_scenario(name: str) -> None:
    """Drawn starts, durations and targets make valid intentions for every subject (the
    drag sessions' six reaches in order of their starts, each start inside its run)."""
    pop = load_population(POPULATIONS / f"{name}.toml")
    for s in pop.sample():
        sc = s.scenario()
        starts = [r.start for r in sc.spec.intention.reaches]
        assert starts == sorted(starts), (s.id, starts)
        assert all(t < sc.duration for t in starts), (s.id, starts)
