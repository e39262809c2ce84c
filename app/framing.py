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


FILL = 0.9  # the share of the canvas's (or band's) half-extent the framed points use


def frame(
    points: np.ndarray,
    direction: np.ndarray,
    fov_v: float,
    aspect: float,
    up: np.ndarray = np.array([0.0, 0.0, 1.0]),  # noqa: B008
    fill: float = FILL,
    rows: tuple[float, float] = (-1.0, 1.0),
) -> tuple[np.ndarray, np.ndarray]:
    """``(position, look_at)`` of a camera that sees the centre of the bounding box of
    ``points`` (N, 3) [m] from ``direction`` (the camera lies on the ray from the centre
    along it), as close as it can be while every point projects inside ``fill`` of the
    half-width of a canvas with ``aspect`` = width/height and vertical field of view
    ``fov_v`` [rad], and inside ``fill`` of the half-height of the band ``rows`` =
    ``(y0, y1)`` of the canvas's height (normalised: -1 its bottom edge, 1 its top),
    and at least 0.1 m in front of it. For a band centred on the middle (the default:
    the whole height) the camera looks at the centre; for a band above or below the
    middle it is tilted (not moved) by atan(cy·tan(fov_v/2)), cy the band's middle, so
    that the centre projects to the band's middle and the scene is seen from the same
    side as on the whole canvas. A tilt that would take the view past straight down or
    up is refused (ValueError): our views look 19-21° down, a top band tilts them about
    23° further."""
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
    cy, hy = (y0 + y1) / 2, (y1 - y0) / 2 * fill
    t = cy * ty  # the tilt's tangent: the camera looks along -(back + t·cam_up)
    if np.dot(np.cross(up, back + t * cam_up), right) <= 1e-9:
        raise ValueError(f"cannot frame the points in rows {rows} from {direction}: the tilt")
    rel = pts - centre
    a, b, e = rel @ right, rel @ cam_up, rel @ back
    # With the camera at centre + back·D, a point (a, b, e) in (right, cam_up, back) is
    # at depth (D - e - b·t)/√(1 + t²) and projects to
    #   x = a·√(1 + t²) / (tx·(D - e - b·t)),  y - cy = b·(1 + t²) / (ty·(D - e - b·t)),
    # so it fits if D >= e + b·t + max(|a|·√(1 + t²)/(tx·fill), |b|·(1 + t²)/(ty·hy)).
    k = 1.0 + t * t
    near = e + b * t
    need = near + np.maximum(np.abs(a) * math.sqrt(k) / (tx * fill), np.abs(b) * k / (ty * hy))
    dist = max(float(np.max(need)), max(float(np.max(near)), 0.0) + 0.1)
    return centre + back * dist, centre - cam_up * (t * dist)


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
