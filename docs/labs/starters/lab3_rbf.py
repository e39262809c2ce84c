"""Lab 3 starter: design the RBF network of eq. (11)-(12).

Copy this file, change the design (every line marked TODO), look at it, grade it:

    cp docs/labs/starters/lab3_rbf.py labwork/lab3.py
    python labwork/lab3.py                       # your design on the shipped runs
    python labwork/lab3.py --write labwork/lab3_scenario.toml
    hri lab check 3 --file labwork/lab3.py

As shipped, the file reproduces the paper's choice (p = 10, μ_k = 0, η_k = 1, raw SI
inputs). The network's input is r = [f, x - x(0), ẋ] in SI units (x measured from the
start position of each axis); it is normalised to r̃ = (r - offset) / scale before the
Gaussians s_k(r) = exp(-‖r̃ - μ_k‖² / η²) are evaluated, so the centres μ_k and the
width η are in normalised units.
"""

from __future__ import annotations

import sys

import numpy as np

P = 10  # TODO: number of nodes p
WIDTH = 1.0  # TODO: width η of every Gaussian, in normalised units
NORMALIZED_BASIS = False  # TODO: S / ΣS (a partition of unity) or the raw S?


def input_scaling(ranges):
    """Return (scale, offset), three numbers each (for f, x - x0, ẋ).

    ranges: a (3, 2) array of [lo, hi] of f, x - x0 and ẋ over a run (SI units), as the
    grader measures them on the plant it tests (the wrist: N·m, rad, rad/s; the Panda:
    N, m, m/s).
    """
    ranges = np.asarray(ranges, dtype=float)
    # TODO: raw SI inputs, as the paper feeds them. Is that a good idea on the Panda?
    return np.ones(3), np.zeros(3)


def make_centers(p, ranges):
    """Return a (p, 3) array of centres μ_k in normalised units (rows: [f, x, ẋ])."""
    # TODO: the paper's μ_k = 0 for every k. What does the network become?
    return np.zeros((p, 3))


if __name__ == "__main__":
    from hri_labs.rbf_design import student_main

    raise SystemExit(student_main(sys.modules[__name__]))
