"""The robust policy's band damper (AssistParams; docs/robust_intent.md, 5): it never
adds energy whatever its engagement does, it renders its closed-form impedance, its ring
detector fires on a sustained 1.25-4 Hz oscillation and not on voluntary motion, and on
the shipped reflex-delay human it calms the ring the plain robust lane keeps."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hri_core.rbfnn import RbfParams
from hri_core.rest_policy import (
    N_STATE,
    AssistParams,
    band_damper_step,
    pack_rest_params,
    ring_detect,
)
from hri_core.run import run_scenario
from hri_core.scenario import Scenario, load_scenario, load_scenario_data, resolve_scenario_path

DT = 0.001  # [s]


@settings(max_examples=60, deadline=None)
@given(
    m_a=st.floats(0.05, 5.0),
    c_b=st.floats(0.1, 100.0),
    w_b=st.floats(0.5, 50.0),
    seed=st.integers(0, 2**31 - 1),
)
def test_band_damper_never_adds_energy(m_a: float, c_b: float, w_b: float, seed: int) -> None:
    """Passivity of the discrete step for any engagement e(t) in [0, 1]: the kinetic
    energy of the rest point and the floating mass, ½M_a v² + ½ e M_b u², never rises
    across a step (the push that changes v between steps is the port's work)."""
    rng = np.random.default_rng(seed)
    m_full = c_b / w_b
    v, u, e = 0.0, 0.0, 0.0
    for _ in range(400):
        v += rng.normal(0.0, 0.05)  # the port: a push on the rest point between steps
        e_new = float(np.clip(e + rng.choice([-0.3, 0.0, 0.05, 0.5]), 0.0, 1.0))
        before = 0.5 * m_a * v * v + 0.5 * e * m_full * u * u
        v, u = band_damper_step(c_b, m_full, e, e_new, m_a, DT, v, u)
        e = e_new
        after = 0.5 * m_a * v * v + 0.5 * e * m_full * u * u
        assert after <= before * (1 + 1e-12) + 1e-15


def test_band_damper_keeps_momentum_and_is_off_at_zero_engagement() -> None:
    v, u = band_damper_step(10.0, 2.0, 1.0, 1.0, 0.5, DT, 0.3, -0.1)
    assert 0.5 * v + 2.0 * u == pytest.approx(0.5 * 0.3 + 2.0 * -0.1, abs=1e-15)
    assert abs(v - u) < 0.4  # the relative velocity only decays
    assert band_damper_step(10.0, 2.0, 0.0, 0.0, 0.5, DT, 0.3, -0.1) == (0.3, 0.3)


@pytest.mark.parametrize("hz", [0.3, 1.0, 2.0, 5.0])
def test_band_damper_renders_its_closed_form_impedance(hz: float) -> None:
    """A sinusoidal force on a rest point of mass M_a with its own damper 1/β and the
    engaged band damper: the velocity's amplitude and phase match the admittance
    1/(M_a jω + 1/β + C_b jω/(jω + ω_b)) (a damper to a floating mass C_b/ω_b)."""
    m_a, inv_beta, c_b, w_b = 0.6, 2.0, 20.0, 2.0 * math.pi * 0.5
    w = 2.0 * math.pi * hz
    n = round(12.0 / DT)
    t = np.arange(n) * DT
    f = np.sin(w * t)
    v, u = 0.0, 0.0
    vs = np.empty(n)
    for k in range(n):
        v = (v + DT * f[k] / m_a) / (1.0 + DT * inv_beta / m_a)  # the rest point's own step
        v, u = band_damper_step(c_b, c_b / w_b, 1.0, 1.0, m_a, DT, v, u)
        vs[k] = v
    tail = t > 8.0  # past the transient (slowest pole ~1.2 rad/s)
    A = np.c_[np.sin(w * t[tail]), np.cos(w * t[tail]), np.ones(tail.sum())]
    a, b, _ = np.linalg.lstsq(A, vs[tail], rcond=None)[0]
    measured = complex(a, b)  # v = Im(Y e^{jωt}) for f = sin ωt: Y = a + jb
    s = 1j * w
    Y = 1.0 / (m_a * s + inv_beta + c_b * s / (s + w_b))
    assert abs(measured - Y) <= 0.02 * abs(Y)


def _detector(xd: np.ndarray, **kw: float) -> np.ndarray:
    """Feed the ring detector the handle velocity ``xd`` [m/s]; whether it fires, per step."""
    assist = AssistParams(band_damping_ratio=0.66, **kw)  # type: ignore[arg-type]
    rp = pack_rest_params(RbfParams(), assist, DT)
    state = np.zeros((N_STATE, 1))
    return np.array([ring_detect(rp, state, 0, float(x), DT) for x in xd])


def test_ring_detector_fires_on_a_ring_and_not_on_voluntary_motion() -> None:
    t = np.arange(0, 6.0, DT)
    ring = 0.05 * np.sin(2 * math.pi * 2.0 * t)  # 2 Hz, 4 mm: a reflex ring
    fired = _detector(ring)
    assert fired.any() and np.argmax(fired) * DT < 1.0  # within a period or two
    assert fired[t > 2.0].mean() > 0.95  # and it keeps firing while the ring lasts
    # a 1 s min-jerk reach of 0.2 m (peak 0.375 m/s), a hold, and its return
    s = np.clip(t - 1.0, 0.0, 1.0)
    reach = 0.2 * (30 * s**2 - 60 * s**3 + 30 * s**4) * (t < 2.0)
    reach -= np.roll(reach, round(2.5 / DT))
    assert not _detector(reach).any()
    slow = 0.1 * np.sin(2 * math.pi * 0.5 * t)  # a 0.5 Hz sinusoid: below the band
    assert not _detector(slow).any()
    fast = 0.05 * np.sin(2 * math.pi * 10.0 * t)  # 10 Hz tremor: above it
    assert not _detector(fast).any()
    assert not _detector(0.005 * np.sin(2 * math.pi * 2.0 * t)).any()  # below ring_speed


def test_band_damper_params_are_validated() -> None:
    for bad in (
        {"band_damping_ratio": -0.1},
        {"band_damping_hz": 0.0},
        {"band_attack_time": 0.0},
        {"band_release_time": float("nan")},
        {"ring_speed": -0.01},
        {"ring_band_hz": (4.0, 1.25)},
        {"ring_reversals": 0},
        {"ring_highpass_hz": 0.0},
    ):
        key = next(iter(bad))
        with pytest.raises(Exception, match=f"assist.{key}"):
            AssistParams(**bad)  # type: ignore[arg-type]


def test_band_damper_calms_the_reflex_ring_and_off_it_is_the_plain_lane() -> None:
    """panda_reflex_delay: the plain robust lane rings at the holds; with the band damper
    the hold speed falls several-fold and the peak force with it. With a ratio of 0 the
    lane is intent_robust exactly."""
    path = resolve_scenario_path("panda_reflex_delay")
    data = load_scenario_data(path)
    data["metrics"] = {**data.get("metrics", {}), "compare_model_based": False}
    data["lanes"]["band_off"] = {  # intent_robust's own settings, the damper at 0
        "rest": "intent_robust",
        "set": {**data["lanes"]["intent_robust"].get("set", {}), "assist.band_damping_ratio": 0.0},
    }
    sc = Scenario.from_dict(data, path.parent)
    lanes = run_scenario(sc, lanes=["fixed", "intent_robust", "intent_robust_band", "band_off"])
    m = lanes.summary()["lanes"]
    plain, band = m["intent_robust"], m["intent_robust_band"]
    assert plain["hold_speed_rms"] > 0.05  # [m/s] the ring the damper is for
    assert band["hold_speed_rms"] < 0.2 * plain["hold_speed_rms"]
    assert band["peak_abs_force"] < plain["peak_abs_force"]
    assert band["peak_abs_force"] < 0.5 * m["fixed"]["peak_abs_force"]  # still assists
    np.testing.assert_array_equal(lanes.lanes["band_off"]["x"], lanes.lanes["intent_robust"]["x"])
    assert (
        load_scenario("panda_reflex_delay")
        .build_lane_configs()["intent_robust"]
        .assist.band_damping_ratio
        == 0.0
    )  # off unless a lane asks for it
