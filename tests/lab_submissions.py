"""Correct lab submissions written for the tests (not shipped in the package or the
wheel; see docs/labs/README.md, "What a clone holds"). Each is the handout's equation
in a few lines; the mistake tests edit them."""

from __future__ import annotations

from pathlib import Path

LAB1 = '''import numpy as np


def limb_force(x_Hd, x, xd, xdd, G_H, C_H, M_H):
    """(8): the human's force on the handle."""
    return -M_H * np.asarray(xdd) - C_H * np.asarray(xd) + G_H * (np.asarray(x_Hd) - x)


def predict_fixed_rest_force(t, x, xd, xdd, x0, M_d, C_d, G_d):
    """(7) with the rest fixed at x0."""
    return M_d * np.asarray(xdd) + C_d * np.asarray(xd) + G_d * (np.asarray(x) - x0)
'''

LAB2 = '''import numpy as np


def update_weights(W, S, f, alpha, dt, dead_zone=0.0):
    """One sample of (18), derived sign, alpha per second; Remark 5's dead zone."""
    W = np.asarray(W, dtype=float)
    if abs(f) < dead_zone:
        return W.copy()
    return W + dt * alpha * f * np.asarray(S, dtype=float)
'''

LAB3 = """import itertools

import numpy as np

P = 27 # a 3 x 3 x 3 grid
WIDTH = 1.0 # the grid spacing
NORMALIZED_BASIS = True


def input_scaling(ranges):
    ranges = np.asarray(ranges, dtype=float)
    lo, hi = ranges[:, 0], ranges[:, 1]
    scale, offset = np.maximum(0.55 * (hi - lo), 1e-6), 0.5 * (lo + hi)
    return scale, offset


def make_centers(p, ranges):
    n = round(p ** (1 / 3))
    a = np.linspace(-1.0, 1.0, n)
    return np.array(list(itertools.product(a, a, a)), dtype=float)[:p]
"""

LAB4 = """import numpy as np

LAMBDA = 1e-3
SIGMA = {"kind": "constant", "v0": 5.0}
A = {"kind": "constant", "v0": 1.0}


def phi(J, Jdot, qd, xr_dot, xr_ddot):
    J = np.asarray(J, dtype=float)
    J_pinv = J.T @ np.linalg.inv(J @ J.T + LAMBDA**2 * np.eye(J.shape[0]))
    n_ji = np.linalg.norm(J_pinv)
    n_xr = np.linalg.norm(xr_dot)
    base = n_ji * n_ji
    phi1 = base * (np.linalg.norm(xr_ddot) + n_ji * np.linalg.norm(Jdot) * n_xr)
    phi2 = base * n_xr
    phi3 = base * np.linalg.norm(qd) * n_xr
    phi4 = n_ji
    return np.array([phi1, phi2, phi3, phi4])
"""

CORRECT = {1: LAB1, 2: LAB2, 3: LAB3, 4: LAB4}
NAMES = {1: "lab1_limb.py", 2: "lab2_update.py", 3: "lab3_rbf.py", 4: "lab4_phi.py"}


def write(folder: Path, lab: int, text: str | None = None, name: str | None = None) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / (name or NAMES[lab])
    path.write_text(CORRECT[lab] if text is None else text, encoding="utf-8")
    return path


def write_batch_of_ten(folder: Path) -> None:
    """Ten lab-2 submissions as an instructor's folder might hold them: 7 correct, one
    with the wrong sign, one that does not parse, one endless loop (the batch grading
    test and benchmarks/bench_lab_batch.py grade this folder)."""
    for i in range(7):
        write(folder, 2, name=f"student{i:02d}.py")
    write(folder, 2, LAB2.replace("return W + dt * alpha", "return W - dt * alpha"),
          name="student07.py")  # fmt: skip
    write(folder, 2, "def update_weights(W, S, f, alpha, dt, dead_zone=0.0)\n", name="broken.py")
    write(folder, 2, LAB2.replace("    W = np.asarray", "    while True:\n        pass\n    W = "
                                  "np.asarray"), name="loop.py")  # fmt: skip
