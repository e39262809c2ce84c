"""Figure text (issue #14, item 9): the wrist's force axis reads as a torque, and the
position figure says what x̂_Hd is and where it ended against the target."""

from __future__ import annotations

from hri_core.plots import estimate_caption, force_label
from hri_core.run import run_scenario
from hri_core.scenario import load_scenario

from .helpers import SCENARIOS


def test_force_axis_labels() -> None:
    assert force_label("N·m", "angle", 1) == "torque f [N·m]"
    assert force_label("N", "y", 3) == "f_y [N]"


def test_caption_explains_the_collapsed_network_with_the_run_s_own_numbers() -> None:
    sc = load_scenario(SCENARIOS / "paper_point_to_point.toml")
    run = run_scenario(sc)
    note = estimate_caption(run)
    x_hat = run.lanes["intent"]["x_hat"][-1, 0]
    x_Hd = run.lanes["intent"]["x_Hd"][-1, 0]
    assert abs(x_hat - x_Hd) > 0.03  # the offset the caption is there to explain
    assert f"x̂_Hd {x_hat:.3g} vs x_Hd {x_Hd:.3g} rad" in note
    assert "all μ_k = 0" in note and "force integrator" in note
    grid = run_scenario(load_scenario(SCENARIOS / "paper_time_varying_grid.toml", ["duration=1"]))
    assert "all μ_k = 0" not in estimate_caption(grid)  # spread centres: not collapsed
