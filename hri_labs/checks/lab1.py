"""Lab 1: the human limb (8)/(9) and the fixed-rest target impedance (7).

The student writes ``limb_force(x_Hd, x, xd, xdd, G_H, C_H, M_H)`` and
``predict_fixed_rest_force(t, x, xd, xdd, x0, M_d, C_d, G_d)``. Hidden checks: random
inputs compared with the simulator's own limb kernel and with (7); a headless run with
random impedance values whose telemetry both functions must explain. A wrong answer is
decomposed by least squares into its coefficients on x_Hd, x, ẋ, ẍ, x0, so the hint can
name the wrong term (sign of the spring, missing inertia, wrong rest position, ...).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hri_core.limb import limb_force as limb_kernel

from ..common import as_array, fmt, rms, run, wrist_data
from ..context import Check, Context
from ..errors import CheckFailed

REST_HINT = (
    "with a fixed rest the target spring is G_d (x − x0): x0, the start position, for all "
    "t — not the human's target x_Hd(t), not the current x"
)


def _fit(A: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares coefficients of ``y`` on the columns of ``A`` and the relative
    residual (0 when ``y`` is exactly such a combination)."""
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    res = y - A @ coef
    return coef, rms(res) / max(rms(y), 1e-300)


def _close(u: float, v: float, scale: float) -> bool:
    return abs(u - v) <= 1e-6 * scale


# ---------------------------------------------------------------------------- limb (8)
def _limb_ref(x_Hd: np.ndarray, x: np.ndarray, xd: np.ndarray, xdd: np.ndarray, g: float,
              c: float, m: float) -> np.ndarray:  # fmt: skip
    """The simulator's own limb kernel (no force cap), one sample per "axis"."""
    n = x.shape[0]
    gains = np.ascontiguousarray(np.vstack([np.full(n, m), np.full(n, c), np.full(n, g)]))
    out = np.zeros(n)
    limb_kernel(gains, x_Hd.copy(), x.copy(), xd.copy(), xdd.copy(), 1e300, out)
    return out


def _limb_hint(coef: np.ndarray, g: float, c: float, m: float) -> str:
    a, b, cv, d, e = (float(v) for v in coef)
    s = max(g, c, m, 1.0)
    if all(_close(u, v, s) for u, v in zip((a, b, cv, d), (-g, g, c, m), strict=True)):
        return (
            "every sign is flipped: f is the force of the human ON the robot (eq. 4, 8). "
            "Which way does the limb pull the handle when x_Hd lies ahead of x, and which "
            "way do its damping and inertia act?"
        )
    hints = []
    if not (_close(a, g, s) and _close(b, -g, s)):
        if _close(a, -g, s) and _close(b, g, s):
            hints.append(
                "the spring term has the wrong sign: the limb pulls the handle toward the "
                "intention, +G_H (x_Hd − x), so f > 0 when x_Hd lies ahead of x (eq. 8)"
            )
        elif _close(a, 0.0, s) and _close(b, -g, s):
            hints.append(
                "x_Hd is missing: the spring stretches between the intended position and "
                "the handle, G_H (x_Hd − x)"
            )
        elif _close(a, g, s) and _close(b, 0.0, s):
            hints.append("−x is missing from the spring term G_H (x_Hd − x)")
        elif _close(a, -b, s):
            hints.append(
                f"the spring coefficient is {fmt(a)} but G_H = {fmt(g)} (swapped G_H and C_H?)"
            )
        else:
            hints.append(
                f"the spring part is {fmt(a)}·x_Hd {fmt(b):+}·x; eq. (8) needs G_H·(x_Hd − x)"
            )
    if not _close(cv, -c, s):
        if _close(cv, c, s):
            hints.append("the damping term has the wrong sign: −C_H ẋ resists the motion")
        elif _close(cv, 0.0, s):
            hints.append("the damping term −C_H ẋ is missing")
        else:
            hints.append(f"the ẋ coefficient is {fmt(cv)}, expected −C_H = {fmt(-c)}")
    if not _close(d, -m, s):
        if _close(d, 0.0, s):
            hints.append(
                "the inertia term −M_H ẍ is missing: eq. (8) has it; (9) is (8) with M_H = 0"
            )
        elif _close(d, m, s):
            hints.append("the inertia term has the wrong sign: −M_H ẍ")
        else:
            hints.append(f"the ẍ coefficient is {fmt(d)}, expected −M_H = {fmt(-m)}")
    if not _close(e, 0.0, s):
        hints.append(f"there is a constant offset of {fmt(e)}")
    return "; ".join(hints) or "compare term by term with eq. (8)"


def check_limb_random(ctx: Context) -> str:
    limb = ctx.fn("limb_force")
    rng = ctx.rng("limb_random")
    worst = 0.0
    for _ in range(3):
        g, c, m = (
            float(rng.uniform(1, 300)),
            float(rng.uniform(0.1, 20)),
            float(rng.uniform(0.05, 2)),
        )
        n = 48
        x_Hd, x, xd, xdd = (rng.normal(0.0, 1.0, n) for _ in range(4))
        want = _limb_ref(x_Hd, x, xd, xdd, g, c, m)
        got = as_array(limb(x_Hd.copy(), x.copy(), xd.copy(), xdd.copy(), g, c, m), (n,),
                       "limb_force")  # fmt: skip
        err = float(np.max(np.abs(got - want))) / max(float(np.max(np.abs(want))), 1e-12)
        worst = max(worst, err)
        if err > 1e-9:
            A = np.column_stack([x_Hd, x, xd, xdd, np.ones(n)])
            coef, resid = _fit(A, got)
            if resid > 1e-6:
                hint = (
                    "your f is not a linear combination of x_Hd, x, ẋ, ẍ, but eq. (8) is "
                    "linear in each of them: no abs, squares or clipping"
                )
            else:
                hint = _limb_hint(coef, g, c, m)
            ctx.state["limb_hint"] = hint
            raise CheckFailed(
                f"with G_H = {fmt(g)}, C_H = {fmt(c)}, M_H = {fmt(m)} your force differs "
                f"from eq. (8) by {100 * err:.3g} % of its size",
                hint,
            )
    return f"matches the simulator's limb (8) on 3 random input sets (max rel. error {worst:.1e})"


def check_limb_scalar(ctx: Context) -> str:
    limb = ctx.fn("limb_force")
    rng = ctx.rng("limb_scalar")
    g, c = float(rng.uniform(1, 10)), float(rng.uniform(0.05, 1))
    vals = [float(v) for v in rng.normal(0, 1, 4)]
    got = as_array(limb(*vals, g, c, 0.0), (1,), "limb_force with floats")[0]
    want = -c * vals[2] + g * (vals[0] - vals[1])
    if abs(got - want) > 1e-9 * max(1.0, abs(want)):
        raise CheckFailed(
            f"limb_force({', '.join(fmt(v) for v in vals)}, G_H={fmt(g)}, C_H={fmt(c)}, "
            f"M_H=0) returned {fmt(got)}, eq. (9) gives {fmt(want)}",
            ctx.state.get("limb_hint", "with M_H = 0, (8) becomes (9): which term drops out?"),
        )
    return "M_H = 0 gives eq. (9), and plain floats work"


# ------------------------------------------------------------------------ target model (7)
def _pred_ref(x: np.ndarray, xd: np.ndarray, xdd: np.ndarray, x0: float, m: float, c: float,
              g: float) -> np.ndarray:  # fmt: skip
    return m * xdd + c * xd + g * (x - x0)


def _pred_hint(coef: np.ndarray, m: float, c: float, g: float) -> str:
    a, b, k, k0, e = (float(v) for v in coef)
    s = max(m, c, g, 1.0)
    if all(_close(u, v, s) for u, v in zip((a, b, k, k0), (-m, -c, -g, g), strict=True)):
        return (
            "every sign is flipped: (7) reads M_d ë + C_d ė + G_d e = f with e = x − x_d, "
            "and f is the force the human applies: put x_d = x0 into it term by term"
        )
    hints = []
    if not _close(a, m, s):
        if _close(a, 0.0, s):
            hints.append(
                "the inertia term is missing: M_d (ẍ − ẍ_d) with a fixed rest (ẍ_d = 0) "
                "leaves M_d ẍ — the human also accelerates the target inertia"
            )
        elif _close(a, -m, s):
            hints.append("the inertia term has the wrong sign: +M_d ẍ")
        else:
            hints.append(f"the ẍ coefficient is {fmt(a)}, expected M_d = {fmt(m)}")
    if not _close(b, c, s):
        if _close(b, 0.0, s):
            hints.append("the damping term C_d ẋ is missing")
        elif _close(b, -c, s):
            hints.append("the damping term has the wrong sign: +C_d ẋ")
        else:
            hints.append(f"the ẋ coefficient is {fmt(b)}, expected C_d = {fmt(c)}")
    if not (_close(k, g, s) and _close(k0, -g, s)):
        if _close(k, -g, s) and _close(k0, g, s):
            hints.append(
                "the spring term has the wrong sign: +G_d (x − x0) — the target spring "
                "pulls the handle back toward x0, so holding x > x0 takes f > 0"
            )
        elif _close(k, g, s) and _close(k0, 0.0, s):
            hints.append(
                "the spring is measured from 0, not from the rest position x0: " + REST_HINT
            )
        elif _close(k, 0.0, s) and _close(k0, 0.0, s):
            hints.append(
                "there is no spring term (or its rest moves with x, so it never "
                "stretches): " + REST_HINT
            )
        else:
            hints.append(
                f"the spring part is {fmt(k)}·x {fmt(k0):+}·x0; expected G_d·(x − x0): " + REST_HINT
            )
    if not _close(e, 0.0, s):
        hints.append(f"there is a constant offset of {fmt(e)} (a rest other than x0?)")
    return "; ".join(hints) or "compare term by term with eq. (7)"


def check_predict_random(ctx: Context) -> str:
    pred = ctx.fn("predict_fixed_rest_force")
    rng = ctx.rng("predict_random")
    m, c = float(rng.uniform(0.05, 3.0)), float(rng.uniform(0.5, 40.0))
    g = float(rng.uniform(0.2, 0.9)) * c * c / (4.0 * m)
    n = 40
    rows: list[np.ndarray] = []
    outs: list[np.ndarray] = []
    worst = 0.0
    for _ in range(4):
        t = np.arange(n) * 1e-3
        x, xd, xdd = (rng.normal(0.0, 1.0, n) for _ in range(3))
        x0 = float(rng.normal(0.0, 1.0))
        want = _pred_ref(x, xd, xdd, x0, m, c, g)
        got = as_array(
            pred(t, x.copy(), xd.copy(), xdd.copy(), x0, m, c, g), (n,), "predict_fixed_rest_force"
        )
        worst = max(worst, float(np.max(np.abs(got - want))) / float(np.max(np.abs(want))))
        rows.append(np.column_stack([xdd, xd, x, np.full(n, x0), np.ones(n)]))
        outs.append(got)
    if worst > 1e-9:
        coef, resid = _fit(np.vstack(rows), np.concatenate(outs))
        if resid > 1e-6:
            hint = "your prediction is not a linear combination of ẍ, ẋ, x and x0; " + REST_HINT
        else:
            hint = _pred_hint(coef, m, c, g)
        ctx.state["predict_hint"] = hint
        raise CheckFailed(
            f"with M_d = {fmt(m)}, C_d = {fmt(c)}, G_d = {fmt(g)} your prediction differs "
            f"from eq. (7) by up to {100 * worst:.3g} % of its size",
            hint,
        )
    return f"matches eq. (7) with x_d = x0 on 4 random input sets (max rel. error {worst:.1e})"


# ---------------------------------------------------------------------- against a real run
def _hidden_run(ctx: Context) -> dict[str, Any]:
    if "run" not in ctx.state:
        rng = ctx.rng("hidden_run")
        d = wrist_data(ctx.duration, rng)
        m, c = float(rng.uniform(0.02, 0.06)), float(rng.uniform(0.5, 1.4))
        g = float(min(3.0, rng.uniform(0.3, 0.9) * c * c / (4 * m)))
        d["impedance"] = {"M_d": [m], "C_d": [c], "G_d": [g]}
        d["limb"]["M_H"] = [float(rng.uniform(0.001, 0.003))]
        res = run(d)
        lane = res.lanes["fixed"]
        ok = np.isfinite(lane["xdd"][:, 0])
        xdd = lane["xdd"][:, 0]
        # the plant carries the hand's mass: the force at the handle is the limb's own
        # force minus M_H ẍ with the acceleration of the same row, i.e. eq. (8) (lane.py)
        ctx.state["run"] = {
            "t": lane.t[ok],
            "x": lane["x"][ok, 0],
            "xd": lane["xd"][ok, 0],
            "xdd": xdd[ok],
            "xdd_f": xdd[ok],
            "x_Hd": lane["x_Hd"][ok, 0],
            "f": lane["f"][ok, 0],
            "x0": float(lane["x"][0, 0]),
            "imp": (m, c, g),
            "limb": tuple(float(d["limb"][k][0]) for k in ("G_H", "C_H", "M_H")),
        }
    return ctx.state["run"]


def check_limb_telemetry(ctx: Context) -> str:
    limb = ctx.fn("limb_force")
    limb(np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2), 1.0, 1.0, 0.0)  # fail fast
    r = _hidden_run(ctx)
    g, c, m = r["limb"]
    n = r["x"].shape[0]
    got = as_array(
        limb(r["x_Hd"].copy(), r["x"].copy(), r["xd"].copy(), r["xdd_f"].copy(), g, c, m),
        (n,),
        "limb_force",
    )
    err = rms(got - r["f"]) / rms(r["f"])
    if err > 1e-6:
        raise CheckFailed(
            f"on a {ctx.duration:g} s wrist run your limb force misses the simulated force "
            f"by {100 * err:.3g} % (RMS)",
            ctx.state.get("limb_hint", "compare term by term with eq. (8)"),
        )
    return f"reproduces the simulated human's torque over {n} steps (RMS error {err:.1e})"


def check_predict_telemetry(ctx: Context) -> str:
    pred = ctx.fn("predict_fixed_rest_force")
    pred(np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2), 0.0, 1.0, 1.0, 0.0)  # fail fast
    r = _hidden_run(ctx)
    m, c, g = r["imp"]
    n = r["x"].shape[0]
    got = as_array(
        pred(r["t"].copy(), r["x"].copy(), r["xd"].copy(), r["xdd"].copy(), r["x0"], m, c, g),
        (n,),
        "predict_fixed_rest_force",
    )
    f = r["f"]
    ref_err = rms(_pred_ref(r["x"], r["xd"], r["xdd"], r["x0"], m, c, g) - f) / rms(f)
    err = rms(got - f) / rms(f)
    if err > 1.05 * ref_err + 1e-9:
        raise CheckFailed(
            f"on a wrist run with M_d = {fmt(m)}, C_d = {fmt(c)}, G_d = {fmt(g)} your "
            f"prediction misses the measured torque by {100 * err:.3g} % (RMS); eq. (7) "
            f"with x_d = x0 misses it by {100 * ref_err:.3g} % (that rest is the inner "
            "loop's impedance error w)",
            ctx.state.get("predict_hint", "compare term by term with eq. (7)"),
        )
    return (
        f"explains the fixed-rest lane's torque to {100 * err:.2g} % RMS (the remainder is "
        "the inner loop's impedance error w)"
    )


CHECKS = [
    Check("limb force (8) on random inputs", check_limb_random),
    Check("limb force (9): M_H = 0, plain floats", check_limb_scalar),
    Check("fixed-rest target model (7) on random inputs", check_predict_random),
    Check("limb force against a headless run's telemetry", check_limb_telemetry),
    Check("fixed-rest prediction against a headless run's telemetry", check_predict_telemetry),
]
