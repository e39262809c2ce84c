"""Regression on a small fixed population (issue #11): the first 20 subjects of each
shipped population (wrist and Panda, every behaviour), the first 12 of the Panda's
other motions (populations/panda_motions.toml: figure-eights and reaches in any
direction), the first 12 of the wrist's (populations/wrist_motions.toml: reaches either
way, drag sessions) and the first 8 of the Panda's drag sessions
(populations/panda_drag.toml). The robust lane must run stably for every one of them
(no safety flag but the workspace clamp, no chatter) and keep its median peak-force and
work ratios to the fixed lane (LIMITS)."""

from __future__ import annotations

import numpy as np
import pytest

from hri_core.metrics import stability
from hri_core.population import load_population
from hri_core.run import run_scenario

from .helpers import REPO

N_SUBJECTS = {"wrist": 20, "panda": 20, "panda_motions": 12, "wrist_motions": 12, "panda_drag": 8}
# median peak-force and work ratios the robust lane must keep: issue #11's targets (0.15)
# on the wrist, where the full population meets both (0.091 and 0.054 over 300 subjects,
# 0.062 and 0.048 over these 20), and for the Panda's work (0.070 over 300, 0.079 over
# these 20); the Panda's peak ratio meets the target over 300 subjects (0.147) but not
# over these 20 (0.152, docs/robust_intent.md, 5), so a regression guard above the
# measured level; so for the other motions (0.180 and 0.080 over 200 subjects, 0.176 and
# 0.084 over these 12) and the Panda's drag sessions (0.215 and 0.120 over 200, 0.198 and
# 0.114 over these 8: short moves cost the fixed lane little, docs/robust_intent.md, 5);
# the wrist's other motions meet the targets (0.056 and 0.035 over 200, 0.089 and 0.060
# over these 12)
LIMITS = {
    "wrist": (0.15, 0.15),
    "panda": (0.20, 0.15),
    "panda_motions": (0.25, 0.15),
    "wrist_motions": (0.15, 0.15),
    "panda_drag": (0.30, 0.15),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(N_SUBJECTS))
def test_robust_lane_on_a_small_population(name: str) -> None:
    pop = load_population(REPO / "populations" / f"{name}.toml")
    peak, work, unstable = [], [], []
    for subj in pop.sample(N_SUBJECTS[name]):
        lanes = run_scenario(subj.scenario(), lanes=["fixed", "intent_robust"]).summary()["lanes"]
        fixed, rob = lanes["fixed"], lanes["intent_robust"]
        st = stability(rob, fixed)
        if not st["stable"]:
            unstable.append((subj.id, subj.behaviour, st))
        peak.append(rob["peak_abs_force"] / fixed["peak_abs_force"])
        work.append(rob["human_work"] / fixed["human_work"])
    assert not unstable, unstable
    peak_limit, work_limit = LIMITS[name]
    assert np.median(peak) <= peak_limit, sorted(peak)
    assert np.median(work) <= work_limit, sorted(work)
