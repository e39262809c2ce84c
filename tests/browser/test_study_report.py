"""A study's report.html in headless Chromium with the network cut off: every request
that is not the file itself is aborted, and the plots still render.

Screenshots land in test-artifacts/ (study_report.png, study_report_map.png)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hri_core.study.engines import InlineEngine
from hri_core.study.runner import run_study
from hri_core.study.spec import load_study

REPO = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.browser


def _colours(png: Path) -> int:
    from PIL import Image

    img = np.asarray(Image.open(png).convert("RGB"))
    return len(np.unique(img.reshape(-1, 3), axis=0))


def test_report_renders_offline(new_page: Any, artifacts: Path, tmp_path: Path) -> None:
    study = load_study(REPO / "studies" / "ci_wrist_grid.toml")
    res = run_study(study, tmp_path / "study", InlineEngine())
    assert res.report is not None
    page = new_page(1200, 900)
    requested: list[str] = []

    def gate(route: Any) -> None:
        url = route.request.url
        if url.startswith("file://"):
            route.continue_()
        else:
            requested.append(url)
            route.abort()

    page.route("**/*", gate)
    page.goto(res.report.as_uri())
    assert requested == []  # it asked for nothing beyond itself
    figures = page.locator("figure svg")
    assert figures.count() == 2  # ratio distributions and the G_H × C_H map
    for i in range(2):
        box = figures.nth(i).bounding_box()
        assert box is not None and box["width"] > 300 and box["height"] > 150
        assert figures.nth(i).locator("path").count() > 20  # drawn, not an empty frame
    page.screenshot(path=str(artifacts / "study_report.png"), full_page=True)
    shot = artifacts / "study_report_map.png"
    page.locator("#fig-map").screenshot(path=str(shot))
    assert _colours(shot) > 30  # the colour map, the hatching, the labels
    worst = page.locator("h2#worst + p + table tr")
    assert worst.count() >= 2  # a header and at least one run
    assert "hri run " in worst.nth(1).inner_text()
    page.close()
