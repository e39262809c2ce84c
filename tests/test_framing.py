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
    PHONE_PANEL_TOP,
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
    # as close as that allows: a point touches the margin, or the keep-in-front bound
    # holds the camera (the nearest point 0.1 m in front along the tilted axis, measured
    # as D - e - b·t; or the camera 0.1 m from the centre when every point is behind it)
    if float(np.max(slack)) < 1.0 - 1e-6:
        axis = (cam[1] - cam[0]) / np.linalg.norm(cam[1] - cam[0])
        t = cy * math.tan(FOV / 2)
        depth = (pts - cam[0]) @ axis * math.sqrt(1.0 + t * t)
        dist = float(np.linalg.norm(cam[0] - centre))
        assert float(np.min(depth)) == pytest.approx(0.1, abs=1e-6) or dist == pytest.approx(0.1)
    assert _ndc(centre[None], cam, aspect)[0] == pytest.approx([0.0, cy], abs=1e-9)


def _searched(
    pts: np.ndarray, direction: np.ndarray, aspect: float, rows: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """The same framing found by bisection on the camera's distance, with the tilted
    camera built from look_at and measured with project() (not frame's closed form)."""
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    back = direction / np.linalg.norm(direction)
    right = np.cross([0.0, 0.0, 1.0], back)
    cam_up = np.cross(back, right / np.linalg.norm(right))
    cy, hy = (rows[0] + rows[1]) / 2, (rows[1] - rows[0]) / 2 * 0.9
    t = cy * math.tan(FOV / 2)

    def camera(dist: float) -> tuple[np.ndarray, np.ndarray]:
        return centre + back * dist, centre - cam_up * (t * dist)

    def fits(dist: float) -> bool:
        n = _ndc(pts, camera(dist), aspect)
        return bool(np.all(np.isfinite(n)) and np.all(np.abs(n[:, 0]) <= 0.9)
                    and np.all(np.abs(n[:, 1] - cy) <= hy))  # fmt: skip

    lo, hi = 0.5, 100.0
    assert not fits(lo) and fits(hi)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if fits(mid) else (mid, hi)
    return camera(hi)


@pytest.mark.parametrize("robot", ["panda", "wrist"])
@pytest.mark.parametrize("aspect", [0.3, 0.61, 1.2])
@pytest.mark.parametrize("rows", [(-1.0, 1.0), (0.16, 1.0), (-1.0, -0.3), (-0.5, 0.9)])
def test_the_closed_form_agrees_with_a_search(
    robot: str, aspect: float, rows: tuple[float, float]
) -> None:
    pts, d = frame_points(robot), np.array(VIEW_DIRECTION[robot])
    cam = frame(pts, d, FOV, aspect, rows=rows)
    assert np.concatenate(cam) == pytest.approx(
        np.concatenate(_searched(pts, d, aspect, rows)), abs=1e-6
    )
    if rows == (-1.0, 1.0):  # the whole canvas: the camera looks at the centre
        assert cam[1] == pytest.approx(0.5 * (pts.min(axis=0) + pts.max(axis=0)))


def test_bad_bands_tilts_and_points_behind_the_centre() -> None:
    pts, d = frame_points("panda"), np.array(VIEW_DIRECTION["panda"])
    with pytest.raises(ValueError, match="rows"):
        frame(pts, d, FOV, 1.2, rows=(0.5, 0.2))
    # from nearly straight above, a tilt toward a band above or below the middle would
    # pass the vertical and mirror the view
    for rows in ((0.2, 1.0), (-0.5, 1.0)):
        with pytest.raises(ValueError, match="tilt"):
            frame(pts, np.array([0.05, 0.0, 1.0]), FOV, 1.2, rows=rows)
    # every point behind the bounding box's centre along the view direction: the camera
    # still stands on the direction's side, and 0.1 m in front of the nearest point
    tetra = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    view = np.array([1.0, 1.0, 1.0])
    for rows in ((-1.0, 1.0), (-1.0, 0.9), (0.1, 1.0)):
        pos, look = frame(tetra, view, FOV, 1.0, rows=rows)
        centre = np.full(3, 0.5)
        assert np.dot(pos - centre, view) > 0.0, rows
        n = _ndc(tetra, (pos, look), 1.0)
        assert np.all(np.isfinite(n)) and np.all(np.abs(n) <= 1.0 + 1e-9), rows


@pytest.mark.parametrize("robot", ["panda", "wrist"])
@pytest.mark.parametrize("aspect", [0.25, 0.46, 0.53, 0.56, 0.59, 0.61, 0.75, 1.2, 1.8])
def test_portrait_canvases_frame_the_arms_above_vipers_phone_panel(
    robot: str, aspect: float
) -> None:
    """On a portrait canvas (a phone upright, where viser's panel covers the lower 60 %)
    both arms, their reach and their labels are framed in the top TOP_WINDOW; on others,
    in the whole canvas. The price is size: the scene is drawn at least 0.65 of the
    width a full-canvas framing gives it, and all of it on a narrow desktop canvas."""
    pts = framed_points(robot, aspect)
    assert len(pts) >= 8 and np.all(pts[:8] == frame_points(robot))  # the box and more
    n = _ndc(pts, camera_for(robot, FOV, aspect), aspect)
    assert np.all(np.abs(n) <= 1.0 + 1e-9)
    if aspect < PORTRAIT_ASPECT:
        assert view_rows(aspect) == pytest.approx((1.0 - 2.0 * TOP_WINDOW, 1.0))
        assert np.all(n[:, 1] >= 1.0 - 2.0 * PHONE_PANEL_TOP - 1e-9)  # above the panel
        full = _ndc(pts, frame(pts, np.array(VIEW_DIRECTION[robot]), FOV, aspect), aspect)
        width = np.ptp(n[:, 0]) / np.ptp(full[:, 0])
        print(robot, aspect, "width", width)
        assert width >= (0.999 if aspect <= 0.3 else 0.65), width
    else:
        assert view_rows(aspect) == (-1.0, 1.0)
