"""Inner loops: damped pseudo-inverse, the adaptive robust law (28)-(29), the model-based
operational-space loop and their null-space posture tasks."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from hri_core.controllers import (
    N_PACK,
    AdaptiveParams,
    ModelBasedParams,
    PostureParams,
    adaptive_torque,
    damped_pinv,
    matTvec,
    matvec,
    model_based_torque,
    task_inertia_torque,
)
from hri_core.errors import ConfigError
from hri_core.impedance import ImpedanceParams
from hri_core.intention import min_jerk
from hri_core.lane import Lane, LaneConfig
from hri_core.limb import LimbParams
from hri_core.plants.panda import PandaPlant
from hri_core.plants.wrist import WristParams, WristPlant
from hri_core.safety import FAULT_FLAGS
from hri_core.schedules import Schedule

DT = 1e-3
ELEM = st.floats(-2.0, 2.0, allow_nan=False)


def _pinv_ref(J: np.ndarray, lam: float) -> np.ndarray:
    return J.T @ np.linalg.inv(J @ J.T + lam**2 * np.eye(J.shape[0]))


# --- linear algebra helpers -----------------------------------------------------------------------
@st.composite
def _jac(draw):
    shape = draw(st.sampled_from([(1, 1), (3, 7), (6, 7), (6, 6), (2, 3)]))
    J = draw(arrays(np.float64, shape, elements=ELEM))
    lam = draw(st.floats(1e-2, 1.0))
    return J, lam


@settings(max_examples=80, deadline=None)
@given(_jac())
def test_damped_pinv_matches_numpy(case) -> None:
    J, lam = case
    Jp = damped_pinv(J, lam)
    ref = _pinv_ref(J, lam)
    assert Jp.shape == (J.shape[1], J.shape[0])
    np.testing.assert_allclose(Jp, ref, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(ref).max()))


def test_damped_pinv_is_inverse_for_square_well_conditioned_j() -> None:
    rng = np.random.default_rng(1)
    for n in (1, 3, 6):
        J = np.eye(n) + 0.2 * rng.normal(size=(n, n))
        np.testing.assert_allclose(damped_pinv(J, 1e-7), np.linalg.inv(J), rtol=1e-9, atol=1e-9)
    # and the least-norm right inverse for a redundant one: J J⁺ = I
    J = rng.normal(size=(6, 7))
    np.testing.assert_allclose(J @ damped_pinv(J, 1e-7), np.eye(6), atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(
    st.integers(1, 7).flatmap(
        lambda n: st.tuples(
            arrays(np.float64, (n, 7), elements=ELEM),
            arrays(np.float64, 7, elements=ELEM),
            arrays(np.float64, n, elements=ELEM),
        )
    )
)
def test_matvec_and_matTvec(case) -> None:
    A, x, y = case
    np.testing.assert_allclose(matvec(A, x), A @ x, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(matTvec(A, y), A.T @ y, rtol=1e-12, atol=1e-12)


# --- adaptive robust law (28)-(29) ----------------------------------------------------------------
def _adaptive_call(
    params: AdaptiveParams, J, Jdot, q, qd, z, xr_dot, xr_ddot, f, theta, t=0.0, limited=False
):
    n, nq = J.shape
    u = np.empty(n)
    phi = np.empty(4)
    K = np.broadcast_to(np.asarray(params.K, float), (n,)).copy()
    tau = adaptive_torque(
        params.pack(), K, t, DT, J, Jdot, q, qd, np.zeros(nq), z, xr_dot, xr_ddot, f, theta,
        u, phi, limited,
    )  # fmt: skip
    return tau, u, phi


def test_adaptive_law_closed_form_1dof() -> None:
    """Eq. (28)-(29) on a 1-DOF joint, against a numpy transcription."""
    params = AdaptiveParams(
        K=(1.5,), b=(1.0, 2.0, 3.0, 4.0), a=Schedule("constant", 0.1),
        sigma=Schedule("exponential", 0.05, 2.0), theta0=(0.1, 0.2, 0.3, 0.4), damping=1e-3,
    )  # fmt: skip
    J, Jdot = np.array([[2.0]]), np.array([[0.5]])
    q, qd = np.array([0.3]), np.array([-0.8])
    z, xr_dot, xr_ddot, f = np.array([0.3]), np.array([1.2]), np.array([-0.7]), np.array([0.4])
    theta = np.array(params.theta0)
    t = 0.5
    tau, u, phi = _adaptive_call(params, J, Jdot, q, qd, z, xr_dot, xr_ddot, f, theta, t)
    nJi = 2.0 / (4.0 + 1e-6)
    expected_phi = np.array(
        [
            nJi**2 * (0.7 + nJi * 0.5 * 1.2),
            nJi**2 * 1.2,
            nJi**2 * 0.8 * 1.2,
            nJi,
        ]
    )
    np.testing.assert_allclose(phi, expected_phi, rtol=1e-12)
    sig = 0.05 * math.exp(-t / 2.0)
    th0 = np.array(params.theta0)
    den = expected_phi * 0.3 + sig
    robust = np.sum(th0 * expected_phi**2 / den)
    u_exp = -1.5 * 0.3 - robust * 0.3 - 0.4
    np.testing.assert_allclose(u, [u_exp], rtol=1e-12)
    np.testing.assert_allclose(tau, [2.0 * u_exp], rtol=1e-12)  # τ = Jᵀ u, no null space
    th_exp = th0 + DT * (-0.1 * th0 + np.array(params.b) * expected_phi**2 * 0.09 / den)
    np.testing.assert_allclose(theta, th_exp, rtol=1e-12)


@pytest.mark.parametrize("anti_windup", [True, False])
def test_theta_does_not_grow_while_the_torque_is_clipped(anti_windup: bool) -> None:
    """With the last torque clipped by the safety layer, (29) keeps only its leak -a θ̂
    (AdaptiveParams.anti_windup); the torque of (28) is the same either way, and with the
    flag off θ̂ follows (29) as printed."""
    params = AdaptiveParams(
        K=(1.5,), b=(1.0, 2.0, 3.0, 4.0), a=Schedule("constant", 0.1),
        sigma=Schedule("constant", 0.05), theta0=(0.1, 0.2, 0.3, 0.4), anti_windup=anti_windup,
    )  # fmt: skip
    J, Jdot = np.array([[2.0]]), np.array([[0.5]])
    q, qd = np.array([0.3]), np.array([-0.8])
    z, xr_dot, xr_ddot, f = np.array([0.3]), np.array([1.2]), np.array([-0.7]), np.array([0.4])
    free, clipped = np.array(params.theta0), np.array(params.theta0)
    tau_free, _, _ = _adaptive_call(params, J, Jdot, q, qd, z, xr_dot, xr_ddot, f, free)
    tau_clip, _, _ = _adaptive_call(
        params, J, Jdot, q, qd, z, xr_dot, xr_ddot, f, clipped, limited=True
    )
    np.testing.assert_allclose(tau_clip, tau_free, rtol=1e-12)
    th0 = np.array(params.theta0)
    assert np.all(free > th0)  # ‖z‖ > 0: (29) grows θ̂
    if anti_windup:
        np.testing.assert_allclose(clipped, th0 * (1.0 - DT * 0.1), rtol=1e-12)
    else:
        np.testing.assert_allclose(clipped, free, rtol=1e-12)


def test_the_robust_gain_is_bounded_lower_after_a_clipped_step() -> None:
    """``clipped_gain_max`` bounds the robust term's gain Σ θ̂_j φ_j²/(φ_j‖z‖ + σ_j) of (28)
    on a step after the torque was clipped, ``robust_gain_max`` on the others."""
    params = AdaptiveParams(
        K=(1.5,), b=(1.0, 1.0, 1.0, 1.0), sigma=Schedule("constant", 0.01),
        theta0=(50.0, 50.0, 50.0, 50.0), robust_gain_max=100.0, clipped_gain_max=40.0,
    )  # fmt: skip
    J, Jdot = np.array([[2.0]]), np.array([[0.5]])
    q, qd = np.array([0.3]), np.array([-0.8])
    z, xr_dot, xr_ddot, f = np.array([0.3]), np.array([1.2]), np.array([-0.7]), np.array([0.4])
    th = np.array(params.theta0)
    _, u_free, phi = _adaptive_call(params, J, Jdot, q, qd, z, xr_dot, xr_ddot, f, th.copy())
    assert np.sum(th * phi**2 / (phi * 0.3 + 0.01)) > 100.0  # both bounds act
    _, u_clip, _ = _adaptive_call(
        params, J, Jdot, q, qd, z, xr_dot, xr_ddot, f, th.copy(), limited=True
    )
    np.testing.assert_allclose(u_free, [-1.5 * 0.3 - 100.0 * 0.3 - 0.4], rtol=1e-12)
    np.testing.assert_allclose(u_clip, [-1.5 * 0.3 - 40.0 * 0.3 - 0.4], rtol=1e-12)
    off = AdaptiveParams(
        K=(1.5,), sigma=Schedule("constant", 0.01), theta0=(50.0, 50.0, 50.0, 50.0),
        robust_gain_max=100.0, clipped_gain_max=40.0, anti_windup=False,
    )  # fmt: skip
    _, u_off, _ = _adaptive_call(
        off, J, Jdot, q, qd, z, xr_dot, xr_ddot, f, th.copy(), limited=True
    )
    np.testing.assert_allclose(u_off, u_free, rtol=1e-12)  # (28) as printed, bound 100
    with pytest.raises(ConfigError, match="clipped_gain_max"):
        AdaptiveParams(K=(1.0,), clipped_gain_max=-1.0)


@settings(max_examples=40, deadline=None)
@given(
    arrays(np.float64, 3, elements=st.floats(-1e3, 1e3)),
    arrays(np.float64, 3, elements=st.floats(-1e3, 1e3)),
    arrays(np.float64, 3, elements=st.floats(-1e3, 1e3)),
    arrays(np.float64, 4, elements=st.floats(0.0, 10.0)),
    st.floats(0.0, 50.0),
)
def test_adaptive_theta_stays_nonnegative(z, xr_dot, xr_ddot, theta0, t) -> None:
    params = AdaptiveParams(
        K=(1.0,), b=(0.1,) * 4, a=Schedule("constant", 5.0),
        sigma=Schedule("inverse_square", 0.1, 1.0), theta0=tuple(theta0),
    )  # fmt: skip
    rng = np.random.default_rng(0)
    J = rng.normal(size=(3, 7))
    Jdot = rng.normal(size=(3, 7))
    theta = theta0.copy()
    for k in range(20):
        tau, _u, phi = _adaptive_call(
            params, J, Jdot, np.zeros(7), np.ones(7), z * (k % 3 - 1), xr_dot, xr_ddot,
            np.zeros(3), theta, t + k * DT,
        )  # fmt: skip
        assert np.all(theta >= 0.0)
        assert np.all(np.isfinite(tau)) and np.all(phi >= 0.0)


def test_adaptive_z_zero_gives_minus_jt_f() -> None:
    rng = np.random.default_rng(2)
    params = AdaptiveParams(K=(2.0,), theta0=(1.0, 1.0, 1.0, 1.0))
    f = np.array([0.7])
    tau, u, _ = _adaptive_call(
        params, np.array([[1.3]]), np.zeros((1, 1)), np.array([0.5]), np.array([1.0]),
        np.zeros(1), np.array([0.2]), np.array([0.1]), f, np.array(params.theta0),
    )  # fmt: skip
    np.testing.assert_allclose(u, -f, rtol=1e-15)
    np.testing.assert_allclose(tau, -1.3 * f, rtol=1e-15)
    # square 6x6: no null space, τ = -Jᵀ f exactly
    J = np.eye(6) + 0.1 * rng.normal(size=(6, 6))
    f6 = rng.normal(size=6)
    tau6, _, _ = _adaptive_call(
        params, J, rng.normal(size=(6, 6)), rng.normal(size=6), rng.normal(size=6), np.zeros(6),
        rng.normal(size=6), rng.normal(size=6), f6, np.ones(4),
    )  # fmt: skip
    np.testing.assert_allclose(tau6, -J.T @ f6, rtol=1e-12, atol=1e-12)
    # redundant 3x7: -Jᵀ f plus the projected posture torque
    J = rng.normal(size=(3, 7))
    q, qd = rng.normal(size=7), rng.normal(size=7)
    f3 = rng.normal(size=3)
    tau3, _, _ = _adaptive_call(
        params, J, np.zeros((3, 7)), q, qd, np.zeros(3), np.ones(3), np.ones(3), f3, np.ones(4),
    )  # fmt: skip
    tau0 = -params.posture.K_q * q - params.posture.D_q * qd
    Jp = _pinv_ref(J, params.damping)
    expected = -J.T @ f3 + tau0 - J.T @ (Jp.T @ tau0)
    np.testing.assert_allclose(tau3, expected, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("mode", ["proof", "printed"])
def test_phi1_norm_choice(mode: str) -> None:
    """docs/design.md, E2: φ_1 uses ‖ẍ_r‖ (proof 38), or ‖ẋ_r‖ as (28) is printed."""
    rng = np.random.default_rng(3)
    J = rng.normal(size=(3, 7))
    xr_dot = np.array([1.0, 2.0, 2.0])  # norm 3
    xr_ddot = np.array([0.0, 30.0, 40.0])  # norm 50
    params = AdaptiveParams(K=(1.0,), phi1=mode, damping=1e-3)
    _tau, _u, phi = _adaptive_call(
        params, J, np.zeros((3, 7)), np.zeros(7), np.zeros(7), np.zeros(3), xr_dot, xr_ddot,
        np.zeros(3), np.zeros(4),
    )  # fmt: skip
    nJi2 = np.sum(_pinv_ref(J, 1e-3) ** 2)  # Frobenius ‖J⁺‖²
    expected = nJi2 * (50.0 if mode == "proof" else 3.0)
    assert phi[0] == pytest.approx(expected, rel=1e-10)
    assert phi[1] == pytest.approx(nJi2 * 3.0, rel=1e-10)
    assert phi[3] == pytest.approx(math.sqrt(nJi2), rel=1e-10)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([(3, 7), (6, 7), (2, 5)]))
def test_adaptive_posture_torque_is_in_null_space(seed: int, shape) -> None:
    rng = np.random.default_rng(seed)
    n, nq = shape
    J = rng.normal(size=shape)
    lam = 1e-3
    args = (
        J, rng.normal(size=shape), rng.normal(size=nq), rng.normal(size=nq), rng.normal(size=n),
        rng.normal(size=n), rng.normal(size=n), rng.normal(size=n),
    )  # fmt: skip
    with_posture = AdaptiveParams(K=(1.0,), posture=PostureParams(10.0, 2.0), damping=lam)
    without = AdaptiveParams(K=(1.0,), posture=PostureParams(0.0, 0.0), damping=lam)
    tau_p, u_p, _ = _adaptive_call(with_posture, *args, np.ones(4))
    tau_0, u_0, _ = _adaptive_call(without, *args, np.ones(4))
    np.testing.assert_allclose(u_p, u_0, rtol=1e-14)
    dtau = tau_p - tau_0
    assert np.linalg.norm(dtau) > 1e-3  # the posture task does act
    Jp = _pinv_ref(J, lam)
    task_force = Jp.T @ dtau  # what it adds to the task-space force
    A_inv = np.linalg.inv(J @ J.T + lam**2 * np.eye(n))
    tau0 = -10.0 * args[2] - 2.0 * args[3]  # posture torque before projection (q_home = 0)
    # exact residual of the damped projector: J⁺ᵀ(I - JᵀJ⁺ᵀ)τ₀ = λ² (JJᵀ + λ²I)⁻¹ J⁺ᵀ τ₀
    np.testing.assert_allclose(
        task_force, lam**2 * A_inv @ (Jp.T @ tau0), rtol=1e-5, atol=1e-12 * np.linalg.norm(tau0)
    )
    bound = lam**2 * np.linalg.norm(A_inv, 2) * np.linalg.norm(Jp, 2) * np.linalg.norm(tau0)
    assert np.linalg.norm(task_force) <= 1.01 * bound + 1e-12


def test_adaptive_params_validation() -> None:
    assert AdaptiveParams(K=(1.0,)).pack().shape == (N_PACK,)
    assert AdaptiveParams(K=(1.0,), phi1="proof").pack()[10] == 1.0
    assert AdaptiveParams(K=(1.0,), phi1="printed").pack()[10] == 0.0
    assert not AdaptiveParams(K=(1.0,)).meets_paper_conditions
    assert AdaptiveParams(
        K=(1.0,), a=Schedule("exponential", 0.1, 1.0), sigma=Schedule("inverse_square", 0.1)
    ).meets_paper_conditions
    for kw, key in (
        ({"K": (0.0,)}, "controller.K"),
        ({"K": (math.nan,)}, "controller.K"),
        ({"b": (1.0, 1.0, 1.0, 0.0)}, "controller.b"),
        ({"b": (1.0, 1.0, 1.0)}, "controller"),
        ({"theta0": (-1.0, 0.0, 0.0, 0.0)}, "controller.theta0"),
        ({"phi1": "other"}, "controller.phi1"),
        ({"damping": 0.0}, "controller.damping"),
    ):
        with pytest.raises(ConfigError) as ei:
            AdaptiveParams(**{"K": (1.0,), **kw})
        assert ei.value.key == key
    for kw, key in (
        ({"K_z": 0.0}, "controller.K_z"),
        ({"damping": -1.0}, "controller.damping"),
        ({"posture": None}, None),
    ):
        if key is None:
            with pytest.raises(ConfigError):
                PostureParams(K_q=-1.0)
            continue
        with pytest.raises(ConfigError) as ei:
            ModelBasedParams(**kw)
        assert ei.value.key == key


# --- model-based loop on the Panda ----------------------------------------------------------------
@pytest.fixture(scope="module")
def panda() -> PandaPlant:
    return PandaPlant()


def _panda_state(plant: PandaPlant, seed: int):
    rng = np.random.default_rng(seed)
    lo, hi = np.array(plant.info.q_min), np.array(plant.info.q_max)
    q = lo + (hi - lo) * rng.uniform(0.15, 0.85, 7)
    qd = 0.5 * np.array(plant.info.qd_max) * rng.uniform(-1.0, 1.0, 7)
    plant.q[:] = q
    plant.qd[:] = qd
    mujoco.mj_forward(plant.model, plant.data)
    _x, _e, J, Jdot = plant.kinematics()
    M, nle = plant.dynamics()
    return q.copy(), qd.copy(), J.copy(), Jdot.copy(), M.copy(), nle.copy(), rng


@pytest.mark.parametrize("seed", range(5))
def test_model_based_realises_task_acceleration(panda: PandaPlant, seed: int) -> None:
    q, qd, J, Jdot, M, nle, rng = _panda_state(panda, seed)
    assert np.linalg.cond(J) < 1e3  # away from singularities (else pick other seeds)
    xr_ddot = rng.normal(size=6)
    z = rng.normal(size=6) * 0.01
    f = np.concatenate([rng.normal(size=3) * 5.0, np.zeros(3)])
    q_home = np.array(panda.info.q_home)
    lam, K_z = 1e-6, 100.0
    results = {}
    for K_q, D_q in ((0.0, 0.0), (10.0, 2.0)):
        u = np.empty(6)
        tau = model_based_torque(
            K_z, lam, K_q, D_q, M, nle, J, Jdot, q, qd, q_home, z, xr_ddot, f, u
        )
        # true dynamics: M q̈ + nle = τ + Jᵀ f (the human force acts on the arm too)
        qdd = np.linalg.solve(M, tau + J.T @ f - nle)
        xdd = J @ qdd + Jdot @ qd
        np.testing.assert_allclose(xdd, xr_ddot - K_z * z, rtol=0, atol=1e-6)
        results[K_q] = (tau, qdd)
    # the dynamically consistent posture term acts in the joints but not on the task
    dtau = results[10.0][0] - results[0.0][0]
    assert np.linalg.norm(dtau) > 1e-2
    np.testing.assert_allclose(J @ (results[10.0][1] - results[0.0][1]), 0.0, atol=1e-8)


@pytest.mark.parametrize("seed", range(5))
def test_task_inertia_torque_agrees_with_pinocchio_rnea(panda: PandaPlant, seed: int) -> None:
    """Two algorithms: M J⁺(a - J̇q̇) + C q̇ (the feedforward of AdaptiveParams) equals
    pinocchio's recursive Newton-Euler inverse dynamics for q̈ = J⁺(a - J̇q̇) (the torque
    interface's gravity-free model), and gives the task the acceleration a."""
    import pinocchio as pin

    q, qd, J, Jdot, M, nle, rng = _panda_state(panda, seed)
    a = rng.normal(size=6)
    Jp = damped_pinv(J, 1e-6)
    tau = task_inertia_torque(M, J, Jp, Jdot, qd, a) + nle
    qdd = Jp @ (a - Jdot @ qd)
    rnea = pin.rnea(panda.pin_model, panda.pin_data, q, qd, qdd)
    np.testing.assert_allclose(tau, rnea, rtol=1e-9, atol=1e-9)
    xdd = J @ np.linalg.solve(M, tau - nle) + Jdot @ qd
    np.testing.assert_allclose(xdd, a, atol=1e-6)


def test_model_based_exact_rest_with_compensation(panda: PandaPlant) -> None:
    """z = 0, ẍ_r = 0, f = 0 at rest at q_home: gravity compensation only."""
    q = np.array(panda.info.q_home)
    panda.q[:] = q
    panda.qd[:] = 0.0
    mujoco.mj_forward(panda.model, panda.data)
    _x, _e, J, Jdot = panda.kinematics()
    M, nle = panda.dynamics()
    u = np.empty(6)
    zero6 = np.zeros(6)
    tau = model_based_torque(
        100.0, 1e-6, 10.0, 2.0, M, nle, J, Jdot, q, np.zeros(7), q, zero6, zero6, zero6, u
    )
    np.testing.assert_allclose(tau, nle, atol=1e-10)
    np.testing.assert_allclose(u, 0.0, atol=1e-10)


# --- passivity of fixed-rest impedance on the wrist -----------------------------------------------
def _fixed_rest_run(controller, amps, freqs, phases, T: float = 3.0, wrist=None):
    """A spring-damper human (G_H = 3, C_H = 0.15) following a smooth bounded x_Hd(t) on
    the wrist with fixed rest, G_d = 0. Returns the cumulative energy ∫ f·ẋ dt the human
    put in [J], the handle positions, the flags."""
    dt = 1e-3
    plant = WristPlant(wrist or WristParams(inertia_cm=0.01, damping=0.05, friction=0.02, dt=dt))
    config = LaneConfig(
        rest="fixed",
        limb=LimbParams(G_H=(3.0,), C_H=(0.15,)),
        impedance=ImpedanceParams(M_d=(0.01,), C_d=(0.8,), G_d=(0.0,)),
        controller=controller,
    )
    n = round(T / dt)
    lane = Lane("fixed", config, plant, capacity=n)
    lane.reset()
    t = np.arange(n) * dt
    env = min_jerk(t / 0.3)  # start at rest
    x_Hd = env * sum(
        a * (np.sin(2 * np.pi * f * t + p) - np.sin(p))
        for a, f, p in zip(amps, freqs, phases, strict=True)
    )
    for k in range(n):
        lane.step(float(t[k]), x_Hd[k : k + 1], k)
    lane.finish()
    sl = lane.layout.slices()
    rows = lane.rows
    f = rows[:, sl["f"]][:, 0]
    x = rows[:, sl["x"]][:, 0]
    x_next = np.append(x[1:], plant.q[0])
    energy = np.cumsum(f * (x_next - x))  # work of the human over each step
    flags = int(np.bitwise_or.reduce(rows[:, sl["flags"]].astype(np.int64)[:, 0]))
    return energy, x, x_next, flags


_CONTROLLERS = {
    "adaptive": AdaptiveParams(K=(1.0,), b=(0.1,) * 4),
    "adaptive_fast_decay": AdaptiveParams(K=(1.0,), b=(0.1,) * 4, a=Schedule("constant", 1.0)),
    "model_based": ModelBasedParams(),
}


@pytest.mark.parametrize("name", sorted(_CONTROLLERS))
@settings(max_examples=8, deadline=None)
@given(
    st.lists(st.floats(0.0, 0.5), min_size=3, max_size=3),
    st.lists(st.floats(0.1, 2.0), min_size=3, max_size=3),
    st.lists(st.floats(-math.pi, math.pi), min_size=3, max_size=3),
)
def test_fixed_rest_impedance_is_passive(name: str, amps, freqs, phases) -> None:
    """Fixed rest, G_d = 0: the robot never gives net energy back to the human,
    ∫₀ᵗ f·ẋ dt >= 0 for every t (up to the inner loop's tracking error)."""
    energy, _x, _x_next, flags = _fixed_rest_run(_CONTROLLERS[name], amps, freqs, phases)
    assert not flags & FAULT_FLAGS
    # (the adaptive loop may saturate and rate-limit for the larger profiles: passivity
    # must hold all the same)
    scale = max(float(np.max(np.abs(energy))), 1e-9)
    assert np.min(energy) >= -1e-3 * scale - 1e-9


def test_model_based_energy_balance_of_target() -> None:
    """With an exact model (no unmodelled friction or damping) the human's work equals the
    target impedance's energy: ∫ f·ẋ dt = ½ M_d ẋ² + ∫ C_d ẋ² dt (G_d = 0)."""
    energy, x, x_next, flags = _fixed_rest_run(
        ModelBasedParams(), [0.3, 0.1, 0.0], [0.7, 1.9, 1.0], [0.5, -1.0, 0.0],
        wrist=WristParams(inertia_cm=0.01, damping=0.0, friction=0.0),
    )  # fmt: skip
    assert not flags & FAULT_FLAGS
    v = (x_next - x) / 1e-3
    target = 0.5 * 0.01 * v**2 + np.cumsum(0.8 * v**2 * 1e-3)
    assert energy[-1] > 0.1  # [J] a real workout
    assert np.max(np.abs(energy - target)) <= 0.005 * energy.max()  # seen: 3e-4
