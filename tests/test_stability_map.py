"""The stability map's damping rows (benchmarks/stability_map.py): the populations' range
of C_H/G_H exactly, and rows below it at the same spacing (the map itself is a
benchmark)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.helpers import load_benchmark

smap = load_benchmark("stability_map")


@pytest.mark.parametrize("robot", list(smap.ROBOTS))
def test_the_box_is_the_populations_damping_range(robot: str) -> None:
    assert smap.box_damping(robot) == (0.02, 0.2)  # populations/<robot>.toml


@pytest.mark.parametrize(("cells", "below"), [(8, 4), (5, 0), (3, 2)])
def test_damping_rows_keep_the_box_and_extend_below_it(cells: int, below: int) -> None:
    box = (0.02, 0.2)
    rows = smap.damping_rows(box, cells, below)
    assert rows.size == cells + below
    assert np.all(np.diff(rows) > 0)
    np.testing.assert_allclose(rows[below:], np.geomspace(*box, cells))
    np.testing.assert_allclose(np.diff(np.log(rows)), np.log(10.0) / (cells - 1))
    assert [smap.in_box(box, r) for r in rows] == [False] * below + [True] * cells
    assert not smap.in_box(box, 0.21)
