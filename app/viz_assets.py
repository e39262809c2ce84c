"""Geometry and colour helpers for the 3D scene (numpy only; no viser here).

The Panda is drawn from the meshes MuJoCo already holds for the plant: the URDF's
*collision* STLs (MuJoCo's URDF import drops the 11 MB of .dae visuals) and the fingers'
collision boxes. Every geom of a body is merged into one small mesh in that body's frame,
so a pose update is one position + one orientation per moving body (7 per arm) and a new
browser receives ~60 kB of geometry per arm instead of ~10 MB of visual meshes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TypedDict

import mujoco
import numpy as np

# --- colours (RGB 0-255) -------------------------------------------------------------
HUMAN = (142, 68, 173)  # x_Hd: the human's intention (purple), the handle
ESTIMATE = (243, 156, 18)  # x̂_Hd: the robot's estimate of it (amber)
FIXED = (52, 120, 200)  # fixed-rest lane accent (blue)
INTENT = (22, 160, 133)  # intention lane accent (teal)
ARM_BODY = (228, 230, 234)  # Panda white
ARM_JOINT = (70, 74, 82)  # Panda dark grey (alternate links)
GREEN = np.array([46.0, 204.0, 113.0])
YELLOW = np.array([241.0, 196.0, 15.0])
RED = np.array([231.0, 76.0, 60.0])


class Palette(TypedDict):
    """Chart and markdown colours (CSS hex)."""

    human: str
    estimate: str
    fixed: str
    intent: str
    axes: tuple[str, ...]  # one per human axis
    norm: str
    joints: tuple[str, ...]  # one per Panda joint
    theta: tuple[str, ...]  # one per θ̂_j of (29)


HEX: Palette = {
    "human": "#8e44ad",
    "estimate": "#f39c12",
    "fixed": "#3478c8",
    "intent": "#16a085",
    "axes": ("#e74c3c", "#27ae60", "#2980b9"),
    "norm": "#2c3e50",
    "joints": ("#e6194b", "#3cb44b", "#ffb000", "#4363d8", "#f58231", "#911eb4", "#42d4f4"),
    "theta": ("#e6194b", "#3cb44b", "#4363d8", "#f58231"),
}


LANE_HEX: dict[str, str] = {"fixed": HEX["fixed"], "intent": HEX["intent"]}  # lane accents


def force_color(magnitude: float, full_scale: float) -> tuple[int, int, int]:
    """Green (0) → yellow (half) → red (``full_scale`` and above)."""
    s = 0.0 if not math.isfinite(magnitude) else min(max(magnitude / full_scale, 0.0), 1.0)
    if s < 0.5:
        c = GREEN + (YELLOW - GREEN) * (s / 0.5)
    else:
        c = YELLOW + (RED - YELLOW) * ((s - 0.5) / 0.5)
    return (int(c[0]), int(c[1]), int(c[2]))


# --- quaternions (wxyz, as MuJoCo and viser use) ---------------------------------------
def quat_about_axis(axis: np.ndarray | tuple[float, float, float], angle: float) -> np.ndarray:
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    s = math.sin(0.5 * angle)
    return np.array([math.cos(0.5 * angle), s * a[0], s * a[1], s * a[2]])


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, np.asarray(q, dtype=float))
    return out.reshape(3, 3)


# --- Panda meshes ----------------------------------------------------------------------
def box_mesh(half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (8, 3) and outward-wound triangles (12, 3) of a box with half extents."""
    hx, hy, hz = (float(v) for v in half)
    v = np.array(
        [[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    )
    f = np.array(
        [
            [0, 1, 3], [0, 3, 2],  # -x
            [4, 6, 7], [4, 7, 5],  # +x
            [0, 4, 5], [0, 5, 1],  # -y
            [2, 3, 7], [2, 7, 6],  # +y
            [0, 2, 6], [0, 6, 4],  # -z
            [1, 5, 7], [1, 7, 3],  # +z
        ]
    )  # fmt: skip
    return v, f


@dataclass(frozen=True)
class BodyMesh:
    body_id: int  # MuJoCo body id (0 = world: the fused base link0)
    name: str
    vertices: np.ndarray  # (V, 3) float32, body frame [m]
    faces: np.ndarray  # (F, 3) uint32


def body_meshes(model: mujoco.MjModel) -> list[BodyMesh]:
    """One merged mesh per body that carries geoms (mesh and box geoms), body frame."""
    per_body: dict[int, tuple[list[np.ndarray], list[np.ndarray], int]] = {}
    for g in range(model.ngeom):
        gtype = int(model.geom_type[g])
        if gtype == mujoco.mjtGeom.mjGEOM_MESH:
            mid = int(model.geom_dataid[g])
            va, vn = int(model.mesh_vertadr[mid]), int(model.mesh_vertnum[mid])
            fa, fn = int(model.mesh_faceadr[mid]), int(model.mesh_facenum[mid])
            v = np.asarray(model.mesh_vert[va : va + vn], dtype=float)
            f = np.asarray(model.mesh_face[fa : fa + fn], dtype=np.int64)
        elif gtype == mujoco.mjtGeom.mjGEOM_BOX:
            v, f = box_mesh(model.geom_size[g])
        else:  # the Panda has no other geom types; skip rather than guess
            continue
        R = quat_to_mat(model.geom_quat[g])
        v = v @ R.T + model.geom_pos[g]
        b = int(model.geom_bodyid[g])
        vs, fs, n = per_body.get(b, ([], [], 0))
        vs.append(v)
        fs.append(f + n)
        per_body[b] = (vs, fs, n + v.shape[0])
    out = []
    for b in sorted(per_body):
        vs, fs, _ = per_body[b]
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"
        out.append(
            BodyMesh(
                b,
                name,
                np.concatenate(vs).astype(np.float32),
                np.concatenate(fs).astype(np.uint32),
            )
        )
    return out


class PandaPoser:
    """Forward kinematics for drawing: a private ``MjData`` (the lanes' own data belongs
    to the physics thread and is never touched here)."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self.data = mujoco.MjData(model)

    def pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Body positions (nbody, 3) and orientations (nbody, 4, wxyz) in the plant frame."""
        self.data.qpos[:] = q
        mujoco.mj_kinematics(self.model, self.data)
        return self.data.xpos, self.data.xquat


def icosphere(radius: float, subdivisions: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and triangles (F, 3) of an icosphere."""
    t = (1.0 + 5.0**0.5) / 2.0
    verts = [
        (-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0),
        (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
        (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1),
    ]  # fmt: skip
    faces = [
        (0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11),
        (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6), (7, 1, 8),
        (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9),
        (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1),
    ]  # fmt: skip
    v = [np.array(p, dtype=float) / np.linalg.norm(p) for p in verts]

    def mid(a: int, b: int, cache: dict[tuple[int, int], int]) -> int:
        key = (min(a, b), max(a, b))
        if key not in cache:
            m = v[a] + v[b]
            v.append(m / np.linalg.norm(m))
            cache[key] = len(v) - 1
        return cache[key]

    for _ in range(subdivisions):
        cache: dict[tuple[int, int], int] = {}
        new = []
        for a, b, c in faces:
            ab, bc, ca = mid(a, b, cache), mid(b, c, cache), mid(c, a, cache)
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new
    return radius * np.array(v), np.array(faces, dtype=np.uint32)


# --- springs and arrows ------------------------------------------------------------------
class Zigzag:
    """Line segments (2·coils + 2, 2, 3) of a zig-zag spring between two points; the
    parameterisation is precomputed (this runs at 60 Hz per arm)."""

    def __init__(self, coils: int = 8, amplitude: float = 0.015) -> None:
        n = 2 * coils + 3
        s = np.empty(n)
        s[0], s[-1] = 0.0, 1.0
        s[1:-1] = 0.1 + 0.8 * np.linspace(0.0, 1.0, n - 2)  # straight leads at both ends
        off = np.zeros(n)
        off[2:-2] = amplitude * np.where(np.arange(n - 4) % 2 == 0, 1.0, -1.0)
        self.s = s[:, None]
        self.off = off[:, None]
        self.n = n
        self.n_segments = n - 1

    def __call__(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        ax, ay, az = float(a[0]), float(a[1]), float(a[2])
        dx, dy, dz = float(b[0]) - ax, float(b[1]) - ay, float(b[2]) - az
        L = math.sqrt(dx * dx + dy * dy + dz * dz)
        if L < 1e-9:
            px, py, pz = 0.0, 0.0, 0.0
        elif abs(dz) < 0.9 * L:  # perpendicular: u × z
            px, py, pz = dy / L, -dx / L, 0.0
        else:  # u × x
            px, py, pz = 0.0, dz / L, -dy / L
        pn = math.sqrt(px * px + py * py + pz * pz) or 1.0
        pts = self.s * np.array([dx, dy, dz]) + self.off * np.array([px, py, pz]) / pn
        pts += np.array([ax, ay, az])
        out = np.empty((self.n - 1, 2, 3), dtype=np.float32)
        out[:, 0] = pts[:-1]
        out[:, 1] = pts[1:]
        return out
