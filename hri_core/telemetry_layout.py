"""Column layout of one lane's per-step telemetry record (a float64 row)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Every field of a telemetry row, in column order: (name, width kind, meaning). The
# width kind is "1" (a scalar), "nh" (one per human axis), "nt" (task coordinates), "nq"
# (joints), "nt-nh" (coordinates the robot holds) or "4" (θ̂). The lane kernel writes a
# row from this list (through :meth:`Layout.offsets` and the F_* indices below), the
# readers slice it by name: one definition for both.
FIELDS: tuple[tuple[str, str, str], ...] = (
    ("t", "1", "[s] time"),
    ("x_Hd", "nh", "human's intended position (after input checks)"),
    ("x", "nh", "handle position"),
    ("xd", "nh", "handle velocity"),
    ("xdd", "nh", "handle acceleration produced by this step's torque"),
    (
        "x_hat",
        "nh",
        "x̂_Hd: the network's estimate (intent), the rest point (intent_robust), NaN (fixed)",
    ),
    ("x_d", "nh", "rest position of the target impedance (7)"),
    ("xd_d", "nh", "its velocity"),
    ("xdd_d", "nh", "its acceleration"),
    ("f", "nh", "interaction force of the hand on the robot at the sensor (true)"),
    ("f_meas", "nh", "what the sensor reported (after the fault check: 0 if bad)"),
    ("f_limb", "nh", "force of the human limb on the hand (eq. 8/9, with delay)"),
    ("u", "nt", "task-space command of the inner loop"),
    ("tau", "nq", "joint torque applied (after the safety layer)"),
    ("q", "nq", "[rad] joint positions at the start of the step"),
    ("qd", "nq", "[rad/s] joint velocities"),
    ("theta", "4", "θ̂_j of (29)"),
    ("z", "nt", "eq. (23)"),
    ("e_hold", "nt-nh", "[rad] error of robot-held coordinates (Panda orientation)"),
    ("W_norm", "nh", "‖Ŵ_i‖ per axis"),
    ("flags", "1", "safety.FLAG_* bits"),
    ("sim_warnings", "1", "total MuJoCo warnings so far"),
)
FIELD_NAMES: tuple[str, ...] = tuple(name for name, _, _ in FIELDS)
SCALAR_FIELDS = frozenset(name for name, kind, _ in FIELDS if kind == "1")
HUMAN_FIELDS = frozenset(name for name, kind, _ in FIELDS if kind == "nh")

# Field indices into Layout.offsets(), for the compiled lane kernel (numba reads module
# globals as constants).
F_T = FIELD_NAMES.index("t")
F_X_HD = FIELD_NAMES.index("x_Hd")
F_X = FIELD_NAMES.index("x")
F_XD = FIELD_NAMES.index("xd")
F_XDD = FIELD_NAMES.index("xdd")
F_X_HAT = FIELD_NAMES.index("x_hat")
F_X_D = FIELD_NAMES.index("x_d")
F_XD_D = FIELD_NAMES.index("xd_d")
F_XDD_D = FIELD_NAMES.index("xdd_d")
F_F = FIELD_NAMES.index("f")
F_F_MEAS = FIELD_NAMES.index("f_meas")
F_F_LIMB = FIELD_NAMES.index("f_limb")
F_U = FIELD_NAMES.index("u")
F_TAU = FIELD_NAMES.index("tau")
F_Q = FIELD_NAMES.index("q")
F_QD = FIELD_NAMES.index("qd")
F_THETA = FIELD_NAMES.index("theta")
F_Z = FIELD_NAMES.index("z")
F_E_HOLD = FIELD_NAMES.index("e_hold")
F_W_NORM = FIELD_NAMES.index("W_norm")
F_FLAGS = FIELD_NAMES.index("flags")
F_SIM_WARNINGS = FIELD_NAMES.index("sim_warnings")


@dataclass(frozen=True)
class Layout:
    """Maps field names to column slices for a lane with ``nh`` human axes, ``nt`` task
    coordinates and ``nq`` joints. Units: SI as in the lane (rad or m, N·m or N)."""

    nh: int
    nt: int
    nq: int

    def _width(self, kind: str) -> int:
        return {
            "1": 1,
            "nh": self.nh,
            "nt": self.nt,
            "nq": self.nq,
            "nt-nh": self.nt - self.nh,
            "4": 4,
        }[kind]

    @property
    def fields(self) -> tuple[tuple[str, int], ...]:
        return tuple((name, self._width(kind)) for name, kind, _ in FIELDS)

    def offsets(self) -> np.ndarray:
        """``(len(FIELDS) + 1,)`` int64 start column of every field (and the width at the
        end): field ``F_*`` occupies ``offsets[F] : offsets[F + 1]``."""
        out = np.zeros(len(FIELDS) + 1, dtype=np.int64)
        for i, (_, w) in enumerate(self.fields):
            out[i + 1] = out[i] + w
        return out

    def slices(self) -> dict[str, slice]:
        out: dict[str, slice] = {}
        i = 0
        for name, width in self.fields:
            out[name] = slice(i, i + width)
            i += width
        return out

    @property
    def width(self) -> int:
        return sum(w for _, w in self.fields)

    def columns(self, axis_names: tuple[str, ...]) -> list[str]:
        """Flat CSV column names, e.g. ``x_Hd[0]`` or ``x_Hd_x`` with axis names."""
        names: list[str] = []
        for name, width in self.fields:
            if width == 1 and name in SCALAR_FIELDS:
                names.append(name)
            elif name in HUMAN_FIELDS:
                names += [f"{name}_{a}" for a in axis_names[:width]]
            else:
                names += [f"{name}_{j}" for j in range(width)]
        return names
