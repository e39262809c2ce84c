"""Camera framing of the 3D view (issue #14, item 3): a camera that shows a given set of
points (both arms, their reach and their labels) on a canvas of a given aspect ratio,
and the projection of world points to that canvas's pixels (three.js / viser
conventions: perspective camera, vertical field of view, looking from ``position`` at
``look_at`` with ``up``). Pure numpy; the browser tests use :func:`project` to find the
arms in a screenshot."""

from __future__ import annotations

import math

import numpy as np


def _basis(position: np.ndarray, look_at: np.ndarray, up: np.ndarray) -> tuple[np.ndarray, ...]:
    back = position - look_at
    back = back / np.linalg.norm(back)
    right = np.cross(up, back)
    right = right / np.linalg.norm(right)
    cam_up = np.cross(back, right)
    return right, cam_up, back


def frame(
    points: np.ndarray,
    direction: np.ndarray,
    fov_v: float,
    aspect: float,
    up: np.ndarray = np.array([0.0, 0.0, 1.0]),  # noqa: B008
    fill: float = 0.9,
    rows: tuple[float, float] = (-1.0, 1.0),
) -> tuple[np.ndarray, np.ndarray]:
    """``(position, look_at)`` of a camera that sees the centre of the bounding box of
    ``points`` (N, 3) [m] from ``direction`` (the camera lies on the ray from the centre
    along it), as close as it can be while every point projects inside ``fill`` of the
    half-width of a canvas with ``aspect`` = width/height and vertical field of view
    ``fov_v`` [rad], and inside ``fill`` of the half-height of the band ``rows`` =
    ``(y0, y1)`` of the canvas's height (normalised: -1 its bottom edge, 1 its top). For
    the whole height, the default, the camera looks at the centre; for a band above or
    below the middle it is tilted (not moved) so that the centre projects to the band's
    middle, and the scene is seen from the same side as on the whole canvas. The tilt,
    atan(cy·tan(fov_v/2)) for the band's middle cy, must not take the view past straight
    down or up (a ValueError): our views look 19-21° down, a top band tilts them ~23°
    further."""
    y0, y1 = (float(v) for v in rows)
    if not -1.0 <= y0 < y1 <= 1.0:
        raise ValueError(f"rows {rows} is not (y0, y1) with -1 <= y0 < y1 <= 1")
    pts = np.asarray(points, dtype=float)
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    d = np.asarray(direction, dtype=float)
    up = np.asarray(up, dtype=float)
    right, cam_up, back = _basis(centre + d, centre, up)
    ty = math.tan(fov_v / 2)
    tx = ty * aspect
    rel = pts - centre
    a, b, e = rel @ right, rel @ cam_up, rel @ back
    in_front = float(np.max(e)) + 0.1  # every point in front of the camera
    cy, hy = (y0 + y1) / 2, (y1 - y0) / 2 * fill
    if cy == 0.0:
        # a point at depth (dist - e) fits if |a| <= tx·fill·(dist - e), |b| <= ty·hy·(...)
        dist = float(np.max(e + np.maximum(np.abs(a) / (tx * fill), np.abs(b) / (ty * hy))))
        dist = max(dist, in_front)
        return centre + back * dist, centre

    def camera(dist: float) -> tuple[np.ndarray, np.ndarray]:
        # looking at a point below (cy > 0) the centre by cy·ty·dist, across the view
        # direction: the centre is then seen at atan(cy·ty) above the axis, at row cy
        position = centre + back * dist
        return position, centre - cam_up * (cy * ty * dist)

    def slack(dist: float) -> float:
        """Largest projected offset over the allowed one (<= 1: every point fits)."""
        position, look_at = camera(dist)
        n = _normalised(pts, position, look_at, fov_v, aspect, up)
        if not np.all(np.isfinite(n)):
            return math.inf
        return float(np.max(np.maximum(np.abs(n[:, 0]) / fill, np.abs(n[:, 1] - cy) / hy)))

    lo = hi = in_front
    for _ in range(100):  # the projected offsets shrink as the camera backs away
        if slack(hi) <= 1.0:
            break
        lo, hi = hi, 2.0 * hi
    else:  # a tilt past straight up or down flips the view: no distance fits
        raise ValueError(f"cannot frame the points in rows {rows} from {direction}")
    if hi > lo:
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if slack(mid) <= 1.0 else (mid, hi)
    return camera(hi)


def _normalised(
    points: np.ndarray,
    position: np.ndarray,
    look_at: np.ndarray,
    fov_v: float,
    aspect: float,
    up: np.ndarray,
) -> np.ndarray:
    """(N, 2) normalised canvas coordinates (x right, y up, -1..1 across the canvas) of
    world points; NaN for a point behind the camera."""
    pos = np.asarray(position, dtype=float)
    right, cam_up, back = _basis(pos, np.asarray(look_at, dtype=float), up)
    rel = np.asarray(points, dtype=float) - pos
    depth = -(rel @ back)
    ty = math.tan(fov_v / 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        n = np.column_stack([(rel @ right) / (depth * ty * aspect), (rel @ cam_up) / (depth * ty)])
    n[depth <= 0] = np.nan
    return n


def project(
    points: np.ndarray,
    position: np.ndarray,
    look_at: np.ndarray,
    fov_v: float,
    width: float,
    height: float,
    up: np.ndarray = np.array([0.0, 0.0, 1.0]),  # noqa: B008
) -> np.ndarray:
    """(N, 2) pixel coordinates (x right, y down, from the canvas's top-left corner) of
    world points (N, 3); NaN for a point behind the camera."""
    n = _normalised(points, position, look_at, fov_v, width / height, np.asarray(up, float))
    return np.column_stack([(n[:, 0] + 1) * width / 2, (1 - n[:, 1]) * height / 2])
