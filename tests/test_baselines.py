"""Honest baselines (issue #15): the variable-admittance lane, the trade-off metrics
(steadiness, precision, smoothness) and the paper's time-varying table."""

from __future__ import annotations

import importlib.util
import math
import runpy
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy import signal

from hri_core.errors import ConfigError
from hri_core.metrics import jerk_metrics, target_precision, tremor_transmission
from hri_core.rest_policy import RestParams, VariableAdmittanceParams, va_damping
from hri_core.run import run_scenario
from hri_core.scenario import SCENARIO_DIR, Scenario, load_scenario, load_scenario_data
from hri_core.study.engines import InlineEngine
from hri_core.study.results import read_table
from hri_core.study.runner import run_study
from hri_core.study.spec import load_study

REPO = Path(__file__).resolve().parent.parent

VA = "rest_params.variable_admittance"


# -- variable admittance ------------------------------------------------------------------
def test_variable_admittance_with_zero_gains_is_the_fixed_lane() -> None:
    """α_a = α_d = 0: the damping never leaves C_d, and the lane's torques, motion and
    force are the fixed-rest lane's, step for step."""
    sc = load_scenario(
        "paper_time_varying",
        [f"{VA}.accel_gain=0.0", f"{VA}.decel_gain=0.0", "duration=4.0"],
    )
    res = run_scenario(sc, lanes=["fixed", "variable_admittance"])
    fixed, va = res.lanes["fixed"], res.lanes["variable_admittance"]
    for col in ("tau", "x", "xd", "f"):
        np.testing.assert_array_equal(va[col], fixed[col])


@pytest.mark.parametrize("v", [0.3, -0.3])
def test_damping_schedule_has_the_papers_sign(v: float) -> None:
    """Lower damping while the speed grows (the human accelerates), higher while it falls
    (they decelerate), nominal at constant speed or at rest; within the bounds."""
    c0, ka, kd, lo, hi = 0.8, 1.5, 1.0, 0.1, 2.0
    speeding_up = math.copysign(0.2, v)  # acceleration along the motion [rad/s²]
    assert va_damping(c0, ka, kd, lo, hi, v, speeding_up) == pytest.approx(c0 - ka * 0.2)
    assert va_damping(c0, ka, kd, lo, hi, v, -speeding_up) == pytest.approx(c0 + kd * 0.2)
    assert va_damping(c0, ka, kd, lo, hi, v, 0.0) == c0
    assert va_damping(c0, ka, kd, lo, hi, 0.0, 0.5) == c0
    assert va_damping(c0, ka, kd, lo, hi, v, 100 * speeding_up) == pytest.approx(lo * c0)
    assert va_damping(c0, ka, kd, lo, hi, v, -100 * speeding_up) == pytest.approx(hi * c0)
    assert va_damping(c0, 0.0, 0.0, lo, hi, v, speeding_up) == c0


def test_variable_admittance_lane_eases_the_reach() -> None:
    """On the paper's reach, lowering the damping while the human speeds up takes less of
    their work than the fixed lane at the same nominal damping, and the lane is stable."""
    sc = load_scenario("paper_time_varying", ["duration=4.0"])
    s = run_scenario(sc, lanes=["fixed", "variable_admittance"]).summary()["lanes"]
    assert s["variable_admittance"]["human_work"] < 0.8 * s["fixed"]["human_work"]
    assert s["variable_admittance"]["stability"]["stable"]


def test_variable_admittance_parameters_are_checked() -> None:
    with pytest.raises(ConfigError) as e:
        VariableAdmittanceParams(accel_gain=-1.0)
    assert e.value.key == f"{VA}.accel_gain"
    with pytest.raises(ConfigError) as e:
        RestParams.from_tables({"variable_admittance": {"acel_gain": 1.0}})
    assert e.value.key == f"{VA}.acel_gain"
    with pytest.raises(ConfigError) as e:
        RestParams.from_tables({"no_such_policy": {}})
    assert e.value.key == "rest_params.no_such_policy"
    # the shipped baselines are pure admittances whatever G_d the other lanes use...
    configs = load_scenario("paper_time_varying", ["impedance.G_d=[0.01]"]).build_lane_configs()
    assert configs["fixed"].impedance.G_d == (0.01,)
    assert configs["variable_admittance"].impedance.G_d == (0.0,)
    assert configs["fixed_low"].impedance.G_d == (0.0,)
    # ...and a variable-admittance lane given a spring to its rest position is refused
    data = load_scenario_data(SCENARIO_DIR / "paper_time_varying.toml")
    data["lanes"]["variable_admittance"]["set"]["impedance.G_d"] = [0.01]
    with pytest.raises(ConfigError) as e:
        Scenario.from_dict(data, SCENARIO_DIR).build_lane_configs()
    assert "impedance.G_d: variable admittance" in str(e.value)


# -- steadiness: tremor transmission against the closed form --------------------------------
@pytest.mark.parametrize(("freq", "C_d"), [(8.0, 0.8), (10.0, 0.2), (12.0, 0.05)])
def test_tremor_transmission_matches_a_linear_admittances_frequency_response(
    freq: float, C_d: float
) -> None:
    """A linear admittance M_d ẍ + C_d ẋ = f held by the limb (9), f = G_H (x_Hd - x) -
    C_H ẋ, driven by a reach plus a tremor at ω: the metric equals
    |G_H / (G_H - M_d ω² + j (C_d + C_H) ω)| within 3 %."""
    M_d, G_H, C_H, dt = 0.01, 3.0, 0.15, 1e-3
    t = np.arange(0.0, 6.0, dt)
    s = np.clip((t - 1.0) / 2.0, 0.0, 1.0)
    reach = 0.6 * (10 * s**3 - 15 * s**4 + 6 * s**5)  # min-jerk, no content at 8-12 Hz
    x_Hd = reach + 0.005 * np.sin(2 * np.pi * freq * t)
    sys = signal.lti([G_H], [M_d, C_d + C_H, G_H])
    _, x, _ = signal.lsim(sys, x_Hd, t)
    w = 2 * np.pi * freq
    expected = abs(G_H / complex(G_H - M_d * w * w, (C_d + C_H) * w))
    got = tremor_transmission(t, x[:, None], x_Hd[:, None])
    assert got == pytest.approx(expected, rel=0.03)


def test_no_tremor_gives_no_steadiness_figure() -> None:
    t = np.arange(0.0, 3.0, 1e-3)
    x = np.sin(t)[:, None]
    assert tremor_transmission(t, x, x) is None


# -- precision and smoothness ----------------------------------------------------------------
def test_overshoot_and_settling_error_of_a_known_step_response() -> None:
    """A second-order step response (ζ = 0.3, ω_n = 10 rad/s) toward 0.5: overshoot
    0.5·exp(-πζ/√(1-ζ²)) (the textbook formula); it settles on the target."""
    zeta, wn = 0.3, 10.0
    t = np.arange(0.0, 4.0, 1e-3)
    _, y, _ = signal.lsim(signal.lti([wn * wn], [1.0, 2 * zeta * wn, wn * wn]), 0.5 * (t >= 1), t)
    over, settle = target_precision(t, y[:, None], [(1.0, (0.5,))])
    assert over[0] == pytest.approx(0.5 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)), 0.01)
    assert settle[0] < 1e-4
    # settling 10 % short of the target: the gap is the settling error
    over, settle = target_precision(t, 0.9 * y[:, None], [(1.0, (0.5,))])
    assert settle[0] == pytest.approx(0.05, rel=0.01)


def test_jerk_of_a_minimum_jerk_reach_is_lower_than_a_shaky_one() -> None:
    t = np.arange(0.0, 3.0, 1e-3)
    s = np.clip(t / 2.0, 0, 1)
    v = (0.6 / 2.0) * (30 * s**2 - 60 * s**3 + 30 * s**4)
    a = np.gradient(v, t)
    shaky = a + 0.5 * np.sin(2 * np.pi * 10 * t)
    rms0, ldlj0 = jerk_metrics(t, v[:, None], a[:, None])
    rms1, ldlj1 = jerk_metrics(t, v[:, None], shaky[:, None])
    assert rms1 > 10 * rms0
    assert ldlj0 is not None and ldlj1 is not None and ldlj1 < ldlj0


# -- the trade-off metrics are in every summary ---------------------------------------------
def test_summary_reports_the_trade_off_metrics_for_every_lane() -> None:
    sc = load_scenario(
        "paper_time_varying",
        ["duration=4.0", "intention.tremor={amplitude=[0.005], frequency_hz=10.0}"],
    )
    lanes = run_scenario(sc, lanes=["fixed", "fixed_low"]).summary()["lanes"]
    for m in lanes.values():
        for key in ("tremor_transmission", "overshoot", "settling_error", "rms_jerk"):
            assert isinstance(m[key], float), key
        assert set(m["stability"]) >= {"stable", "chatter", "diverged"}
    # less damping lets more tremor through
    assert lanes["fixed_low"]["tremor_transmission"] > lanes["fixed"]["tremor_transmission"]


# -- the issue's table -----------------------------------------------------------------------
ISSUE_TABLE = {0.8: (0.427, 0.015), 0.2: (0.121, 0.014), 0.05: (0.033, 0.011)}


@pytest.mark.parametrize("C_d", sorted(ISSUE_TABLE))
def test_reproduces_the_issues_table_within_ten_percent(C_d: float) -> None:
    """paper_time_varying with C_d set on both lanes: the fixed and intent peaks of
    issue #15's table within 10 % (studies/paper_table.toml runs the same)."""
    sc = load_scenario("paper_time_varying", [f"impedance.C_d=[{C_d}]"])
    s = run_scenario(sc, lanes=["fixed", "intent"]).summary()["lanes"]
    fixed, intent = ISSUE_TABLE[C_d]
    assert s["fixed"]["peak_abs_force"] == pytest.approx(fixed, rel=0.10)
    assert s["intent"]["peak_abs_force"] == pytest.approx(intent, rel=0.10)


# -- the Pareto studies: CI smoke and the chart's point builder ------------------------------
def test_ci_pareto_study_tables_the_trade_off(tmp_path: Path) -> None:
    """The small variant of the Pareto studies runs, its table has the trade-off columns
    for every lane, and benchmarks/pareto.py turns it into one point per lane and setting."""
    study = load_study(REPO / "studies" / "ci_pareto.toml")
    res = run_study(study, tmp_path / "ci", InlineEngine())
    assert res.errors == 0
    rows = read_table(tmp_path / "ci").to_pylist()
    assert {r["lane"] for r in rows} == {"fixed", "variable_admittance", "intent_robust"}
    for r in rows:
        assert isinstance(r["tremor_transmission"], float)
        assert isinstance(r["precision_error"], float)
        assert isinstance(r["stable"], bool)
    html = (tmp_path / "ci" / "report.html").read_text()
    assert "tremor transmission (steadiness)" in html
    pareto = _load_benchmark("pareto")
    points = pareto.settings(tmp_path / "ci", ("variable_admittance", "intent_robust"))
    assert len(points) == 4  # 2 lanes x 2 damping values, medians over the 2 subjects
    assert all(p["runs"] == 2 and p["steadiness"] is not None for p in points)


def test_custom_rest_policy_example_runs_through_the_public_api() -> None:
    """examples/02_custom_rest_policy.py: the drifting rest point takes less of the
    human's work than the fixed rest point it replaces."""
    ex = runpy.run_path(str(REPO / "examples" / "02_custom_rest_policy.py"))
    drift = ex["run_drift"]("paper_time_varying", ex["DriftParams"](tau=0.5), 4.0)
    sc = load_scenario("paper_time_varying", ["duration=4.0"])
    fixed = run_scenario(sc, lanes=["fixed"]).summary()["lanes"]["fixed"]
    assert drift["human_work"] < 0.9 * fixed["human_work"]


def _load_benchmark(name: str) -> Any:
    spec = importlib.util.spec_from_file_location(name, REPO / "benchmarks" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
