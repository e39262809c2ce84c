"""What a peak force is made of (docs/robust_intent.md, 5): ``metrics.lowpass_peak``
against the closed form of its filter, and the population bench's ``--peak-lowpass-hz``
on one real subject."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hri_core.metrics import lowpass_peak

from .helpers import REPO, load_benchmark

DT = 0.001  # [s]


@settings(max_examples=25, deadline=None)
@given(
    ratio=st.floats(0.3, 3.0),
    amplitude=st.floats(0.1, 10.0),
    phase=st.floats(0.0, 2 * np.pi),
)
def test_lowpass_peak_of_a_sinusoid_matches_the_filters_closed_form(
    ratio: float, amplitude: float, phase: float
) -> None:
    """A 2nd-order Butterworth run forward and back scales a sinusoid at f by
    |H(f)|² = 1/(1 + (f/f_c)⁴), without shifting it: half the amplitude at the cutoff."""
    fc = 5.0  # [Hz]
    f = ratio * fc
    t = np.arange(round(12.0 / DT)) * DT
    # in over 2 s and out over the last 2: a smoothstep envelope, slow beside f
    u = np.clip(np.minimum(t, t[-1] - t) / 2.0, 0.0, 1.0)
    env = u * u * (3.0 - 2.0 * u)
    y = np.stack([amplitude * env * np.sin(2 * np.pi * f * t + phase), np.zeros_like(t)], axis=1)
    want = amplitude / (1.0 + ratio**4)
    got = lowpass_peak(t, y, fc)
    assert got == pytest.approx(want, rel=0.03, abs=1e-3 * amplitude)


def test_lowpass_peak_keeps_a_slow_push_and_drops_white_noise() -> None:
    """A 1 N reach-like bump (2 s long) keeps its peak; 1 N of white noise at 1 kHz
    (raw peak ~4 N) adds only its part below 5 Hz, ~0.1 N RMS, also at the run's ends."""
    t = np.arange(9000) * DT
    bump = np.where((t > 2) & (t < 4), 0.5 * (1 - np.cos(np.pi * (t - 2))), 0.0)
    noise = np.random.default_rng(3).normal(0.0, 1.0, (t.size, 3))
    y = noise.copy()
    y[:, 1] += bump
    raw = float(np.linalg.norm(y, axis=1).max())
    assert raw > 3.5
    assert lowpass_peak(t, y, 5.0) == pytest.approx(1.0, abs=0.3)
    assert lowpass_peak(t, bump[:, None], 5.0) == pytest.approx(1.0, rel=0.01)


def test_lowpass_peak_rejects_a_cutoff_outside_the_band() -> None:
    t = np.arange(100) * DT
    y = np.ones((100, 1))
    for bad in (0.0, -1.0, 500.0, float("nan")):
        with pytest.raises(ValueError, match="cutoff_hz"):
            lowpass_peak(t, y, bad)


@pytest.mark.slow
def test_population_bench_reports_the_peaks_composition() -> None:
    bench = load_benchmark("bench_population")
    bench._init(
        str(REPO / "populations" / "panda.toml"),
        ["metrics.compare_model_based=false"],
        ["fixed", "intent_robust"],
        5.0,
    )
    row = bench.run_subject(3)
    for lane in ("fixed", "intent_robust"):
        r = row[lane]
        assert 0.0 < r["peak_lowpass"] <= 1.05 * r["peak"]  # (filter overshoot: a few %)
        assert r["rms_below"] > 0.0 and r["rms_above"] > 0.0
        assert isinstance(r["peak_in_hold"], bool)
    assert row["fixed"]["peak_lowpass_ratio"] == 1.0
    ratio = row["intent_robust"]["peak_lowpass"] / row["fixed"]["peak_lowpass"]
    assert row["intent_robust"]["peak_lowpass_ratio"] == ratio
    c = bench.summarise_composition([row], "intent_robust")
    assert c["peak_lowpass_ratio_median"] == ratio
    assert (
        c["raw_over_lowpass_median"]
        == row["intent_robust"]["peak"] / row["intent_robust"]["peak_lowpass"]
    )
