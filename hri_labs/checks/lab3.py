"""Lab 3: designing the RBF network (11)-(12): p, centres, width, input scaling.

The student's file sets ``P``, ``WIDTH``, ``NORMALIZED_BASIS`` and writes
``input_scaling(ranges)`` and ``make_centers(p, ranges)``. Hidden checks (on a hidden
wrist human and a hidden Panda reach, see :mod:`hri_labs.rbf_design`): p > 1,
distinct centres (the paper's μ_k = 0, η_k = 1 collapses), a table that
:mod:`hri_core.scenario` accepts, no saturation of S (raw forces in N on the Panda), an
effective rank of at least 4 (x_Hd = x + (f + C_H ẋ)/G_H needs a constant and three
slopes), an intention-map RMSE below a threshold, and a closed-loop run with the design.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hri_core.errors import ConfigError

from ..common import build, fmt, panda_data, run, wrist_data
from ..context import Check, Context
from ..errors import CheckFailed
from ..rbf_design import (
    INPUT_NAMES,
    Design,
    DesignError,
    Probe,
    alpha_for_gain,
    design_from,
    effective_rank,
    estimator_table,
    features,
    map_rmse,
    normalised_inputs,
    probe,
    saturation,
    spread,
)

COLLAPSE_HINT = (
    "with every μ_k equal (the paper's μ_k = 0, η_k = 1 for all k) every s_k(r) is the "
    "same function, so ŴᵀS = (Σ_k Ŵ_k)·s(r): one basis function times one number, however "
    "large p is. Spread the centres over the normalised input range, e.g. a grid over "
    "[-1, 1]³"
)
MAX_MAP_RMSE = {"wrist": 0.10, "panda": 0.12}
UNITS = {"wrist": ("N·m", "rad", "rad/s"), "panda": ("N", "m", "m/s")}


def _probe(ctx: Context, plant: str) -> Probe:
    key = f"probe_{plant}"
    if key not in ctx.state:
        rng = ctx.rng(key)
        data = wrist_data(ctx.duration, rng) if plant == "wrist" else panda_data(ctx.duration, rng)
        ctx.state[key] = probe(data)
        ctx.state[key + "_data"] = data
    pr: Probe = ctx.state[key]
    return pr


def _design(ctx: Context, plant: str) -> Design:
    key = f"design_{plant}"
    if key not in ctx.state:
        pr = _probe(ctx, plant)
        try:
            ctx.state[key] = design_from(_Guarded(ctx), pr.ranges())
        except DesignError as exc:
            raise CheckFailed(str(exc), exc.hint or "see the starter's docstrings") from None
    d: Design = ctx.state[key]
    return d


class _Guarded:
    """The student's module with its functions wrapped by :meth:`Context.fn`."""

    def __init__(self, ctx: Context) -> None:
        self._ctx = ctx

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_") or not self._ctx.has(name):
            raise AttributeError(name)
        if name in ("input_scaling", "make_centers"):
            return self._ctx.fn(name)
        return self._ctx.attr(name)


def check_p(ctx: Context) -> str:
    p = ctx.attr("P")
    if isinstance(p, bool) or not isinstance(p, int | np.integer):
        raise CheckFailed(f"P = {p!r} is not an integer", "set P to the number of nodes")
    if p < 2:
        raise CheckFailed(
            f"P = {p}: one node",
            "with p = 1, x̂_Hd = Ŵ·s(r) is one Gaussian bump scaled by one weight: it "
            "cannot represent x_Hd = x + (f + C_H ẋ)/G_H (eq. 10 for the limb (9)). The "
            "paper's p = 10 with μ_k = 0, η_k = 1 is no better: it is p = 1 in disguise",
        )
    if p > 1000:
        raise CheckFailed(f"P = {p} nodes", "keep p <= 1000 (each node costs time at 1 kHz)")
    return f"p = {p}"


def check_scaling(ctx: Context) -> str:
    dw, dp = _design(ctx, "wrist"), _design(ctx, "panda")
    return (
        f"wrist scale {np.round(dw.scale, 3).tolist()}, Panda scale "
        f"{np.round(dp.scale, 3).tolist()}"
    )


def check_centres(ctx: Context) -> str:
    d = _design(ctx, "wrist")
    c = d.centers
    diff = np.sqrt(np.sum((c[:, None, :] - c[None, :, :]) ** 2, axis=2))
    np.fill_diagonal(diff, np.inf)
    if np.all(np.ptp(c, axis=0) < 1e-9):
        raise CheckFailed(f"all {d.p} centres are the same point {np.round(c[0], 3).tolist()}",
                          COLLAPSE_HINT)  # fmt: skip
    dup = int(np.sum(np.min(diff, axis=1) < 1e-6))
    if dup:
        raise CheckFailed(
            f"{dup} of {d.p} centres coincide with another centre",
            "two nodes at the same centre (and width) are one basis function with two "
            "weights; " + COLLAPSE_HINT,
        )
    pr = _probe(ctx, "wrist")
    rt = normalised_inputs(d, pr.all_inputs)
    nearest = np.sqrt(np.min(np.sum((c[:, None, :] - rt[None, ::10, :]) ** 2, axis=2), axis=1))
    dead = int(np.sum(nearest > 3.0 * d.width))
    if dead > d.p // 2:
        raise CheckFailed(
            f"{dead} of {d.p} centres lie more than 3η from every input the wrist produced",
            "those nodes never fire; put the centres where the normalised inputs are "
            "(about [-1, 1]³ when input_scaling maps the ranges there)",
        )
    return f"{d.p} distinct centres, nearest spacing {fmt(float(np.min(diff)))}"


def check_table(ctx: Context) -> str:
    d = _design(ctx, "wrist")
    data = ctx.state["probe_wrist_data"]
    pr = _probe(ctx, "wrist")
    table = estimator_table(d, pr.x0[0], alpha_for_gain(d, pr.all_inputs), pr.dt)
    data = {**data, "estimator": {**data["estimator"], **table}}
    try:
        build(data)
    except ConfigError as exc:
        raise CheckFailed(
            f"hri_core.scenario rejects the [estimator] table: {exc}",
            "the keys are listed in scenarios/README.md ([estimator])",
        ) from None
    ctx.state["table_data"] = data
    return "the [estimator] table passes hri_core.scenario's validation"


def _saturation_hint(d: Design, pr: Probe, plant: str) -> str:
    rt = normalised_inputs(d, pr.all_inputs)
    big = np.max(np.abs(rt), axis=0)
    rng = pr.ranges()
    worst = int(np.argmax(big))
    if big[worst] > 3.0:
        lo, hi = rng[worst]
        return (
            f"input {INPUT_NAMES[worst]} spans {fmt(lo)}..{fmt(hi)} {UNITS[plant][worst]} but "
            f"your scale is {fmt(d.scale[worst])}, so r̃ reaches {fmt(big[worst])}: far "
            "outside the centres, where every s_k(r) ≈ 0 and S saturates. Choose "
            "input_scale ≈ half of each range (and the offset its middle) so that r̃ lies "
            "in about [-1, 1] — on the Panda forces are tens of N, positions tenths of m"
        )
    c = d.centers
    diff = np.sqrt(np.sum((c[:, None, :] - c[None, :, :]) ** 2, axis=2))
    np.fill_diagonal(diff, np.inf)
    return (
        f"the width η = {fmt(d.width)} is small against the spacing of your centres "
        f"({fmt(float(np.median(np.min(diff, axis=1))))}): between the centres every s_k "
        "≈ 0. Use η about the spacing of the centres"
    )


def _check_basis(ctx: Context, plant: str) -> str:
    d = _design(ctx, plant)
    pr = _probe(ctx, plant)
    R = pr.all_inputs
    sat = saturation(d, R)
    if sat > 0.05:
        raise CheckFailed(
            f"{100 * sat:.0f} % of the {plant}'s inputs lie outside every receptive field "
            f"(max_k s_k(r) < 0.01)",
            _saturation_hint(d, pr, plant),
        )
    rank = effective_rank(features(d, R))
    if rank < 4:
        rt = normalised_inputs(d, R)
        span = float(np.max(np.ptp(rt, axis=0)))
        if np.ptp(d.centers, axis=0).max() < 1e-9:
            hint = COLLAPSE_HINT
        elif span < 0.05:
            hint = (
                f"your normalised inputs span only {fmt(span)} (input_scale too large?): "
                "every input sits at the same point of every Gaussian"
            )
        elif d.width > 2.0 * span:
            hint = (
                f"the width η = {fmt(d.width)} is much larger than the span of your "
                f"normalised inputs ({fmt(span)}): all basis functions look alike (a "
                "near-collapse); use η about the spacing of the centres"
            )
        else:
            hint = COLLAPSE_HINT
        raise CheckFailed(
            f"the basis has effective rank {rank} on the {plant}'s inputs (need >= 4 for a "
            "constant and three slopes)",
            hint,
        )
    return f"{100 * sat:.1f} % saturated, effective rank {rank} of {d.p}"


def check_basis_panda(ctx: Context) -> str:
    return _check_basis(ctx, "panda")


def check_basis_wrist(ctx: Context) -> str:
    return _check_basis(ctx, "wrist")


def _check_map(ctx: Context, plant: str) -> str:
    d = _design(ctx, plant)
    pr = _probe(ctx, plant)
    err = map_rmse(d, pr)
    limit = MAX_MAP_RMSE[plant]
    if err > limit:
        raise CheckFailed(
            f"ŴᵀS(r) can represent the hidden {plant} human's x_Hd only to "
            f"{100 * err:.1f} % RMS of its spread (need < {100 * limit:.0f} %)",
            "more nodes along the inputs that vary, a width about the centre spacing, "
            "and inputs scaled to about [-1, 1]",
        )
    return f"intention-map RMSE {100 * err:.1f} % of the spread of x_Hd (limit {100 * limit:.0f} %)"


def check_map_wrist(ctx: Context) -> str:
    return _check_map(ctx, "wrist")


def check_map_panda(ctx: Context) -> str:
    return _check_map(ctx, "panda")


def check_closed_loop(ctx: Context) -> str:
    data = ctx.state["table_data"]
    res = run(data).summary()["lanes"]
    pr = _probe(ctx, "wrist")
    f_fix, f_int = res["fixed"]["rms_force"], res["intent"]["rms_force"]
    e = res["intent"]["estimation_rmse"]
    sp = spread(pr)
    if e is None or not np.isfinite(e) or f_int > 0.5 * f_fix or e > sp:
        raise CheckFailed(
            f"closed loop on the hidden wrist motion: RMS torque {fmt(f_int)} N·m (fixed "
            f"rest {fmt(f_fix)}), estimation RMSE {fmt(e) if e is not None else '—'} rad "
            f"(spread of x_Hd {fmt(sp)} rad)",
            "the intent lane must need at most half the fixed lane's torque and x̂_Hd must "
            "stay within the spread of x_Hd; a basis that saturates or collapses leaves "
            "x̂_Hd behind",
        )
    return (
        f"closed loop: RMS torque {fmt(f_int)} N·m vs {fmt(f_fix)} N·m fixed rest; "
        f"estimation RMSE {fmt(e)} rad ({100 * e / sp:.0f} % of the spread)"
    )


BUILT = "input scaling and centres can be built"
TABLE = "the [estimator] table validates"
CHECKS = [
    Check("number of nodes p", check_p),
    Check(BUILT, check_scaling),
    Check("centres are distinct and see the data", check_centres, ("number of nodes p", BUILT)),
    Check(TABLE, check_table, (BUILT,)),
    Check("no saturation or collapse on the Panda (forces in N)", check_basis_panda, (BUILT,)),
    Check("no saturation or collapse on the wrist", check_basis_wrist, (BUILT,)),
    Check("intention-map RMSE, hidden wrist human", check_map_wrist, (BUILT,)),
    Check("intention-map RMSE, hidden Panda human", check_map_panda, (BUILT,)),
    Check("closed loop with your design (hidden wrist motion)", check_closed_loop, (TABLE,)),
]
