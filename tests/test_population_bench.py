"""The population bench's breakdown by a drawn value (``--by``): bins, medians and the
messages for a key or edges it cannot use."""

from __future__ import annotations

import subprocess
import sys
from typing import Any

import numpy as np
import pytest

from .helpers import REPO, load_benchmark

bench = load_benchmark("bench_population")


def _row(i: int, values: dict[str, Any], peak: float, stable: bool = True) -> dict[str, Any]:
    lane = {"stable": stable, "peak_ratio": peak, "work_ratio": peak / 2, "hold_speed": None}
    fixed = {"stable": True, "peak_ratio": 1.0, "work_ratio": 1.0, "hold_speed": None}
    return {"index": i, "id": f"p-{i:05d}", "behaviour": "reach", "values": values,
            "fixed": fixed, "robust": lane}  # fmt: skip


def test_quartiles_split_the_subjects_by_rank_and_take_each_bins_medians() -> None:
    # noise 0.0 .. 0.7 N; the peak ratio rises with it; subject 5 is unstable
    rows = [
        _row(i, {"sensor.noise_std": i / 10}, peak=0.1 + 0.05 * i, stable=i != 5) for i in range(8)
    ]
    rows.append(_row(8, {"limb.M_H": 1.0}, peak=9.0))  # no noise drawn: left out
    bins = bench.summarise_by(rows, "robust", "sensor.noise_std")
    assert [b["n"] for b in bins] == [2, 2, 2, 2]
    assert [(b["lo"], b["hi"]) for b in bins] == [(0.0, 0.1), (0.2, 0.3), (0.4, 0.5), (0.6, 0.7)]
    for k, b in enumerate(bins):
        want = np.median([0.1 + 0.05 * (2 * k), 0.1 + 0.05 * (2 * k + 1)])
        assert b["peak_ratio_median"] == pytest.approx(want)
        assert b["work_ratio_median"] == pytest.approx(want / 2)
    assert [b["pass_rate"] for b in bins] == [1.0, 1.0, 0.5, 1.0]


def test_edges_give_half_open_bins_closed_at_the_last_edge_and_average_per_axis_values() -> None:
    rows = [
        _row(0, {"limb.M_H": [0.0, 0.0, 0.0]}, peak=0.1),
        _row(1, {"limb.M_H": [0.2, 0.4, 0.6]}, peak=0.2),  # mean 0.4
        _row(2, {"limb.M_H": [0.5, 0.5, 0.5]}, peak=0.3),  # on an edge: the upper bin
        _row(3, {"limb.M_H": [1.5, 1.5, 1.5]}, peak=0.4),  # on the last edge: included
    ]
    bins = bench.summarise_by(rows, "robust", "limb.M_H", [0.0, 0.5, 1.0, 1.5])
    assert [b["n"] for b in bins] == [2, 1, 1]
    assert bins[0]["peak_ratio_median"] == pytest.approx(0.15)
    assert bins[1]["peak_ratio_median"] == 0.3 and bins[2]["peak_ratio_median"] == 0.4
    empty = bench.summarise_by(rows, "robust", "limb.M_H", [2.0, 3.0])
    assert empty == [{"key": "limb.M_H", "lo": 2.0, "hi": 3.0, "n": 0}]


def test_a_key_no_subject_drew_names_the_keys_they_did() -> None:
    rows = [_row(0, {"limb.M_H": 1.0, "sensor.noise_std": 0.2}, peak=0.1)]
    with pytest.raises(ValueError, match=r"'limb\.X'.*limb\.M_H, sensor\.noise_std"):
        bench.summarise_by(rows, "robust", "limb.X")


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("limb.M_H=0,a", "edges must be numbers"),
        ("limb.M_H=1,0.5", "each above the last"),
        ("limb.M_H=0.5", "at least two"),
        ("limb.M_H=0,nan", "finite"),
    ],
)
def test_bad_edges_are_refused(spec: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        bench._parse_by(spec)
    assert bench._parse_by("limb.M_H") == ("limb.M_H", None)
    assert bench._parse_by("limb.M_H=0,0.5,1") == ("limb.M_H", [0.0, 0.5, 1.0])


def test_the_command_refuses_an_undrawn_key_before_it_runs_a_subject() -> None:
    cmd = [sys.executable, str(REPO / "benchmarks" / "bench_population.py")]
    cmd += [str(REPO / "populations" / "wrist.toml"), "--by", "limb.X_H"]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert "--by limb.X_H: the population draws no such key" in p.stderr
    assert "sensor.noise_std" in p.stderr
    assert "subjects" not in p.stdout  # nothing ran


@pytest.mark.slow
def test_a_real_subjects_row_keeps_its_drawn_numbers() -> None:
    bench._init(
        str(REPO / "populations" / "panda.toml"),
        ["metrics.compare_model_based=false"],
        ["fixed", "intent_robust"],
    )
    row = bench.run_subject(0)
    assert set(bench.SUBJECT_KEYS) <= set(row)
    subj = bench.load_population(REPO / "populations" / "panda.toml").subject(0)
    assert row["values"]["sensor.noise_std"] == subj.values["sensor.noise_std"]
    assert row["values"]["limb.M_H"] == subj.values["limb.M_H"]
    assert all(bench._numbers(v) for v in row["values"].values())
    [b] = bench.summarise_by([row], "intent_robust", "sensor.noise_std")
    assert b["n"] == 1 and b["peak_ratio_median"] == row["intent_robust"]["peak_ratio"]
