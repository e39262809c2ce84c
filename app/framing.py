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
) -> tuple[np.ndarray, np.ndarray]:
    """``(position, look_at)`` of a camera looking along ``-direction`` at the centre of
    the bounding box of ``points`` (N, 3) [m], as close as it can be while every point
    projects inside ``fill`` of the half-width and half-height of a canvas with
    ``aspect`` = width/height and vertical field of view ``fov_v`` [rad]."""
    pts = np.asarray(points, dtype=float)
    look_at = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    d = np.asarray(direction, dtype=float)
    right, cam_up, back = _basis(look_at + d, look_at, np.asarray(up, dtype=float))
    ty = math.tan(fov_v / 2) * fill
    tx = math.tan(fov_v / 2) * aspect * fill
    rel = pts - look_at
    a, b, e = rel @ right, rel @ cam_up, rel @ back
    # a point at depth (dist - e) fits if |a| <= tx (dist - e) and |b| <= ty (dist - e)
    dist = float(np.max(e + np.maximum(np.abs(a) / tx, np.abs(b) / ty)))
    dist = max(dist, float(np.max(e)) + 0.1)  # every point in front of the camera
    return look_at + back * dist, look_at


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
    pos = np.asarray(position, dtype=float)
    right, cam_up, back = _basis(pos, np.asarray(look_at, dtype=float), np.asarray(up, float))
    rel = np.asarray(points, dtype=float) - pos
    depth = -(rel @ back)
    ty = math.tan(fov_v / 2)
    tx = ty * width / height
    with np.errstate(divide="ignore", invalid="ignore"):
        nx = (rel @ right) / (depth * tx)
        ny = (rel @ cam_up) / (depth * ty)
    px = np.column_stack([(nx + 1) * width / 2, (1 - ny) * height / 2])
    px[depth <= 0] = np.nan
    return px
