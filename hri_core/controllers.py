"""Inner loops that make the robot realise the target impedance (7).

Both take the same inputs — the task reference (z, ẋ_r, ẍ_r) from
:mod:`hri_core.impedance`, the measured force, the model's kinematics — and return joint
torques τ: (nq,).

- :class:`AdaptiveParams` / :func:`adaptive_torque`: the paper's adaptive robust law
  (28)-(29). It receives **no** M, C, G: only J, J̇, q̇ and the measured force. A lane
  may add the robot's own model's inertia for the reference acceleration
  (``AdaptiveParams.feedforward_cutoff_hz``, :func:`task_inertia_torque`; the Panda's
  robust lane does); the paper's lanes run (28) as printed.
- :class:`ModelBasedParams` / :func:`model_based_torque`: operational-space inverse
  dynamics with pinocchio's M and C·q̇ + G. It *knows the dynamics*; it is a reference
  for comparison, not the paper's method.

Where the paper writes J⁻¹ (Assumption 2, eq. 6 and φ_j) we use the damped
pseudo-inverse J⁺ = Jᵀ(JJᵀ + λ²I)⁻¹ (docs/design.md, E8): equal to J⁻¹ for a square,
well-conditioned J (λ small), defined for the redundant Panda. Redundancy is resolved by
a null-space posture task (Remark 6): τ = Jᵀu + N τ₀ with τ₀ a joint PD toward the home
posture and N = I - Jᵀ J⁺ᵀ (adaptive) or the dynamically consistent projector (model-based).
Norms in φ_j are Frobenius norms, an upper bound of the spectral ones, so the bound (38)
holds with the same θ_j.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ._jit import kernel
from .errors import ConfigError
from .schedules import Schedule, schedule_value


def _positive(key: str, vals: tuple[float, ...], allow_zero: bool = False) -> None:
    for v in vals:
        if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
            raise ConfigError(
                f"must be finite and {'>=' if allow_zero else '>'} 0, got {v!r}", key=key
            )


@dataclass(frozen=True)
class PostureParams:
    """Null-space posture task (Remark 6): τ₀ = -K_q (q - q_home) - D_q q̇.

    ``K_q: [N·m/rad]``, ``D_q: [N·m·s/rad]``. Irrelevant for a non-redundant plant."""

    K_q: float = 10.0
    D_q: float = 2.0

    def __post_init__(self) -> None:
        _positive("controller.posture", (self.K_q, self.D_q), allow_zero=True)


P_DAMPING = 11  # AdaptiveParams.pack(): λ of the damped pseudo-inverse J⁺
P_ANTI_WINDUP = 15  # AdaptiveParams.pack(): the anti-windup flag,
P_CLIPPED_GAIN = 16  # the robust term's gain bound after a clipped step (inf = none)
N_PACK = 17  # the length of AdaptiveParams.pack()


@dataclass(frozen=True)
class AdaptiveParams:
    """The adaptive robust law (28)-(29).

    - ``K: (n_task,)`` diagonal of the positive definite gain K [N·s/m or N·m·s/rad];
    - ``b: (4,)`` adaptation gains b_j > 0 of (29);
    - ``a``, ``sigma``: the schedules a_j(t), σ_j(t) (shared by j = 1..4; see
      :mod:`hri_core.schedules`);
    - ``theta0: (4,)`` initial θ̂_j;
    - ``phi1``: ``"proof"`` uses ‖ẍ_r‖ in φ_1 as the proof (38) requires (docs/design.md,
      E2); ``"printed"`` uses ‖ẋ_r‖ as eq. (28) is printed (for the labs);
    - ``damping: [-]`` λ of the damped pseudo-inverse;
    - ``robust_gain_max``: bound on the robust term's gain Σ θ̂_j φ_j²/(φ_j‖z‖ + σ_j)
      [N·s/m]. For ‖z‖ < σ_j/φ_j that term is a linear feedback of gain ≈ θ̂_j φ_j²/σ_j;
      at a finite sample rate dt it destabilises once K + gain exceeds ~2·m/dt (m the
      smallest task-space inertia). The continuous-time proof has no such limit; ``None``
      is the law as printed.
    - ``anti_windup``: on a step after the safety layer clipped the torque (saturation or
      the torque-rate limit), θ̂_j of (29) may fall (its leak -a θ̂_j acts) but not grow,
      and the robust term's gain is bounded by ``clipped_gain_max`` [N·s/m] (``None``:
      ``robust_gain_max``). The proof of (29) assumes the torque (28) asks for is applied;
      when it is clipped, ‖z‖ grows for a reason no gain can remove, (29) integrates it
      (conditional integration is the usual anti-windup of an integrator), and a high
      gain through a clipped, rate-limited actuator can hold a limit cycle
      (docs/design.md, "The robust term's gain"). ``False`` is (28)-(29) as printed.
    - ``feedforward_cutoff_hz``: ``None`` is (28) as printed, which knows no model of the
      arm. A cutoff [Hz] adds the robot's own model's inertia and Coriolis torques for the
      reference acceleration, τ += M J⁺(ẍ_f - J̇q̇) + C q̇ (:func:`task_inertia_torque`),
      with ẍ_f the human axes' reference acceleration ẍ_r low-passed (one pole) at this
      cutoff, zero while the safety layer bounds the reference speed, and the held axes'
      ẍ_r as it is. Without
      it the velocity loop K accelerates the arm's apparent mass Λ only from a tracking
      error, z ≈ -Λẍ/K: the handle lags its reference by Λ/K (docs/robust_intent.md, 4,
      "The arm's inertia fed forward").
    """

    K: tuple[float, ...]
    b: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    a: Schedule = field(default_factory=lambda: Schedule("constant", 0.1))
    sigma: Schedule = field(default_factory=lambda: Schedule("constant", 0.1))
    theta0: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    phi1: str = "proof"
    damping: float = 1e-3
    posture: PostureParams = field(default_factory=PostureParams)
    robust_gain_max: float | None = None
    anti_windup: bool = True
    clipped_gain_max: float | None = None
    feedforward_cutoff_hz: float | None = None

    def __post_init__(self) -> None:
        _positive("controller.K", self.K)
        if self.feedforward_cutoff_hz is not None:
            _positive("controller.feedforward_cutoff_hz", (self.feedforward_cutoff_hz,))
        if self.robust_gain_max is not None:
            _positive("controller.robust_gain_max", (self.robust_gain_max,))
        if self.clipped_gain_max is not None:
            _positive("controller.clipped_gain_max", (self.clipped_gain_max,), allow_zero=True)
        if len(self.b) != 4 or len(self.theta0) != 4:
            raise ConfigError("b and theta0 need 4 values (j = 1..4)", key="controller")
        _positive("controller.b", self.b)
        _positive("controller.theta0", self.theta0, allow_zero=True)
        if self.phi1 not in ("proof", "printed"):
            raise ConfigError(f"'proof' or 'printed', got {self.phi1!r}", key="controller.phi1")
        _positive("controller.damping", (self.damping,))

    @property
    def meets_paper_conditions(self) -> bool:
        return self.a.meets_paper_conditions and self.sigma.meets_paper_conditions

    def pack(self) -> np.ndarray:
        """``(N_PACK,)``: b(4), a-schedule(3), σ-schedule(3), phi1 flag, damping, K_q, D_q,
        robust gain bound (inf = none), anti-windup flag (P_ANTI_WINDUP), gain bound after
        a clipped step (P_CLIPPED_GAIN, inf = none)."""
        return np.array(
            [
                *self.b,
                *self.a.code(),
                *self.sigma.code(),
                1.0 if self.phi1 == "proof" else 0.0,
                self.damping,
                self.posture.K_q,
                self.posture.D_q,
                np.inf if self.robust_gain_max is None else self.robust_gain_max,
                1.0 if self.anti_windup else 0.0,
                np.inf if self.clipped_gain_max is None else self.clipped_gain_max,
            ]
        )


@dataclass(frozen=True)
class ModelBasedParams:
    """Operational-space inverse dynamics realising ż = -K_z z (it knows M, C, G).

    ``K_z: [1/s]`` convergence rate of z; ``damping`` λ of J⁺."""

    K_z: float = 100.0
    damping: float = 1e-3
    posture: PostureParams = field(default_factory=PostureParams)

    def __post_init__(self) -> None:
        _positive("controller.K_z", (self.K_z,))
        _positive("controller.damping", (self.damping,))


@kernel
def damped_pinv(J: np.ndarray, lam: float) -> np.ndarray:
    """J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹: (nq, n) for J: (n, nq), by a Cholesky solve written out
    (n <= 6: cheaper than a LAPACK call from the 1 kHz loop)."""
    n, nq = J.shape
    A = np.empty((n, n))
    for i in range(n):
        for j in range(i + 1):
            s = 0.0
            for k in range(nq):
                s += J[i, k] * J[j, k]
            A[i, j] = s
    for i in range(n):
        A[i, i] += lam * lam
    L = np.zeros((n, n))  # A = L Lᵀ
    for i in range(n):
        for j in range(i + 1):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            if i == j:
                L[i, i] = math.sqrt(s) if s > 0.0 else 1e-300
            else:
                L[i, j] = s / L[j, j]
    out = np.empty((nq, n))
    y = np.empty(n)
    for c in range(nq):  # solve A x = J[:, c]; row c of J⁺ is x
        for i in range(n):
            s = J[i, c]
            for k in range(i):
                s -= L[i, k] * y[k]
            y[i] = s / L[i, i]
        for i in range(n - 1, -1, -1):
            s = y[i]
            for k in range(i + 1, n):
                s -= L[k, i] * out[c, k]
            out[c, i] = s / L[i, i]
    return out


@kernel
def matvec(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """A @ x for small A (no BLAS call)."""
    out = np.zeros(A.shape[0])
    for i in range(A.shape[0]):
        s = 0.0
        for j in range(A.shape[1]):
            s += A[i, j] * x[j]
        out[i] = s
    return out


@kernel
def matTvec(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Aᵀ @ x for small A (no BLAS call)."""
    out = np.zeros(A.shape[1])
    for i in range(A.shape[0]):
        xi = x[i]
        for j in range(A.shape[1]):
            out[j] += A[i, j] * xi
    return out


@kernel
def _norm(v: np.ndarray) -> float:
    s = 0.0
    for x in v.flat:
        s += x * x
    return math.sqrt(s)


@kernel
def posture_torque(
    q: np.ndarray, qd: np.ndarray, q_home: np.ndarray, K_q: float, D_q: float
) -> np.ndarray:
    return -K_q * (q - q_home) - D_q * qd


@kernel
def adaptive_torque(
    P: np.ndarray,  # (N_PACK,) AdaptiveParams.pack()
    K: np.ndarray,  # (n,) diagonal gain
    t: float,
    dt: float,
    J: np.ndarray,  # (n, nq)
    Jdot: np.ndarray,  # (n, nq)
    q: np.ndarray,  # (nq,)
    qd: np.ndarray,  # (nq,)
    q_home: np.ndarray,  # (nq,)
    z: np.ndarray,  # (n,)
    xr_dot: np.ndarray,  # (n,)
    xr_ddot: np.ndarray,  # (n,)
    f_task: np.ndarray,  # (n,) measured force on the task coordinates
    theta: np.ndarray,  # (4,) θ̂_j, advanced in place by (29)
    u: np.ndarray,  # (n,) out: task-space command, eq. (28)
    phi: np.ndarray,  # (4,) out: φ_j
    limited: bool,  # the safety layer clipped the last applied torque
) -> np.ndarray:
    """Eq. (28)-(29) and τ = Jᵀu + N τ₀. Returns τ: (nq,).

    With ``limited`` and the anti-windup flag set (AdaptiveParams.anti_windup) θ̂ keeps
    only the leak of (29) and the robust term's gain is bounded by the lower of the two
    bounds (P_CLIPPED_GAIN)."""
    Jp = damped_pinv(J, P[P_DAMPING])
    nJi = _norm(Jp)  # ‖J⁻¹‖ ≈ ‖J⁺‖ (= ‖J⁻ᵀ‖ in the Frobenius norm)
    n_xr = _norm(xr_dot)
    n_xrr = _norm(xr_ddot)
    acc = n_xrr if P[10] == 1.0 else n_xr  # φ_1: the proof (38) uses ‖ẍ_r‖
    base = nJi * nJi
    phi[0] = base * (acc + nJi * _norm(Jdot) * n_xr)
    phi[1] = base * n_xr
    phi[2] = base * _norm(qd) * n_xr
    phi[3] = nJi
    nz = _norm(z)
    a_t = schedule_value(P[4], P[5], P[6], t)
    s_t = schedule_value(P[7], P[8], P[9], t)
    robust = 0.0
    grow = not (limited and P[P_ANTI_WINDUP] == 1.0)
    for j in range(4):
        den = phi[j] * nz + s_t
        if den > 0.0:
            pj2 = phi[j] * phi[j]
            robust += theta[j] * pj2 / den
            rate = P[j] * pj2 * nz * nz / den if grow else 0.0
            theta[j] += dt * (-a_t * theta[j] + rate)
        else:
            theta[j] += dt * (-a_t * theta[j])
        if theta[j] < 0.0:  # (29) keeps θ̂ >= 0 from θ̂(0) >= 0; guard rounding
            theta[j] = 0.0
    bound = P[14] if grow else min(P[14], P[P_CLIPPED_GAIN])
    if robust > bound:
        robust = bound
    for i in range(z.shape[0]):
        u[i] = -K[i] * z[i] - robust * z[i] - f_task[i]
    tau = matTvec(J, u)
    if J.shape[1] > J.shape[0]:
        tau0 = posture_torque(q, qd, q_home, P[12], P[13])
        tau += tau0 - matTvec(J, matTvec(Jp, tau0))
    return tau


@kernel
def task_inertia_torque(
    M: np.ndarray,  # (nq, nq) joint inertia (model) [kg·m²]
    J: np.ndarray,  # (n, nq)
    Jp: np.ndarray,  # (nq, n) its (damped) pseudo-inverse J⁺
    Jdot: np.ndarray,  # (n, nq)
    qd: np.ndarray,  # (nq,) [rad/s]
    a: np.ndarray,  # (n,) task acceleration asked for [m/s² or rad/s²]
) -> np.ndarray:
    """M J⁺ (a - J̇ q̇) [N·m]: the joint torque that gives the task the acceleration ``a``
    through the minimum-norm joint acceleration, by the model's inertia (add C q̇ + g for
    the whole inverse dynamics; J: (n, nq))."""
    return matvec(M, matvec(Jp, a - matvec(Jdot, qd)))


@kernel
def model_based_torque(
    K_z: float,
    lam: float,
    K_q: float,
    D_q: float,
    M: np.ndarray,  # (nq, nq) joint inertia (model)
    nle: np.ndarray,  # (nq,) C q̇ + G (model)
    J: np.ndarray,  # (n, nq)
    Jdot: np.ndarray,  # (n, nq)
    q: np.ndarray,
    qd: np.ndarray,
    q_home: np.ndarray,
    z: np.ndarray,
    xr_ddot: np.ndarray,
    f_task: np.ndarray,
    u: np.ndarray,  # (n,) out: the task-space force J⁺ᵀ(τ - N τ₀) equivalent
) -> np.ndarray:
    """τ = M J⁺ (ẍ_r - K_z z - J̇ q̇) + C q̇ + G - Jᵀ f + N_M τ₀.

    With an exact model and force, ż = -K_z z: the target impedance is realised
    exponentially. N_M = I - Jᵀ J̄ᵀ, J̄ = M⁻¹Jᵀ(J M⁻¹ Jᵀ)⁻¹, keeps the posture task out of
    the task-space dynamics."""
    if not (np.all(np.isfinite(J)) and np.all(np.isfinite(M))):
        # LAPACK refuses non-finite input; a NaN torque is what the safety layer expects
        u[:] = np.nan
        return np.full(J.shape[1], np.nan)
    Jp = damped_pinv(J, lam)
    tau_task = task_inertia_torque(M, J, Jp, Jdot, qd, xr_ddot - K_z * z) - matTvec(J, f_task)
    u[:] = matTvec(Jp, tau_task)
    tau = tau_task + nle
    if J.shape[1] > J.shape[0]:
        Minv = np.linalg.inv(M)
        A = J @ Minv @ J.T
        Jbar = Minv @ J.T @ np.linalg.inv(A)  # (nq, n)
        tau0 = posture_torque(q, qd, q_home, K_q, D_q)
        tau += tau0 - J.T @ (Jbar.T @ tau0)
    return tau
