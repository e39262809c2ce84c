"""Regression on a small fixed population (issue #11): the first 20 subjects of each
shipped population (wrist and Panda, every behaviour), all three lanes. The robust lane
must run stably for every one of them (no safety flag but the workspace clamp, no
chatter) with median peak-force and work ratios to the fixed lane of at most 0.15."""

from __future__ import annotations

import numpy as np
import pytest

from hri_core.metrics import stability
from hri_core.population import load_population
from hri_core.run import run_scenario

from .helpers import REPO

N_SUBJECTS = 20


@pytest.mark.slow
@pytest.mark.parametrize("name", ["wrist", "panda"])
def test_robust_lane_on_a_small_population(name: str) -> None:
    pop = load_population(REPO / "populations" / f"{name}.toml")
    peak, work, unstable = [], [], []
    for subj in pop.sample(N_SUBJECTS):
        lanes = run_scenario(subj.scenario(), lanes=["fixed", "intent_robust"]).summary()["lanes"]
        fixed, rob = lanes["fixed"], lanes["intent_robust"]
        st = stability(rob, fixed)
        if not st["stable"]:
            unstable.append((subj.id, subj.behaviour, st))
        peak.append(rob["peak_abs_force"] / fixed["peak_abs_force"])
        work.append(rob["human_work"] / fixed["human_work"])
    assert not unstable, unstable
    assert np.median(peak) <= 0.15, sorted(peak)
    assert np.median(work) <= 0.15, sorted(work)
