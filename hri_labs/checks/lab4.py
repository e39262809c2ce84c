"""Lab 4: the adaptive robust inner loop (28)-(29): the functions φ_j of the proof (38)
and the schedules σ_j(t), a_j(t).

The student writes ``phi(J, Jdot, qd, xr_dot, xr_ddot)`` → (φ_1, ..., φ_4) and sets
``SIGMA`` and ``A`` (``{"kind": ..., "v0": ..., "T": ...}``, :mod:`hri_core.schedules`).
Hidden checks: φ compared with the compiled controller's own φ
(:func:`hri_core.controllers.adaptive_torque`) on random 1-DOF, 3×3, 6×7 and
near-singular Jacobians, each wrong component matched against a catalogue of typical
mistakes (the printed ‖ẋ_r‖ in φ_1, a missing ‖J⁻¹‖, a wrong power, an undamped or
spectral-norm inverse); then a wrist run with strong robust gains where the schedules
must keep the torque free of chattering while the impedance error stays near the
model-based loop's.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from hri_core.controllers import AdaptiveParams, adaptive_torque
from hri_core.errors import ConfigError
from hri_core.impedance import impedance_reference
from hri_core.limb import limb_force
from hri_core.run import build_lanes
from hri_core.schedules import schedule_value

from ..common import as_array, build, fmt, run, wrist_data
from ..context import Check, Context
from ..errors import CheckFailed

LAMBDA = 1e-3  # damping of the pseudo-inverse (AdaptiveParams.damping default)
MAX_TV = 10.0  # [N·m/s] total variation of τ per second counted as chattering


def reference_phi(J: np.ndarray, Jdot: np.ndarray, qd: np.ndarray, xr_dot: np.ndarray,
                  xr_ddot: np.ndarray) -> np.ndarray:  # fmt: skip
    """φ as the compiled controller computes it (eq. 38 with J⁺ and Frobenius norms)."""
    n, nq = J.shape
    P = AdaptiveParams(K=(1.0,) * n, damping=LAMBDA).pack()
    phi = np.zeros(4)
    adaptive_torque(
        P, np.ones(n), 0.0, 1e-3, np.ascontiguousarray(J), np.ascontiguousarray(Jdot),
        np.zeros(nq), np.ascontiguousarray(qd), np.zeros(nq), np.zeros(n),
        np.ascontiguousarray(xr_dot), np.ascontiguousarray(xr_ddot), np.zeros(n),
        np.zeros(4), np.zeros(n), phi, False,
    )  # fmt: skip
    return phi


def _variant(**kw: Any) -> Callable[..., np.ndarray]:
    def f(
        J: np.ndarray, Jd: np.ndarray, qd: np.ndarray, xr: np.ndarray, xrr: np.ndarray
    ) -> np.ndarray:
        if kw.get("pinv") == "undamped":
            Jp = np.linalg.pinv(J)
        else:
            Jp = J.T @ np.linalg.inv(J @ J.T + LAMBDA**2 * np.eye(J.shape[0]))
        ordn = 2 if kw.get("norm") == "spectral" else None
        nJi = float(np.linalg.norm(J if kw.get("use_J") else Jp, ordn))
        nJd = float(np.linalg.norm(Jd, ordn))
        base = nJi ** kw.get("base_pow", 2)
        acc = np.linalg.norm(xr) if kw.get("printed") else np.linalg.norm(xrr)
        n_xr = float(np.linalg.norm(xr))
        p1 = base * (acc + nJi ** kw.get("inner_pow", 1) * nJd * n_xr)
        p2 = base * n_xr
        p3 = base * (np.linalg.norm(qd) if kw.get("qd", True) else 1.0) * n_xr
        p4 = nJi ** kw.get("phi4_pow", 1)
        return np.array([p1, p2, p3, p4])

    return f


BASE_HINT = (
    "φ_1..φ_3 carry ‖J⁻ᵀ‖·‖J⁻¹‖ (both, from M_R = J⁻ᵀ M J⁻¹ in the proof (38)); with "
    "Frobenius norms ‖J⁻ᵀ‖ = ‖J⁻¹‖, so the factor is ‖J⁺‖²"
)
VARIANTS: list[tuple[str, Callable[..., np.ndarray], str]] = [
    ("printed", _variant(printed=True),
     "φ_1 uses ‖ẋ_r‖ where the proof needs ‖ẍ_r‖: eq. (28) as printed has this typo; the "
     "bound (38) of ‖M_R ẍ_r‖ needs ‖ẍ_r‖ (DESIGN.md erratum 2)"),
    ("base1", _variant(base_pow=1), "‖J⁻¹‖ appears only once: " + BASE_HINT),
    ("base3", _variant(base_pow=3), "a wrong power of ‖J⁻¹‖ (3): " + BASE_HINT),
    ("base0", _variant(base_pow=0), "the factor ‖J⁻ᵀ‖·‖J⁻¹‖ is missing: " + BASE_HINT),
    ("inner0", _variant(inner_pow=0),
     "inside φ_1 the J̇ term is ‖J⁻¹‖·‖J̇‖·‖ẋ_r‖: the ‖J⁻¹‖ is missing (38)"),
    ("inner2", _variant(inner_pow=2),
     "a wrong power inside φ_1: the J̇ term is ‖J⁻¹‖·‖J̇‖·‖ẋ_r‖ (power 1), the outer "
     "factor ‖J⁻ᵀ‖‖J⁻¹‖ already holds the other two"),
    ("phi4_2", _variant(phi4_pow=2),
     "a wrong power in φ_4: φ_4 = ‖J⁻ᵀ‖ (from ‖J⁻ᵀ G‖ ≤ ‖J⁻ᵀ‖ θ_4)"),
    ("phi4_0", _variant(phi4_pow=0), "φ_4 = ‖J⁻ᵀ‖, not 1 (from ‖J⁻ᵀ G‖ ≤ ‖J⁻ᵀ‖ θ_4)"),
    ("use_J", _variant(use_J=True),
     "you used ‖J‖; the proof has the inverse: ‖J⁻¹‖, here the damped pseudo-inverse J⁺"),
    ("undamped", _variant(pinv="undamped"),
     f"use the damped pseudo-inverse J⁺ = Jᵀ(J Jᵀ + λ²I)⁻¹ with λ = {LAMBDA:g} (as "
     "hri_core.controllers does, DESIGN.md erratum 8): near a singularity the undamped "
     "inverse explodes"),
    ("spectral", _variant(norm="spectral"),
     "use Frobenius norms (np.linalg.norm(A), the default for matrices), as "
     "hri_core.controllers does: an upper bound of the spectral norm, so (38) still holds"),
    ("no_qd", _variant(qd=False), "φ_3 has the factor ‖q̇‖ (from ‖C(q, q̇)‖ ≤ θ_3 ‖q̇‖)"),
]  # fmt: skip


def _cases(rng: np.random.Generator) -> list[tuple[str, tuple[np.ndarray, ...]]]:
    def vecs(n: int, nq: int) -> tuple[np.ndarray, ...]:
        return (rng.normal(0, 0.5, (n, nq)), rng.normal(0, 1, nq), rng.normal(0, 0.5, n),
                rng.normal(0, 2.0, n))  # fmt: skip

    J1 = np.array([[float(rng.uniform(0.5, 2.0))]])
    J3 = rng.normal(0, 1, (3, 3)) + 2.0 * np.eye(3)
    J6 = rng.normal(0, 0.4, (6, 7))
    U, _, Vt = np.linalg.svd(rng.normal(0, 1, (3, 3)))
    Js = U @ np.diag([1.0, 0.6, 3e-4]) @ Vt
    return [
        ("1-DOF", (J1, *vecs(1, 1))),
        ("3×3", (J3, *vecs(3, 3))),
        ("6×7 (Panda-sized)", (J6, *vecs(6, 7))),
        ("near-singular 3×3", (Js, *vecs(3, 3))),
    ]


def _known_mistakes(got: np.ndarray, bad: list[int], args: tuple[np.ndarray, ...]) -> list[str]:
    """The hints of the catalogued mistakes that explain the wrong components."""
    outs: list[tuple[np.ndarray, str]] = []
    for _vname, vf, hint in VARIANTS:
        with np.errstate(all="ignore"):
            try:
                outs.append((vf(*args), hint))
            except np.linalg.LinAlgError:
                continue

    def same(v: np.ndarray, j: int) -> bool:
        return abs(got[j] - v[j]) <= 1e-9 * max(abs(v[j]), 1e-9)

    for v, hint in outs:  # one mistake that explains all four components
        if all(same(v, j) for j in range(4)):
            return [hint]
    hints: list[str] = []
    for j in bad:
        for v, hint in outs:
            if same(v, j) and hint not in hints:
                hints.append(hint)
                break
    return hints


def _phi_case(ctx: Context, which: list[str]) -> str:
    phi_fn = ctx.fn("phi")
    rng = ctx.rng("phi")
    cases = [c for c in _cases(rng) if c[0] in which]
    for name, (J, Jd, qd, xr, xrr) in cases:
        want = reference_phi(J, Jd, qd, xr, xrr)
        got = as_array(phi_fn(J.copy(), Jd.copy(), qd.copy(), xr.copy(), xrr.copy()), (4,), "phi")
        bad = [j for j in range(4) if abs(got[j] - want[j]) > 1e-6 * max(abs(want[j]), 1e-9)]
        if not bad:
            continue
        hints = _known_mistakes(got, bad, (J, Jd, qd, xr, xrr))
        comps = ", ".join(
            f"φ_{j + 1} = {got[j]:.7g} (expected {want[j]:.7g})"
            if abs(got[j] - want[j]) < 1e-3 * abs(want[j])
            else f"φ_{j + 1} = {fmt(got[j])} (expected {fmt(want[j])})"
            for j in bad
        )
        raise CheckFailed(
            f"{name} Jacobian: {comps}",
            "; ".join(hints)
            or "compare with the proof (38): φ_1 = ‖J⁻ᵀ‖‖J⁻¹‖(‖ẍ_r‖ + ‖J⁻¹‖‖J̇‖‖ẋ_r‖), "
            "φ_2 = ‖J⁻ᵀ‖‖J⁻¹‖‖ẋ_r‖, φ_3 = ‖J⁻ᵀ‖‖J⁻¹‖‖q̇‖‖ẋ_r‖, φ_4 = ‖J⁻ᵀ‖",
        )
    return f"matches the compiled controller's φ on {', '.join(c[0] for c in cases)} inputs"


def check_phi_small(ctx: Context) -> str:
    return _phi_case(ctx, ["1-DOF", "3×3"])


def check_phi_panda(ctx: Context) -> str:
    return _phi_case(ctx, ["6×7 (Panda-sized)"])


def check_phi_singular(ctx: Context) -> str:
    return _phi_case(ctx, ["near-singular 3×3"])


FINITE_HINT = (
    "φ must stay finite for every input: at rest (q̇ = 0, ẋ_r = 0, ẍ_r = 0) and at a "
    "singular J. The damped pseudo-inverse Jᵀ(J Jᵀ + λ²I)⁻¹ exists for every J, and the "
    "norms in (38) are simply 0 for zero vectors — nothing in (38) divides by a norm"
)


def _edge_cases() -> list[tuple[str, tuple[np.ndarray, ...]]]:
    z1, z3, z6, z7 = np.zeros(1), np.zeros(3), np.zeros(6), np.zeros(7)
    rank1 = np.outer([1.0, -2.0, 0.5], [0.3, 0.1, -1.0])
    J6 = np.zeros((6, 7))
    J6[0, 0] = J6[1, 1] = J6[2, 2] = 0.7  # a posture that lost three task directions
    return [
        ("1-DOF at rest", (np.full((1, 1), 0.7), np.zeros((1, 1)), z1, z1, z1)),
        ("3×3 at rest", (0.8 * np.eye(3), np.zeros((3, 3)), z3, z3, z3)),
        ("J = 0 (1-DOF)", (np.zeros((1, 1)), np.zeros((1, 1)), np.ones(1), np.ones(1),
                           np.ones(1))),
        ("exactly singular 3×3 (rank 1)", (rank1, np.eye(3), np.ones(3), np.ones(3),
                                           -np.ones(3))),
        ("6×7 of rank 3, at rest", (J6, np.zeros((6, 7)), z7, z6, z6)),
        ("6×7 of rank 3, moving", (J6, 0.1 * np.ones((6, 7)), np.ones(7), np.ones(6),
                                   np.ones(6))),
    ]  # fmt: skip


def check_phi_edges(ctx: Context) -> str:
    phi_fn = ctx.fn("phi")
    for name, (J, Jd, qd, xr, xrr) in _edge_cases():
        want = reference_phi(J, Jd, qd, xr, xrr)
        try:
            got = as_array(phi_fn(J, Jd, qd, xr, xrr), (4,), "phi")
        except CheckFailed as exc:
            if "NaN" in exc.detail:
                raise CheckFailed(f"{name}: {exc.detail}", FINITE_HINT) from None
            raise
        bad = [j for j in range(4) if abs(got[j] - want[j]) > 1e-6 * max(abs(want[j]), 1e-9)]
        if bad:
            comps = ", ".join(f"φ_{j + 1} = {got[j]:.7g} (expected {want[j]:.7g})" for j in bad)
            hints = _known_mistakes(got, bad, (J, Jd, qd, xr, xrr))
            raise CheckFailed(
                f"{name}: {comps}",
                "; ".join(hints) or "compare with (38) at this input, term by term",
            )
    return "finite and right at rest, for J = 0 and at exactly singular Jacobians"


def _python_loop(ctx: Context, phi_fn: Callable[..., Any]) -> dict[str, Any]:
    """A closed-loop wrist run (fixed rest x_d = x0) whose inner loop (28)-(29) takes
    φ from ``phi_fn`` every step; the plant, limb and impedance reference are the
    simulator's own. The run starts and ends at rest, where ẋ_r = ẍ_r = q̇ = 0."""
    d = wrist_data(ctx.duration, ctx.rng("closed_loop"))
    d["controller"]["theta0"] = [0.3] * 4
    d["controller"]["sigma"] = {"kind": "constant", "v0": 5.0}
    d["controller"]["a"] = {"kind": "constant", "v0": 1.0}
    sc = build(d)
    steps = max(1, round(sc.duration / sc.dt))
    lane = build_lanes(sc, 1)["fixed"]
    plant, dt = lane.plant, sc.dt
    x0 = np.asarray(lane.x0, float).copy()
    t = np.arange(steps) * dt
    x_Hd = np.ascontiguousarray(sc.intention(tuple(x0)).sample(t))
    P, K, theta = lane.P, lane.K, lane.theta0.copy()
    tau_lim = float(plant.info.tau_limit[0])
    f, f_l = np.zeros(1), np.zeros(1)
    z, xr, xrr = np.zeros(1), np.zeros(1), np.zeros(1)
    xs, taus = np.full(steps, np.nan), np.full(steps, np.nan)
    for k in range(steps):
        q, _, J, Jd = plant.kinematics()
        qd = plant.qd.copy()
        x = q.copy()
        limb_force(lane.limb_gains, x_Hd[k], x, qd, plant.handle_acceleration(),
                   lane.config.limb.force_cap, f)  # fmt: skip
        impedance_reference(lane.imp, dt, x - x0, qd, np.zeros(1), np.zeros(1), f, f_l, z, xr,
                            xrr)  # fmt: skip
        at_rest = float(np.max(np.abs(np.concatenate([qd, xr, xrr])))) < 1e-12
        try:
            phi = as_array(phi_fn(J.copy(), Jd.copy(), qd, xr.copy(), xrr.copy()), (4,), "phi")
        except CheckFailed as exc:
            where = " (at rest: q̇ = ẋ_r = ẍ_r = 0)" if at_rest else ""
            raise CheckFailed(f"at t = {t[k]:.3f} s of a closed-loop wrist run{where}: "
                              f"{exc.detail}", FINITE_HINT) from None  # fmt: skip
        nz = float(np.linalg.norm(z))
        a_t = schedule_value(P[4], P[5], P[6], float(t[k]))
        s_t = schedule_value(P[7], P[8], P[9], float(t[k]))
        robust = 0.0
        for j in range(4):
            den = phi[j] * nz + s_t
            if den > 0.0:
                robust += theta[j] * phi[j] ** 2 / den
                theta[j] += dt * (-a_t * theta[j] + P[j] * phi[j] ** 2 * nz * nz / den)
            else:
                theta[j] += dt * (-a_t * theta[j])
            theta[j] = max(theta[j], 0.0)
        robust = min(robust, P[14])
        u = -K * z - robust * z - f
        tau = np.clip(J.T @ u, -tau_lim, tau_lim)
        plant.step(tau, f)
        xs[k], taus[k] = float(plant.q[0]), float(tau[0])
        if not np.isfinite(xs[k]):
            break
    return {"x": xs, "tau": taus, "t": t}


def check_phi_closed_loop(ctx: Context) -> str:
    mine = _python_loop(ctx, ctx.fn("phi"))
    ref = _python_loop(ctx, reference_phi)
    if not np.all(np.isfinite(mine["x"])):
        k = int(np.flatnonzero(~np.isfinite(mine["x"]))[0])
        raise CheckFailed(f"the closed-loop wrist run with your φ blew up at t = "
                          f"{mine['t'][k]:.3f} s", FINITE_HINT)  # fmt: skip
    dx = float(np.max(np.abs(mine["x"] - ref["x"])))
    dtau = float(np.max(np.abs(mine["tau"] - ref["tau"])))
    if dx > 1e-6 or dtau > 1e-6 * max(1.0, float(np.max(np.abs(ref["tau"])))):
        k = int(np.argmax(np.abs(mine["tau"] - ref["tau"])))
        raise CheckFailed(
            f"in a closed-loop wrist run your φ drives the arm elsewhere: up to {fmt(dx)} rad "
            f"and {fmt(dtau)} N·m from the run with the controller's own φ (largest at t = "
            f"{mine['t'][k]:.3f} s)",
            "your φ agrees on the random inputs but not on the states of a real run: "
            "look at small and zero ‖z‖, ẋ_r and q̇ (at rest and when the human lets go)",
        )
    return (
        f"a {ctx.duration:g} s closed-loop wrist run (from rest, back to rest) with your φ "
        f"matches the controller's own to {fmt(dx)} rad"
    )


def _schedules(ctx: Context) -> tuple[dict[str, Any], dict[str, Any]]:
    out = []
    for name in ("SIGMA", "A"):
        v = ctx.attr(name)
        if not isinstance(v, dict):
            raise CheckFailed(
                f"{name} = {v!r} is not a table",
                f'write {name} = {{"kind": "constant", "v0": 1.0}} (kinds: constant, '
                "exponential, inverse_square; see hri_core/schedules.py)",
            )
        out.append(dict(v))
    return out[0], out[1]


def _robust_data(ctx: Context) -> dict[str, Any]:
    rng = ctx.rng("robust")
    d = wrist_data(ctx.duration, rng)
    b = float(rng.uniform(4.0, 6.0))
    d["controller"]["b"] = [b] * 4
    d["controller"]["theta0"] = [float(rng.uniform(0.4, 0.6))] * 4
    return d


def check_schedules_validate(ctx: Context) -> str:
    sigma, a = _schedules(ctx)
    d = _robust_data(ctx)
    d["controller"]["sigma"] = sigma
    d["controller"]["a"] = a
    try:
        sc = build(d)
    except ConfigError as exc:
        raise CheckFailed(
            f"hri_core.scenario rejects your schedules: {exc}",
            "kind is one of constant, exponential, inverse_square; v0 >= 0; T > 0 [s]",
        ) from None
    ctrl = sc.build_lane_configs()["intent"].controller
    met = bool(getattr(ctrl, "meets_paper_conditions", False))
    ctx.state["robust_data"] = d
    return (
        f"σ: {sigma.get('kind', 'constant')}, a: {a.get('kind', 'constant')}; the paper's "
        f"conditions (→ 0, integrable) are {'met' if met else 'not met'}"
    )


def check_chattering(ctx: Context) -> str:
    d = ctx.state["robust_data"]
    s = run(d).summary()["lanes"]
    mb = dict(d, controller={**d["controller"], "kind": "model_based"})
    s_mb = run(mb).summary()["lanes"]
    tv = {k: s[k]["tau_total_variation_per_s"] for k in s}
    w = {k: s[k]["impedance_error_rms"] for k in s}
    w_mb = {k: s_mb[k]["impedance_error_rms"] for k in s_mb}
    worst_tv = max(tv, key=lambda k: tv[k])
    desc = (
        f"τ total variation {fmt(tv['fixed'])} / {fmt(tv['intent'])} N·m/s (fixed / intent), "
        f"impedance error {fmt(w['fixed'])} / {fmt(w['intent'])} N·m (model-based loop: "
        f"{fmt(w_mb['fixed'])} / {fmt(w_mb['intent'])})"
    )
    if tv[worst_tv] > MAX_TV:
        raise CheckFailed(
            f"the torque chatters on the wrist with strong robust gains: {desc}",
            "as σ_j → 0 the robust term θ̂φ²z/(φ‖z‖ + σ) becomes a switching law "
            "−θ̂φ·z/‖z‖; at 1 kHz it flips sign every sample (DESIGN.md erratum 7). Keep σ "
            "bounded away from 0 (a constant, or a slow decay) and a_j > 0 so θ̂ cannot "
            "wind up; the price is a bounded residual z instead of z → 0",
        )
    for k in w:
        if w[k] > max(2.0 * w_mb[k], w_mb[k] + 0.01):
            raise CheckFailed(
                f"the impedance error is large: {desc}",
                "σ or a so large that the robust term does nothing is fine, but the "
                "proportional term K z must then do the work; check that your schedule "
                "values are not extreme (v0 of the order 0.1-1)",
            )
    return desc


PHI_EDGES = "φ at rest, for J = 0 and at exactly singular Jacobians"
CHECKS = [
    Check("φ_1..φ_4 on 1-DOF and 3×3 Jacobians", check_phi_small),
    Check("φ_1..φ_4 on a Panda-sized 6×7 Jacobian", check_phi_panda),
    Check("φ_1..φ_4 near a singularity (damped J⁺)", check_phi_singular),
    Check(PHI_EDGES, check_phi_edges, drawn=False),
    Check("your φ inside a closed-loop wrist run", check_phi_closed_loop,
          ("φ_1..φ_4 on 1-DOF and 3×3 Jacobians",)),
    Check("σ_j(t), a_j(t) schedules validate", check_schedules_validate),
    Check("no chattering, impedance error near the model-based loop", check_chattering,
          ("σ_j(t), a_j(t) schedules validate",)),
]  # fmt: skip
