"""Lab 2: the update law (17)/(18) with the derived sign, α per second, and the dead zone
of Remark 5.

The student writes ``update_weights(W, S, f, alpha, dt, dead_zone=0.0)`` → Ŵ(t + dt).
Hidden checks: unit checks on random inputs at several sample times (the ratio of the
student's step to dt·α·f·S identifies a flipped sign, a missing dt or a division by
dt), the dead zone, an ideal 1-DOF loop (the robot is exactly at x̂_Hd, f = G_H (x_Hd −
x)), and the real wrist with its adaptive inner loop, driven by a Python-level estimator
that calls the student's function every step (it reproduces the compiled intent lane
exactly when the function is right).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hri_core.limb import limb_force
from hri_core.rbfnn import Estimator, RbfParams, rbf_features
from hri_core.run import build_lanes

from ..common import as_array, build, fmt, rms, wrist_data
from ..context import Check, Context
from ..errors import CheckFailed

SIGN_HINT = (
    "your update has the sign of eq. (17) as printed. (14)-(15) differentiate f with "
    "respect to the true x_Hd, but the robot changes f only through its own motion toward "
    "x̂_Hd: work out ∂f/∂x̂_Hd from eq. (9) and redo the steepest descent of E = ½ f². "
    "Check the result: when the human pulls ahead (f > 0), which way must x̂_Hd move?"
)
NO_DT_HINT = (
    "your step is 1/dt times too large (1000× at 1 kHz): α is a rate per second "
    "[position/(force·s)], and (18) integrates over time — how much time does one sample "
    "cover? (The paper's α = 0.01 is a per-sample value; here α is given per second.)"
)
DIV_DT_HINT = (
    "your step is 1/dt² too large: dt ended up in the denominator. (18) integrates a rate "
    "per second over one sample"
)
DT2_HINT = (
    "your step is dt times too small: dt appears twice. α is already per second; convert "
    "it to one sample only once"
)
TINY_HINT = (
    "with dead_zone = 0 the adaptation never pauses: is there a threshold, a rounding or a "
    "clipping of f of your own in the update? Only the dead_zone argument may stop it"
)
CANDIDATES = (
    ("ok", lambda dt: 1.0, ""),
    ("sign", lambda dt: -1.0, SIGN_HINT),
    ("no_dt", lambda dt: 1.0 / dt, NO_DT_HINT),
    ("no_dt+sign", lambda dt: -1.0 / dt, NO_DT_HINT + "; and " + SIGN_HINT),
    ("div_dt", lambda dt: 1.0 / dt**2, DIV_DT_HINT),
    ("div_dt+sign", lambda dt: -1.0 / dt**2, DIV_DT_HINT + "; and " + SIGN_HINT),
    ("dt2", lambda dt: dt, DT2_HINT),
    ("dt2+sign", lambda dt: -dt, DT2_HINT + "; and " + SIGN_HINT),
)


def ref_update(
    W: np.ndarray, S: np.ndarray, f: float, alpha: float, dt: float, dead_zone: float = 0.0
) -> np.ndarray:
    return W + dt * alpha * f * S if abs(f) >= dead_zone else W.copy()


def _call(ctx: Context, W: np.ndarray, S: np.ndarray, f: float, alpha: float, dt: float,
          **kw: Any) -> np.ndarray:  # fmt: skip
    upd = ctx.fn("update_weights")
    return as_array(upd(W.copy(), S.copy(), float(f), float(alpha), float(dt), **kw),
                    W.shape, "update_weights")  # fmt: skip


def check_signature(ctx: Context) -> str:
    assert ctx.sub is not None
    params = ctx.sub.params("update_weights")
    if params is None:
        return "signature not inspectable; accepted"
    p = next((q for q in params if q.name == "dead_zone"), None)
    if p is None:
        raise CheckFailed(
            "update_weights has no parameter dead_zone",
            "add it as an optional last parameter: def update_weights(W, S, f, alpha, dt, "
            "dead_zone=0.0) (Remark 5)",
        )
    if not p.has_default or isinstance(p.default, bool) or p.default != 0:
        raise CheckFailed(
            f"dead_zone has default {p.default!r}",
            "give it the default 0.0: without a dead zone the adaptation never pauses",
        )
    return "update_weights(W, S, f, alpha, dt, dead_zone=0.0)"


def check_returns(ctx: Context) -> str:
    rng = ctx.rng("returns")
    W, S = rng.normal(0, 1, 10), rng.uniform(0, 1, 10)
    W_in = W.copy()
    upd = ctx.fn("update_weights")
    out = upd(W_in, S.copy(), 0.5, 10.0, 1e-3)
    if out is None:
        raise CheckFailed(
            "update_weights returned None",
            "return the new weights Ŵ(t + dt) (a new array: `return W + ...`)",
        )
    as_array(out, W.shape, "update_weights")
    return "returns a (p,) array of new weights"


def check_step(ctx: Context) -> str:
    rng = ctx.rng("step")
    trials = []
    for dt in (1e-3, 5e-4, 2e-3, 1e-3):
        p = int(rng.choice([5, 10, 27]))
        W, S = rng.normal(0, 1, p), rng.uniform(0.05, 1, p)
        f = float(rng.uniform(0.1, 2.0) * rng.choice([-1, 1]))
        alpha = float(rng.uniform(1.0, 50.0))
        got = _call(ctx, W, S, f, alpha, dt) - W
        want = dt * alpha * f * S
        trials.append((dt, f, alpha, got, want))
    for dt, f, alpha, got, want in trials:
        cos = float(got @ want) / (np.linalg.norm(got) * np.linalg.norm(want) + 1e-300)
        if np.linalg.norm(got) < 1e-14 * np.linalg.norm(want):
            raise CheckFailed(
                f"with f = {fmt(f)}, α = {fmt(alpha)}, dt = {dt:g} the weights did not change",
                "with the default dead_zone = 0 the update never pauses; compare |f| (not "
                "f) with the dead zone: a negative force must adapt too"
                if f < 0
                else "with the default dead_zone = 0 the update never pauses: what does "
                "(18) add over one sample?",
            )
        if abs(abs(cos) - 1.0) > 1e-9:
            raise CheckFailed(
                f"your change of Ŵ does not point along S(r) (cosine {cos:.4f})",
                "in eq. (17) every weight moves in proportion to its own basis value s_k(r); "
                "does your step depend on Ŵ itself?",
            )
    ratios = [(dt, float(got @ want) / float(want @ want)) for dt, _, _, got, want in trials]
    for name, k_of, hint in CANDIDATES:
        if all(abs(k - k_of(dt)) <= 1e-6 * abs(k_of(dt)) for dt, k in ratios):
            if name == "ok":
                return "ΔŴ = dt·α·f·S at dt = 0.5, 1 and 2 ms, random p, f, α"
            ctx.state["diagnosis"] = name
            dt, k = ratios[0]
            raise CheckFailed(f"your ΔŴ is {k:.4g} × dt·α·f·S at dt = {dt:g} s", hint)
    dt, k = ratios[0]
    ks = ", ".join(f"{k:.4g} (dt = {dt:g})" for dt, k in ratios)
    ctx.state["diagnosis"] = "other"
    raise CheckFailed(
        f"your ΔŴ is {ks} × dt·α·f·S",
        "it should be exactly 1 at every dt. Does your step scale linearly with f, α and "
        "dt, and keep f's sign?",
    )


TINY_FORCES = (1e-4, -3e-3, 0.0199, -0.049, 0.3, 7.0, -40.0)  # [force unit]


def check_all_forces(ctx: Context) -> str:
    """Every |f| > 0 adapts, linearly in f, when dead_zone = 0: a hidden threshold or a
    clipping of f is found at any run length."""
    rng = ctx.rng("all_forces")
    p, dt, alpha = 10, 1e-3, float(rng.uniform(2.0, 20.0))
    W, S = rng.normal(0, 1, p), rng.uniform(0.05, 1, p)
    ks = []
    for f in TINY_FORCES:
        f = f * float(rng.uniform(0.9, 1.0))
        want = dt * alpha * f * S
        got = _call(ctx, W, S, f, alpha, dt) - W
        if np.allclose(got, 0.0, rtol=0, atol=1e-18):
            raise CheckFailed(f"with f = {f:.3g} and dead_zone = 0 the weights did not change",
                              TINY_HINT)  # fmt: skip
        k = float(got @ want) / float(want @ want)
        ks.append(k)
        if abs(k - 1.0) > 1e-6:
            raise CheckFailed(
                f"with f = {f:.3g} your ΔŴ is {k:.4g} × dt·α·f·S (exactly 1 at the forces "
                "of the check above)",
                TINY_HINT,
            )
    return (
        f"adapts at every |f| from {min(map(abs, TINY_FORCES)):g} to {max(map(abs, TINY_FORCES)):g}"
    )


def check_dead_zone(ctx: Context) -> str:
    rng = ctx.rng("dead_zone")
    p = 10
    W, S = rng.normal(0, 1, p), rng.uniform(0.05, 1, p)
    dz, alpha, dt = 0.3, 10.0, 1e-3
    for f in (0.1, -0.1, -0.29):
        got = _call(ctx, W, S, f, alpha, dt, dead_zone=dz)
        if np.allclose(got, 0.0) and not np.allclose(W, 0.0):
            raise CheckFailed(
                f"with |f| = {abs(f):g} inside the dead zone {dz:g} the weights were set to 0",
                "pausing the adaptation (Remark 5) keeps Ŵ as it is (Ŵ̇ = 0); it does "
                "not reset it — that would throw away the learned intention",
            )
        if not np.allclose(got, W, rtol=0, atol=1e-15):
            raise CheckFailed(
                f"with f = {f:g} inside the dead zone {dz:g} the weights still changed",
                "Remark 5: the adaptation is switched off while |f| < dead_zone; return Ŵ "
                "unchanged then",
            )
    for f in (0.5, -0.5, -2.0, 0.301):
        got = _call(ctx, W, S, f, alpha, dt, dead_zone=dz)
        if np.allclose(got, W, rtol=0, atol=1e-15):
            hint = (
                "compare |f| with the dead zone: the paper writes f_i < f̲_i, but a human "
                "pulling backwards (f < 0) is just as far from x̂_Hd"
                if f < 0
                else "outside the dead zone the normal update applies"
            )
            raise CheckFailed(
                f"with f = {f:g} outside the dead zone {dz:g} the weights did not change", hint
            )
        want = _call(ctx, W, S, f, alpha, dt)  # your own step without a dead zone
        if not np.allclose(got, want, rtol=1e-9, atol=1e-15):
            raise CheckFailed(
                f"with f = {f:g} outside the dead zone {dz:g} the step differs from your "
                "step without a dead zone",
                "outside the dead zone the update is the normal one (do not subtract the "
                "dead zone from f)",
            )
    return "pauses for |f| < dead_zone (both signs), the normal step outside"


# ----------------------------------------------------------------------- closed loops
def _features(p: int) -> tuple[Estimator, np.ndarray]:
    est = Estimator(RbfParams(p=p, centers="paper"), 1, 1e-3)
    return est, np.zeros(p)


def _ideal_loop(ctx: Context, dead_zone: float, name: str, update: Any = None) -> dict[str, Any]:
    """An ideal inner loop: the handle is exactly at the rest position x_d, which follows
    x̂_Hd = ŴᵀS as the lanes build it (ẋ_d = Ŵ̇ᵀS + ω_c (x̂_Hd − x_d), rbfnn point 4);
    the human is eq. (9) without damping, f = G_H (x_Hd − x). ``update`` defaults to the
    submission's function."""
    rng = ctx.rng(name)
    upd = ctx.fn("update_weights") if update is None else update
    dt, omega_c = 1e-3, 2.0
    T = ctx.duration
    n = round(T / dt)
    g_h, alpha = float(rng.uniform(2.0, 6.0)), float(rng.uniform(5.0, 10.0))
    amp = float(rng.uniform(0.3, 0.6))
    t = np.arange(n) * dt
    s = np.clip((t - 0.1 * T) / (0.4 * T), 0.0, 1.0)
    x_Hd = amp * (10 * s**3 - 15 * s**4 + 6 * s**5)  # min-jerk reach, then hold
    est, S = _features(10)
    x, v = 0.0, 0.0
    W = np.zeros(10)
    xs = np.full(n, np.nan)
    fs = np.full(n, np.nan)
    dW = np.full(n, np.nan)
    s_max = np.full(n, np.nan)
    r = np.zeros(3)
    diverged_at = None
    for k in range(n):
        f = g_h * (x_Hd[k] - x)
        r[0], r[1], r[2] = f, x, v
        rbf_features(r, est.centers, est.inv_width2, est.inv_scale, est.offset[0], False, S)
        x_hat = float(W @ S)
        out = upd(W.copy(), S.copy(), float(f), alpha, dt, dead_zone=dead_zone)
        W_new = as_array(out, (10,), "update_weights")
        dW[k] = float(np.max(np.abs(W_new - W)))
        s_max[k] = float(np.max(S))
        v = float((W_new - W) @ S) / dt + omega_c * (x_hat - x)
        W = W_new
        x += dt * v
        xs[k], fs[k] = x, f
        if not np.isfinite(x) or abs(x) > 100.0:
            diverged_at = float(t[k])
            break
    return {
        "t": t,
        "x": xs,
        "f": fs,
        "dW": dW,
        "s_max": s_max,
        "x_Hd": x_Hd,
        "G_H": g_h,
        "alpha": alpha,
        "diverged_at": diverged_at,
        "amp": amp,
    }


def _divergence_hint(ctx: Context, what: str) -> str:
    diag = ctx.state.get("diagnosis", "")
    if "sign" in diag:
        return SIGN_HINT
    if "no_dt" in diag or "div_dt" in diag:
        return (
            "the discrete update overshoots: at 1 kHz the per-step gain α·G_H·SᵀS·dt is "
            "≈ 0.3 with α per second, but 1000× (or 10⁶×) larger when dt is missing (or "
            "divided by): the estimate jumps past x_Hd and oscillates ever wider. "
            + (NO_DT_HINT if "no_dt" in diag else DIV_DT_HINT)
        )
    return f"the {what} did not follow the human; see the unit checks above"


def check_ideal_loop(ctx: Context) -> str:
    res = _ideal_loop(ctx, 0.0, "ideal_loop")
    if res["diverged_at"] is not None:
        raise CheckFailed(
            f"ideal 1-DOF loop (G_H = {fmt(res['G_H'])}, α = {fmt(res['alpha'])}): "
            f"x̂_Hd ran away (|x̂_Hd| > 100 rad at t = {res['diverged_at']:.3f} s)",
            _divergence_hint(ctx, "ideal loop"),
        )
    err = rms(res["x"] - res["x_Hd"])
    ref = _ideal_loop(ctx, 0.0, "ideal_loop", ref_update)
    ref_err = rms(ref["x"] - ref["x_Hd"])
    if err > 1.2 * ref_err + 1e-4 * res["amp"]:
        raise CheckFailed(
            f"ideal 1-DOF loop: x̂_Hd misses the human's x_Hd by {fmt(err)} rad RMS "
            f"({100 * err / res['amp']:.2g} % of the reach; the reference update: "
            f"{fmt(ref_err)} rad)",
            _divergence_hint(ctx, "ideal loop"),
        )
    return (
        f"the estimate follows a {res['amp']:.2f} rad reach within {fmt(err)} rad RMS "
        f"(G_H = {fmt(res['G_H'])}, α = {fmt(res['alpha'])})"
    )


def check_ideal_dead_zone(ctx: Context) -> str:
    dz = 0.05
    res = _ideal_loop(ctx, dz, "ideal_dead_zone")
    if res["diverged_at"] is not None:
        raise CheckFailed(
            f"ideal loop with dead zone {dz:g}: x̂_Hd ran away", _divergence_hint(ctx, "loop")
        )
    hold = res["t"] >= 0.6 * ctx.duration
    f_hold = np.abs(res["f"][hold])
    x_hold = res["x"][hold]
    ref = _ideal_loop(ctx, dz, "ideal_dead_zone", ref_update)  # the same draw, eq. (18)
    ref_max = float(np.max(np.abs(ref["f"][hold])))
    if f_hold.max() > max(dz * 1.02, 1.02 * ref_max) + 1e-9:
        raise CheckFailed(
            f"ideal loop with dead zone {dz:g} N·m: while the human holds still, |f| stays "
            f"up to {fmt(f_hold.max())} N·m (with (18) and the dead zone: {fmt(ref_max)})",
            "outside the dead zone the adaptation must go on until |f| < dead_zone",
        )
    ok = np.isfinite(res["dW"]) & (res["s_max"] > 1e-6)  # where S(r) has not underflowed
    f_all, dW = np.abs(res["f"][ok]), res["dW"][ok]
    if np.any(dW[f_all < dz] > 0.0):
        raise CheckFailed(
            f"ideal loop with dead zone {dz:g} N·m: Ŵ changed at "
            f"{int(np.sum(dW[f_all < dz] > 0))} steps where |f| < dead_zone",
            "inside the dead zone Ŵ must stay constant (Remark 5)",
        )
    if np.any(dW[f_all >= 1.001 * dz] == 0.0):
        raise CheckFailed(
            f"ideal loop with dead zone {dz:g} N·m: Ŵ stood still at "
            f"{int(np.sum(dW[f_all >= 1.001 * dz] == 0))} steps where |f| > dead_zone",
            "outside the dead zone the adaptation goes on (compare |f|, not f)",
        )
    return (
        f"adaptation stops once |f| < {dz:g} N·m: the estimate settles "
        f"{fmt(abs(res['x_Hd'][-1] - x_hold[-1]))} rad short of x_Hd (≤ dead_zone/G_H = "
        f"{fmt(dz / res['G_H'])})"
    )


def run_wrist_python_estimator(data: dict[str, Any], update: Any) -> dict[str, Any]:
    """Both lanes of a wrist scenario plus a third lane whose rest position comes from a
    Python estimator that calls ``update`` every step (the compiled intent lane's
    estimator (12)-(18) with the complementary rest trajectory, step for step)."""
    sc = build(data)
    steps = max(1, round(sc.duration / sc.dt))
    lanes = build_lanes(sc, steps)
    py = build_lanes(sc, steps)["fixed"]  # a fixed-rest lane whose rest we drive
    dt = sc.dt
    x0 = tuple(float(v) for v in lanes["fixed"].x0)
    t = np.arange(steps) * dt
    x_Hd = np.ascontiguousarray(sc.intention(x0).sample(t))
    est = lanes["intent"].estimator
    prm = est.params
    alpha = float(prm.sign * prm.alpha)
    S = np.zeros(prm.p)
    r = np.zeros(3)
    f = np.zeros(1)

    def feats() -> np.ndarray:
        rbf_features(r, est.centers, est.inv_width2, est.inv_scale, est.offset[0],
                     prm.normalized_basis, S)  # fmt: skip
        return S

    r[:] = (0.0, x0[0], 0.0)
    S0 = feats().copy()
    W = x0[0] * S0 / float(S0 @ S0)
    x_d = float(W @ S0)
    ref = py.estimator.ref
    x_hat = np.full(steps, np.nan)
    for lane in (*lanes.values(), py):
        lane.last_target[:] = x_Hd[0]
    stopped = None
    for k in range(steps):
        x, _, J, _ = py.plant.kinematics()
        v = J @ py.plant.qd
        limb_force(py.limb_gains, x_Hd[k], x, v[:1], py.plant.handle_acceleration(),
                   py.config.limb.force_cap, f)  # fmt: skip
        r[:] = (f[0], x[0], v[0])
        Sk = feats()
        xh = float(W @ Sk)
        W_new = as_array(update(W.copy(), Sk.copy(), float(f[0]), alpha, dt), W.shape,
                         "update_weights")  # fmt: skip
        w_dot_s = float((W_new - W) @ Sk) / dt
        W = W_new
        vel = w_dot_s + prm.omega_c * (xh - x_d)
        x_d += dt * vel
        ref[0, 0], ref[1, 0], ref[2, 0] = x_d, vel, 0.0
        x_hat[k] = xh
        for lane in lanes.values():
            lane.step(t[k], x_Hd[k], k)
        py.step(t[k], x_Hd[k], k)
        if not np.isfinite(xh) or abs(xh) > 100.0:
            stopped = float(t[k])
            break
    n = k + 1
    sl = py.layout.slices()["f"]
    out: dict[str, Any] = {
        name: {
            "f": lane.rows[:n, sl][:, 0],
            "x_hat": lane.rows[:n, py.layout.slices()["x_hat"]][:, 0],
        }
        for name, lane in lanes.items()
    }
    out["python"] = {"f": py.rows[:n, sl][:, 0], "x_hat": x_hat[:n]}
    out["x_Hd"] = x_Hd[:n, 0]
    out["stopped"] = stopped
    return out


def check_wrist_loop(ctx: Context) -> str:
    ctx.fn("update_weights")(np.zeros(3), np.ones(3), 0.1, 1.0, 1e-3)  # fail fast
    rng = ctx.rng("wrist_loop")
    d = wrist_data(ctx.duration, rng)
    d["estimator"]["alpha_per_sample"] = float(rng.uniform(0.006, 0.012))
    res = run_wrist_python_estimator(d, ctx.fn("update_weights"))
    f_fix, f_int, f_py = (rms(res[k]["f"]) for k in ("fixed", "intent", "python"))
    if res["stopped"] is not None:
        raise CheckFailed(
            f"on the simulated wrist (adaptive inner loop) your x̂_Hd ran away at t = "
            f"{res['stopped']:.3f} s",
            _divergence_hint(ctx, "wrist"),
        )
    e_py = rms(res["python"]["x_hat"] - res["x_Hd"])
    e_ref = rms(res["intent"]["x_hat"] - res["x_Hd"])
    good = f_py <= 1.2 * f_int + 0.01 * f_fix and e_py <= 1.2 * e_ref + 0.005
    if not (np.isfinite(f_py) and np.isfinite(e_py) and good and f_py < f_fix):
        raise CheckFailed(
            f"on the simulated wrist your estimator leaves an RMS torque of {fmt(f_py)} N·m "
            f"(fixed rest: {fmt(f_fix)}, reference estimator: {fmt(f_int)}) and misses "
            f"x_Hd by {fmt(e_py)} rad RMS (reference: {fmt(e_ref)})",
            _divergence_hint(ctx, "wrist"),
        )
    return (
        f"wrist, {ctx.duration:g} s: RMS torque {fmt(f_py)} N·m with your update vs "
        f"{fmt(f_fix)} N·m with a fixed rest (reference estimator: {fmt(f_int)})"
    )


RETURNS = "returns the new weights"
STEP = "direction and size of one step (random p, f, α, dt)"
DEAD_ZONE = "dead zone (Remark 5)"
CHECKS = [
    Check("signature with the optional dead_zone", check_signature),
    Check(RETURNS, check_returns),
    Check(STEP, check_step, (RETURNS,)),
    Check("every force adapts when dead_zone = 0 (tiny to large |f|)", check_all_forces, (STEP,)),
    Check(DEAD_ZONE, check_dead_zone, (RETURNS, "signature with the optional dead_zone")),
    Check("ideal 1-DOF closed loop", check_ideal_loop, (RETURNS,)),
    Check("ideal loop with a dead zone", check_ideal_dead_zone, (DEAD_ZONE, STEP)),
    Check("the simulated wrist with your update", check_wrist_loop, (RETURNS,)),
]
