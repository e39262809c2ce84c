"""Plants built once per process and handed out again for every run (studies).

Building a plant loads its model: the Panda's URDF goes through MuJoCo and pinocchio
(~17 ms, measured), the wrist's generated URDF too (~1.6 ms). A study runs thousands of
scenarios that differ only in the human, the controller or the estimator, so a worker
keeps one plant per (plant spec, lane slot) and a lane puts it back at rest with
:meth:`~hri_core.lane.Lane.reset` (``mj_resetData``: time, state, controls, warnings).
"""

from __future__ import annotations

import json
from typing import Any

from .base import Plant


class PlantCache:
    """``plant(sc, slot)``: the cached plant of scenario ``sc``'s plant section for lane
    slot ``slot`` (lanes stepped together need plants of their own), built on first use.
    Not thread-safe: one cache per worker process."""

    def __init__(self) -> None:
        self._plants: dict[tuple[str, int], Plant] = {}
        self.built = 0  # plants built so far (the rest were reused)

    @staticmethod
    def key(sc: Any) -> str:
        """What the plant's construction depends on (``Scenario.plant_spec``: not the
        start posture, which ``reset`` sets)."""
        kind, kwargs = sc.plant_spec()
        return json.dumps([kind, kwargs], sort_keys=True)

    def plant(self, sc: Any, slot: int) -> Plant:
        k = (self.key(sc), slot)
        p = self._plants.get(k)
        if p is None:
            p = sc.make_plant()
            self._plants[k] = p
            self.built += 1
        return p

    def __len__(self) -> int:
        return len(self._plants)
