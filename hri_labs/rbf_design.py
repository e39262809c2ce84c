"""Tools for lab 3 (designing the RBF network of eq. 11-12), shared by the student's
starter file and the grader.

A *design* is what the student chooses: ``P`` nodes, centres μ_k in normalised input
units, one width η, the input scaling r̃ = (r - offset)/scale and whether S is
normalised (S/ΣS). The inputs are r = [f, x - x(0), ẋ] in SI units, with x measured
from each axis' start position (so one design serves every Panda axis).

What a design is judged on:

- **saturation**: the fraction of samples where every raw s_k(r) < 0.01, i.e. the input
  lies outside all receptive fields (raw SI forces in N do this on the Panda);
- **effective rank** of the basis over the samples (eigenvalues of SᵀS/n above 1e-4 of
  the largest): 1 means the network has collapsed to one basis function, as with the
  paper's μ_k = 0, η_k = 1 for all k;
- **intention-map RMSE**: how well Ŵᵀ S(r) can represent x_Hd over a run's inputs (the
  map (10) the estimator must learn, for the limb (9): x_Hd = x + (f + C_H ẋ)/G_H),
  fitted by 400 steps of gradient descent — the learning rule (17) in batch form, so an
  ill-conditioned basis learns slowly, as it would online — and measured on held-out
  blocks of samples.
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from hri_core.run import run_scenario
from hri_core.scenario import SCENARIO_DIR, Scenario, load_scenario_data

INPUT_NAMES = ("f", "x", "ẋ")
SAT_LEVEL = 0.01
GAIN = 30.0  # [1/s per force unit] adaptation gain α·SᵀS the grader and --write use


class DesignError(ValueError):
    """A design that cannot be evaluated; ``hint`` says how to fix it."""

    def __init__(self, message: str, hint: str = "") -> None:
        super().__init__(message)
        self.hint = hint


@dataclass(frozen=True)
class Design:
    p: int
    centers: np.ndarray  # (p, 3) normalised units
    width: float
    scale: np.ndarray  # (3,)
    offset: np.ndarray  # (3,)
    normalized: bool


@dataclass
class Probe:
    """Inputs and intentions of one run, per human axis, both lanes pooled."""

    inputs: list[np.ndarray]  # (T, 3) r = [f, x - x0, ẋ]
    targets: list[np.ndarray]  # (T,) x_Hd - x0
    x0: list[float]
    dt: float

    @property
    def all_inputs(self) -> np.ndarray:
        return np.vstack(self.inputs)

    def ranges(self) -> np.ndarray:
        """(3, 2): [lo, hi] of f, x - x0, ẋ over the run."""
        r = self.all_inputs
        return np.column_stack([r.min(axis=0), r.max(axis=0)])


def probe(data: dict[str, Any]) -> Probe:
    """Run a scenario (both lanes) and collect the estimator's inputs and targets."""
    sc = Scenario.from_dict(data, SCENARIO_DIR)
    res = run_scenario(sc)
    n = res.lanes["fixed"]["x"].shape[1]
    inputs, targets, x0s = [], [], []
    for ax in range(n):
        rows, ys = [], []
        x0 = float(res.lanes["fixed"]["x"][0, ax])
        for lane in res.lanes.values():
            ok = np.isfinite(lane["x"][:, ax]) & np.isfinite(lane["f"][:, ax])
            rows.append(
                np.column_stack([lane["f"][ok, ax], lane["x"][ok, ax] - x0, lane["xd"][ok, ax]])
            )
            ys.append(lane["x_Hd"][ok, ax] - x0)
        inputs.append(np.vstack(rows))
        targets.append(np.concatenate(ys))
        x0s.append(x0)
    return Probe(inputs, targets, x0s, sc.dt)


# ------------------------------------------------------------------------------ design
def _vec3(v: Any, what: str) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise DesignError(f"{what} is not numbers", f"return three numbers for {what}") from None
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise DesignError(f"{what} must be 3 finite numbers (f, x, ẋ), got {v!r}")
    return a


def design_from(module: ModuleType | Any, ranges: np.ndarray) -> Design:
    """Build a design from a lab-3 module: ``P``, ``WIDTH``, ``NORMALIZED_BASIS``
    (default True), ``input_scaling(ranges)`` and ``make_centers(p, ranges)``."""
    p = getattr(module, "P", None)
    if isinstance(p, bool) or not isinstance(p, int | np.integer):
        raise DesignError(f"P must be an integer, got {p!r}", "set P = 27, say")
    p = int(p)
    width = getattr(module, "WIDTH", None)
    try:
        width = float(width)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise DesignError(f"WIDTH must be a number, got {width!r}") from None
    if not (math.isfinite(width) and width > 0):
        raise DesignError(f"WIDTH must be finite and > 0, got {width!r}")
    normalized = bool(getattr(module, "NORMALIZED_BASIS", True))
    out = module.input_scaling(np.array(ranges, dtype=float))
    try:
        scale_raw, offset_raw = out
    except (TypeError, ValueError):
        raise DesignError(
            "input_scaling must return two things: (scale, offset)", "return scale, offset"
        ) from None
    scale = _vec3(scale_raw, "the input scale")
    offset = _vec3(offset_raw, "the input offset")
    if np.any(scale <= 0):
        raise DesignError(f"every input scale must be > 0, got {scale.tolist()}")
    if p < 1:
        raise DesignError(f"P must be >= 1, got {p}")
    c = module.make_centers(p, np.array(ranges, dtype=float))
    try:
        centers = np.asarray(c, dtype=float)
    except (TypeError, ValueError):
        raise DesignError("make_centers must return a (p, 3) array of numbers") from None
    if centers.shape != (p, 3):
        raise DesignError(
            f"make_centers({p}, ranges) returned shape {centers.shape}, expected ({p}, 3)",
            "one row [μ_f, μ_x, μ_ẋ] per node, in normalised units",
        )
    if not np.all(np.isfinite(centers)):
        raise DesignError("make_centers returned NaN or inf")
    return Design(p, centers, width, scale, offset, normalized)


def normalised_inputs(d: Design, R: np.ndarray) -> np.ndarray:
    return (np.asarray(R, float) - d.offset) / d.scale


def raw_features(d: Design, R: np.ndarray) -> np.ndarray:
    """(T, p) Gaussian basis s_k(r) = exp(-‖r̃ - μ_k‖²/η²), eq. (11)."""
    rt = normalised_inputs(d, R)
    d2 = np.sum((rt[:, None, :] - d.centers[None, :, :]) ** 2, axis=2)
    out: np.ndarray = np.exp(-d2 / d.width**2)
    return out


def features(d: Design, R: np.ndarray) -> np.ndarray:
    """S(r) as the estimator uses it (S/ΣS when normalised; even spread far outside)."""
    S = raw_features(d, R)
    if d.normalized:
        tot = S.sum(axis=1, keepdims=True)
        S = np.where(tot > 1e-300, S / np.where(tot > 1e-300, tot, 1.0), 1.0 / d.p)
    return S


def saturation(d: Design, R: np.ndarray) -> float:
    """Fraction of samples outside every receptive field (max_k s_k < 0.01)."""
    return float(np.mean(raw_features(d, R).max(axis=1) < SAT_LEVEL))


def effective_rank(S: np.ndarray) -> int:
    H = S.T @ S / max(S.shape[0], 1)
    ev = np.linalg.eigvalsh(H)
    if ev[-1] <= 0:
        return 0
    return int(np.sum(ev > 1e-4 * ev[-1]))


def fit_rmse(S: np.ndarray, y: np.ndarray, iters: int = 400) -> float:
    """Held-out RMSE of Ŵᵀ S fitted to y by ``iters`` gradient steps (step 1/λ_max):
    even 100-sample blocks train, odd blocks test."""
    n = y.shape[0]
    train = (np.arange(n) // 100) % 2 == 0
    A, b = S[train], y[train]
    H = A.T @ A / len(b)
    g = A.T @ b / len(b)
    lmax = float(np.linalg.eigvalsh(H)[-1])
    if lmax <= 0:
        return float(np.sqrt(np.mean(y[~train] ** 2)))
    W = np.zeros(S.shape[1])
    for _ in range(iters):
        W += (g - H @ W) / lmax
    e = S[~train] @ W - y[~train]
    return float(np.sqrt(np.mean(e * e)))


def spread(pr: Probe) -> float:
    """Mean standard deviation of x_Hd over the axes that move (the RMSE's yardstick)."""
    s = [float(np.std(y)) for y in pr.targets]
    moving = [v for v in s if v > 1e-6]
    return float(np.mean(moving)) if moving else 1.0


def map_rmse(d: Design, pr: Probe) -> float:
    """Intention-map RMSE relative to the spread of x_Hd, averaged over moving axes."""
    errs = []
    for R, y in zip(pr.inputs, pr.targets, strict=True):
        if np.std(y) > 1e-6:
            errs.append(fit_rmse(features(d, R), y) / np.std(y))
    return float(np.mean(errs)) if errs else 0.0


def alpha_for_gain(d: Design, R: np.ndarray, gain: float = GAIN) -> float:
    """α [position/(force·s)] giving the adaptation gain α·SᵀS = ``gain`` (median over
    the samples), so designs with different S are compared at the same speed."""
    S = features(d, R)
    ss = float(np.median(np.sum(S * S, axis=1)))
    return gain / max(ss, 1e-12)


def estimator_table(d: Design, x0: float, alpha: float, dt: float) -> dict[str, Any]:
    """The ``[estimator]`` keys of a one-axis scenario (x offset shifted to the start)."""
    off = d.offset.copy()
    off[1] += x0
    return {
        "p": d.p,
        "centers": [[float(v) for v in row] for row in d.centers],
        "width": float(d.width),
        "input_scale": [float(v) for v in d.scale],
        "input_offset": [float(v) for v in off],
        "normalized_basis": bool(d.normalized),
        "alpha_per_sample": float(alpha * dt),
        "init": "match_start",
    }


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(type(v))


def scenario_toml(table: dict[str, Any], base: Path, name: str) -> str:
    lines = [
        "# Written by `python labwork/lab3.py --write`: the paper's wrist scenario with",
        "# your RBF design (lab 3). Run it with `hri run THIS_FILE --out runs/lab3_mine`.",
        f"base = {_toml_value(str(base))}",
        f"name = {_toml_value(name)}",
        'description = "paper_time_varying with the RBF network designed in lab 3"',
        "",
        "[estimator]",
    ]
    lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------ student CLI
def _quick() -> bool:
    return os.environ.get("HRI_LAB_QUICK", "") not in ("", "0")


def public_probes() -> dict[str, Probe]:
    """The shipped wrist (paper_time_varying) and Panda (panda_reach) runs."""
    out = {}
    for key, name in (("wrist", "paper_time_varying.toml"), ("panda", "panda_reach.toml")):
        d = load_scenario_data(SCENARIO_DIR / name)
        if _quick():
            d["duration"] = min(float(d["duration"]), 9.0 if key == "wrist" else 5.0)
        d.setdefault("metrics", {})["compare_model_based"] = False
        out[key] = probe(d)
    return out


def student_main(module: ModuleType, argv: list[str] | None = None) -> int:
    """``python labwork/lab3.py [--write FILE]``: evaluate the design in the file on the
    shipped wrist and Panda runs; optionally write a wrist scenario that uses it."""
    ap = argparse.ArgumentParser(
        prog=Path(getattr(module, "__file__", "lab3.py")).name,
        description="Evaluate your RBF design (lab 3) on the shipped wrist and Panda runs.",
    )
    ap.add_argument("--write", metavar="FILE", help="write a wrist scenario TOML using it")
    args = ap.parse_args(argv)
    probes = public_probes()
    head = "input ranges [f, x - x0, ẋ] (SI)"
    print(f"{'run':<6} {head:<52} {'sat.':>6} {'rank':>5} {'map RMSE':>9}")
    designs: dict[str, Design] = {}
    for key, pr in probes.items():
        ranges = pr.ranges()
        try:
            d = design_from(module, ranges)
        except DesignError as exc:
            print(f"error: {exc}" + (f" ({exc.hint})" if exc.hint else ""))
            return 2
        designs[key] = d
        R = pr.all_inputs
        txt = ", ".join(f"[{lo:.3g}, {hi:.3g}]" for lo, hi in ranges)
        sat, rank = 100 * saturation(d, R), effective_rank(features(d, R))
        print(f"{key:<6} {txt:<52} {sat:5.1f}% {rank:>5d} {100 * map_rmse(d, pr):8.1f}%")
    print(
        "sat. = samples outside every receptive field; rank = effective rank of the basis "
        "(1: collapsed);\nmap RMSE = how well ŴᵀS(r) can represent x_Hd, in % of its spread."
    )
    if args.write:
        wr = probes["wrist"]
        d = designs["wrist"]
        alpha = alpha_for_gain(d, wr.all_inputs)
        table = estimator_table(d, wr.x0[0], alpha, wr.dt)
        out = Path(args.write)
        out.parent.mkdir(parents=True, exist_ok=True)
        text = scenario_toml(table, SCENARIO_DIR / "paper_time_varying.toml", "lab3_mine")
        data = load_scenario_data(SCENARIO_DIR / "paper_time_varying.toml")
        data["estimator"].update(table)
        Scenario.from_dict(data, SCENARIO_DIR)  # validate before writing
        out.write_text(text, encoding="utf-8")
        print(f"wrote {out} (α = {alpha:.4g} rad/(N·m·s), adaptation gain α·SᵀS = {GAIN:g})")
    return 0


def grid_centers(p: int) -> np.ndarray:
    """p = n³ centres on an n×n×n grid over [-1, 1]³ (a helper the starter may use)."""
    n = round(p ** (1 / 3))
    if n**3 != p:
        raise ValueError(f"p = {p} is not a cube")
    a = np.linspace(-1.0, 1.0, n) if n > 1 else np.zeros(1)
    return np.array(list(itertools.product(a, a, a)), dtype=float)
