"""Controller fuzzing: random states through every inner loop and the safety layer.

Used by ``tests/test_reliability.py`` (10^5 states) and ``benchmarks/bench_fuzz.py``
(10^6 states). The driver is compiled, so it costs a few µs per state. Inputs: joint
positions within limits (configurations precomputed with the model), any velocities,
forces up to 10^4 N, and NaN/±Inf sprinkled into every input.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import kernel
from .controllers import AdaptiveParams, adaptive_torque, model_based_torque
from .safety import FLAG_NONFINITE_TAU, SafetyParams, safety_step


@kernel
def _sprinkle(v: np.ndarray, u: float, bad: float) -> None:
    if u < 0.01:
        v[int(u * 100.0 * v.shape[0]) % v.shape[0]] = bad


@kernel
def fuzz_kernel(
    seed: int,
    n: int,
    Js: np.ndarray,  # (C, nt, nq) task Jacobians at C configurations
    Jdots: np.ndarray,  # (C, nt, nq)
    Ms: np.ndarray,  # (C, nq, nq)
    nles: np.ndarray,  # (C, nq)
    qs: np.ndarray,  # (C, nq)
    q_home: np.ndarray,
    K: np.ndarray,  # (nt,)
    P: np.ndarray,  # AdaptiveParams.pack()
    tau_limit: np.ndarray,
    q_min: np.ndarray,
    q_max: np.ndarray,
    qd_max: np.ndarray,
    rate_step: float,
    saf: np.ndarray,
    out: np.ndarray,  # (4,) max |τ|/limit, max |Δτ|, non-finite count, NaN-flag count
) -> None:
    np.random.seed(seed)
    nt = Js.shape[1]
    nq = Js.shape[2]
    C = Js.shape[0]
    tau_prev_a = np.zeros(nq)
    tau_prev_m = np.zeros(nq)
    theta = np.zeros(4)
    u = np.zeros(nt)
    phi = np.zeros(4)
    worst = 0.0
    worst_step = 0.0
    nonfinite = 0
    flagged = 0
    bads = np.array([np.nan, np.inf, -np.inf, 1e12, -1e12])
    for it in range(n):
        c = np.random.randint(0, C)
        q = qs[c].copy()
        qd = np.random.uniform(-1.0, 1.0, nq) * 10.0 ** np.random.uniform(-3.0, 2.0)
        z = np.random.normal(0.0, 1.0, nt) * 10.0 ** np.random.uniform(-4.0, 1.0)
        xr = np.random.normal(0.0, 1.0, nt) * 10.0 ** np.random.uniform(-3.0, 1.0)
        xrr = np.random.normal(0.0, 1.0, nt) * 10.0 ** np.random.uniform(-3.0, 2.0)
        f = np.zeros(nt)
        f[: 3 if nt >= 3 else nt] = np.random.uniform(-1e4, 1e4, 3 if nt >= 3 else nt)
        J = Js[c].copy()
        Jd = Jdots[c] * (1.0 + np.random.uniform(-1.0, 1.0))
        for arr in (qd, z, xr, xrr, f):
            _sprinkle(arr, np.random.uniform(0.0, 1.0), bads[np.random.randint(0, 5)])
        if np.random.uniform(0.0, 1.0) < 0.005:
            J[0, 0] = np.nan
        if np.random.uniform(0.0, 1.0) < 0.2:  # θ̂ anywhere it may have wandered
            theta[:] = 10.0 ** np.random.uniform(-3.0, 6.0, 4)
        tau_a = adaptive_torque(
            P, K, it * 1e-3, 1e-3, J, Jd, q, qd, q_home, z, xr, xrr, f, theta, u, phi, it % 2 == 1
        )
        for j in range(4):
            if not math.isfinite(theta[j]):
                theta[j] = 0.0
        tau_m = model_based_torque(
            100.0, 1e-3, 10.0, 2.0, Ms[c], nles[c], J, Jd, q, qd, q_home, z, xrr, f, u
        )
        for tau_cmd, prev in ((tau_a, tau_prev_a), (tau_m, tau_prev_m)):
            before = prev.copy()
            fl = safety_step(tau_cmd, q, qd, tau_limit, q_min, q_max, qd_max, rate_step, saf, prev)
            if fl & FLAG_NONFINITE_TAU:
                flagged += 1
            for i in range(nq):
                if not math.isfinite(prev[i]):
                    nonfinite += 1
                    prev[i] = 0.0
                    continue
                r = abs(prev[i]) / tau_limit[i]
                if r > worst:
                    worst = r
                d = abs(prev[i] - before[i])
                if d > worst_step:
                    worst_step = d
    out[0] = worst
    out[1] = worst_step
    out[2] = nonfinite
    out[3] = flagged


def fuzz_panda(n: int, seed: int = 0, configs: int = 500) -> dict[str, float]:
    """Run ``n`` random states through the adaptive and the model-based loop of the Panda
    and the safety layer; return the worst figures seen."""
    from .plants.panda import PandaPlant

    plant = PandaPlant()
    info = plant.info
    rng = np.random.default_rng(seed)
    lo, hi = np.asarray(info.q_min), np.asarray(info.q_max)
    Js = np.zeros((configs, 6, 7))
    Jds = np.zeros((configs, 6, 7))
    Ms = np.zeros((configs, 7, 7))
    nles = np.zeros((configs, 7))
    qs = np.zeros((configs, 7))
    for c in range(configs):
        q = rng.uniform(lo, hi)
        plant.reset(q)
        plant.qd[:] = rng.normal(0.0, 1.0, 7)
        _, _, J, Jd = plant.kinematics()
        M, nle = plant.dynamics()
        Js[c], Jds[c], Ms[c], nles[c], qs[c] = J, Jd, M, nle, q
    ctrl = AdaptiveParams(K=(200.0,) * 6, robust_gain_max=100.0)
    saf = SafetyParams()
    out = np.zeros(4)
    fuzz_kernel(
        seed,
        n,
        Js,
        Jds,
        Ms,
        nles,
        qs,
        np.asarray(info.q_home, float),
        np.asarray(ctrl.K, float),
        ctrl.pack(),
        np.asarray(info.tau_limit, float),
        lo,
        hi,
        np.asarray(info.qd_max, float),
        1000.0 * info.dt,
        saf.scalars(),
        out,
    )
    return {
        "states": float(n),
        "max_tau_fraction_of_limit": float(out[0]),
        "max_tau_step_Nm": float(out[1]),
        "nonfinite_torques": float(out[2]),
        "nonfinite_commands_caught": float(out[3]),
    }
