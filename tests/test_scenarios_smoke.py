"""Every scenario in scenarios/ runs headless for a short duration through the CLI and
writes the documented outputs."""

from __future__ import annotations

import json
import math

import pytest

from app.cli import main

from .helpers import SCENARIOS

METRIC_KEYS = {
    "peak_abs_force",
    "rms_force",
    "human_work",
    "estimation_rmse",
    "tracking_rmse",
    "time_to_target_s",
    "impedance_error_rms",
}


@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.toml")), ids=lambda p: p.stem)
def test_scenario_smoke(path, tmp_path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "out"
    assert main(["run", str(path), "--duration", "0.4", "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"] == path.stem
    # every shipped scenario runs the paper's two lanes, the robust policy (issue #11)
    # and the baselines (issue #15), first and in that order; a scenario may add lanes
    assert list(summary["lanes"])[:5] == [
        "fixed",
        "intent",
        "intent_robust",
        "fixed_low",
        "variable_admittance",
    ]
    assert set(summary["ratios"]) >= {
        "peak_abs_force_intent_over_fixed",
        "peak_abs_force_intent_robust_over_fixed",
    }
    for name, m in summary["lanes"].items():
        assert METRIC_KEYS <= set(m), name
        for key in METRIC_KEYS - {"estimation_rmse", "time_to_target_s"}:
            assert math.isfinite(m[key]), (name, key)
        assert m["sim_warnings"] == 0
    assert summary["lanes"]["fixed"]["estimation_rmse"] is None
    assert summary["lanes"]["intent"]["estimation_rmse"] is not None
    header = (out / "telemetry.csv").read_text().splitlines()[0].split(",")
    assert "fixed.f_" + ("angle" if summary["meta"]["plant"] == "wrist" else "x") in header
    assert any(h.startswith("intent.x_hat") for h in header)
    for fig in ("position.png", "force.png", "inner_loop.png"):
        assert (out / fig).stat().st_size > 10_000
