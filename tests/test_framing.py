"""The 3D view's camera framing (app.framing): every framed point projects inside the
band of rows it is framed in, the framing is as close as that allows (a point touches
the fill margin), the camera sees the points' centre from the given direction and
projects it to the band's middle; the whole canvas's closed form and the band's search
agree. Properties over random point clouds, bands and canvases (hypothesis)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.framing import frame, project
from app.scene import (
    PORTRAIT_ASPECT,
    TOP_WINDOW,
    VIEW_DIRECTION,
    camera_for,
    frame_points,
    framed_points,
    view_rows,
)

FOV = math.radians(75.0)
H = 1000.0  # [px] canvas height for the projections


def _ndc(pts: np.ndarray, cam: tuple[np.ndarray, np.ndarray], aspect: float) -> np.ndarray:
    """Normalised canvas coordinates (x right, y up, -1..1) of world points."""
    px = project(pts, *cam, FOV, aspect * H, H)
    return np.column_stack([2.0 * px[:, 0] / (aspect * H) - 1.0, 1.0 - 2.0 * px[:, 1] / H])


@st.composite
def _bands(draw: st.DrawFn) -> tuple[float, float]:
    y0 = draw(st.floats(-1.0, 0.5))
    return (y0, draw(st.floats(y0 + 0.5, 1.0)))


@settings(max_examples=150, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    aspect=st.floats(0.2, 3.0),
    rows=_bands(),
    fill=st.floats(0.5, 1.0),
)
def test_framed_points_fit_the_band_and_one_touches_its_margin(
    seed: int, aspect: float, rows: tuple[float, float], fill: float
) -> None:
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-1.0, 1.0, (12, 3)) * rng.uniform(0.1, 2.0, 3)
    # a view from 0-40° above the horizon (ours: 19-21°), so no tilt passes the vertical
    azimuth, elevation = rng.uniform(0.0, 2 * math.pi), rng.uniform(0.0, math.radians(40.0))
    direction = np.array(
        [math.cos(azimuth) * math.cos(elevation), math.sin(azimuth) * math.cos(elevation),
         math.sin(elevation)]
    )  # fmt: skip
    cam = frame(pts, direction, FOV, aspect, fill=fill, rows=rows)
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    seen_from = (cam[0] - centre) / np.linalg.norm(cam[0] - centre)
    assert seen_from == pytest.approx(direction, abs=1e-9)
    n = _ndc(pts, cam, aspect)
    assert np.all(np.isfinite(n))
    cy, hy = (rows[0] + rows[1]) / 2, (rows[1] - rows[0]) / 2 * fill
    slack = np.maximum(np.abs(n[:, 0]) / fill, np.abs(n[:, 1] - cy) / hy)
    assert np.all(slack <= 1.0 + 1e-9)  # inside fill of the band
    behind = float(np.max((pts - centre) @ seen_from)) + 0.1  # the keep-in-front bound
    if np.linalg.norm(cam[0] - centre) > behind + 1e-6:  # else that bound set it
        assert float(np.max(slack)) == pytest.approx(1.0, abs=1e-6)
    assert _ndc(centre[None], cam, aspect)[0] == pytest.approx([0.0, cy], abs=1e-9)


@pytest.mark.parametrize("robot", ["panda", "wrist"])
@pytest.mark.parametrize("aspect", [0.3, 0.61, 1.2])
def test_the_search_for_a_band_agrees_with_the_closed_form_for_the_whole_canvas(
    robot: str, aspect: float
) -> None:
    """The whole height is framed in closed form; a band shifted by a hair is searched
    (bisection): the two give the same camera."""
    pts, d = frame_points(robot), np.array([1.4, -0.45, 0.5])
    whole = frame(pts, d, FOV, aspect)
    assert whole[1] == pytest.approx(0.5 * (pts.min(axis=0) + pts.max(axis=0)))
    searched = frame(pts, d, FOV, aspect, rows=(-1.0, 1.0 - 1e-9))
    assert np.concatenate(searched) == pytest.approx(np.concatenate(whole), abs=1e-6)
    with pytest.raises(ValueError, match="rows"):
        frame(pts, d, FOV, aspect, rows=(0.5, 0.2))
    # from nearly straight above, a top band's tilt would pass the vertical
    with pytest.raises(ValueError, match="cannot frame"):
        frame(pts, np.array([0.05, 0.0, 1.0]), FOV, aspect, rows=(0.2, 1.0))


@pytest.mark.parametrize("robot", ["panda", "wrist"])
@pytest.mark.parametrize("aspect", [0.25, 0.46, 0.53, 0.56, 0.59, 0.61, 0.75, 1.2, 1.8])
def test_portrait_canvases_frame_the_arms_above_vipers_phone_panel(
    robot: str, aspect: float
) -> None:
    """On a portrait canvas (a phone upright, where viser's panel covers the lower 60 %)
    both arms, their reach and their labels are framed in the top TOP_WINDOW; on others,
    in the whole canvas. The price is size: the scene is drawn at least 0.7 of the
    width a full-canvas framing gives it, and all of it on a narrow desktop canvas."""
    pts = framed_points(robot, aspect)
    assert len(pts) >= 8 and np.all(pts[:8] == frame_points(robot))  # the box and more
    n = _ndc(pts, camera_for(robot, FOV, aspect), aspect)
    assert np.all(np.abs(n) <= 1.0 + 1e-9)
    if aspect < PORTRAIT_ASPECT:
        assert view_rows(aspect) == pytest.approx((1.0 - 2.0 * TOP_WINDOW, 1.0))
        assert np.all(n[:, 1] >= 1.0 - 2.0 * TOP_WINDOW - 1e-9)  # above the panel
        full = _ndc(pts, frame(pts, np.array(VIEW_DIRECTION[robot]), FOV, aspect), aspect)
        width = np.ptp(n[:, 0]) / np.ptp(full[:, 0])
        print(robot, aspect, "width", width)
        assert width >= (0.999 if aspect <= 0.3 else 0.7), width
    else:
        assert view_rows(aspect) == (-1.0, 1.0)
