"""The Panda plant: MuJoCo (ground truth) against pinocchio (the controller's model).

The agreement tests print the largest error they saw (run with ``-s`` to read them).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from hri_core.errors import ConfigError
from hri_core.plants.base import Plant, PlantInfo
from hri_core.plants.panda import (
    Q_HOME,
    TAU_LIMIT,
    TCP_FRAME,
    PandaPlant,
    build_mujoco_model,
    find_panda_urdf,
)

N_RANDOM = 50  # random states per agreement test (brief: >= 20)
TOL = 1e-9  # agreement tolerance, MuJoCo vs pinocchio (seen: ~1e-14)


@pytest.fixture
def plant() -> PandaPlant:
    return PandaPlant()


def _random_states(plant: PandaPlant, n: int, seed: int = 0):
    """``n`` pairs (q (7,) [rad] strictly inside the limits, qd (7,) [rad/s] within qd_max)."""
    rng = np.random.default_rng(seed)
    lo, hi = np.array(plant.info.q_min), np.array(plant.info.q_max)
    vmax = np.array(plant.info.qd_max)
    for _ in range(n):
        q = lo + (hi - lo) * rng.uniform(0.02, 0.98, 7)
        qd = vmax * rng.uniform(-1.0, 1.0, 7)
        yield q, qd


def _set_state(plant: PandaPlant, q: np.ndarray, qd: np.ndarray) -> None:
    plant.q[:] = q
    plant.qd[:] = qd
    mujoco.mj_forward(plant.model, plant.data)


# --- structure --------------------------------------------------------------------------
def test_info_matches_urdf(plant: PandaPlant) -> None:
    info = plant.info
    assert isinstance(info, PlantInfo)
    assert (info.name, info.nq, info.n_human, info.n_task) == ("panda", 7, 3, 6)
    assert (info.force_unit, info.position_unit) == ("N", "m")
    assert info.dt == pytest.approx(0.001) == plant.model.opt.timestep
    assert info.tau_limit == TAU_LIMIT == (87.0,) * 4 + (12.0,) * 3
    np.testing.assert_array_equal(info.tau_limit, plant.pin_model.effortLimit)  # URDF effort
    np.testing.assert_array_equal(info.q_min, plant.model.jnt_range[:, 0])
    np.testing.assert_array_equal(info.q_max, plant.model.jnt_range[:, 1])
    assert info.qd_max == (2.175,) * 4 + (2.61,) * 3
    assert info.q_home == Q_HOME
    assert np.all(np.array(info.q_min) < info.q_home) and np.all(np.array(info.q_home) < info.q_max)


def test_mujoco_model_structure(plant: PandaPlant) -> None:
    m = plant.model
    assert (m.nq, m.nv, m.nu, m.neq) == (7, 7, 7, 0)  # fingers welded, mimic equality gone
    assert [m.joint(i).name for i in range(m.njnt)] == [f"panda_joint{i}" for i in range(1, 8)]
    np.testing.assert_array_equal(m.dof_armature, 0.0)
    np.testing.assert_array_equal(m.dof_frictionloss, 0.0)
    np.testing.assert_allclose(m.dof_damping, 0.003)  # the URDF's joint damping
    assert np.all(m.actuator_ctrllimited)
    np.testing.assert_array_equal(m.actuator_ctrlrange[:, 1], TAU_LIMIT)
    np.testing.assert_array_equal(m.actuator_ctrlrange[:, 0], -np.array(TAU_LIMIT))
    np.testing.assert_array_equal(m.actuator_gear[:, 0], 1.0)
    np.testing.assert_array_equal(m.actuator_trnid[:, 0], np.arange(7))
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 0)
    assert m.ngeom > 0  # collision meshes kept for viewers
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    np.testing.assert_array_equal(m.opt.gravity, [0.0, 0.0, -9.81])


def test_urdf_found_in_installed_wheel() -> None:
    p = find_panda_urdf()
    assert p.is_file() and p.name == "panda.urdf"
    assert "example-robot-data" in p.as_posix()


def test_bad_build_parameters() -> None:
    with pytest.raises(ConfigError):
        build_mujoco_model(dt=0.0)
    with pytest.raises(ConfigError):
        build_mujoco_model(integrator="rk5")
    with pytest.raises(ConfigError):
        build_mujoco_model(joint_damping=-1.0)


def test_implicitfast_option_builds() -> None:
    p = PandaPlant(integrator="implicitfast", joint_damping=0.0)
    assert p.model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    np.testing.assert_array_equal(p.model.dof_damping, 0.0)
    p.step(p.dynamics()[1].copy(), np.zeros(3))
    assert p.last_step_warnings == 0


def test_satisfies_plant_protocol(plant: PandaPlant) -> None:
    members = [n for n in dir(Plant) if not n.startswith("_")] + list(Plant.__annotations__)
    for name in members:
        assert hasattr(plant, name), name
    assert np.shares_memory(plant.q, plant.data.qpos)
    assert np.shares_memory(plant.qd, plant.data.qvel)
    assert plant.q.shape == plant.qd.shape == (7,)


# --- MuJoCo vs pinocchio at random states -----------------------------------------------
def test_mass_matrix_and_bias_agree(plant: PandaPlant) -> None:
    m, d = plant.model, plant.data
    M_mj = np.zeros((7, 7))
    err_M = err_b = 0.0
    for q, qd in _random_states(plant, N_RANDOM):
        _set_state(plant, q, qd)
        mujoco.mj_fullM(m, d, M_mj)
        M, nle = plant.dynamics()
        np.testing.assert_array_equal(M, M.T)
        err_M = max(err_M, np.abs(M - M_mj).max())
        err_b = max(err_b, np.abs(nle - d.qfrc_bias).max())
    print(f"\nmax |M_mj - M_pin| = {err_M:.2e} kg·m², max |qfrc_bias - nle| = {err_b:.2e} N·m")
    assert err_M < TOL and err_b < TOL


def test_tcp_pose_and_jacobian_agree(plant: PandaPlant) -> None:
    m, d, sid = plant.model, plant.data, plant.tcp_site_id
    jacp, jacr = np.zeros((3, 7)), np.zeros((3, 7))
    jdp, jdr = np.zeros((3, 7)), np.zeros((3, 7))
    err_x = err_R = err_J = err_Jd = 0.0
    for q, qd in _random_states(plant, N_RANDOM, seed=1):
        _set_state(plant, q, qd)
        x, _e, J, Jdot = plant.kinematics()
        R_pin = plant.pin_data.oMf[plant.tcp_frame_id].rotation
        mujoco.mj_jacSite(m, d, jacp, jacr, sid)
        mujoco.mj_jacDot(m, d, jdp, jdr, d.site_xpos[sid], int(m.site_bodyid[sid]))
        err_x = max(err_x, np.abs(x - d.site_xpos[sid]).max())
        err_R = max(err_R, np.abs(R_pin - d.site_xmat[sid].reshape(3, 3)).max())
        err_J = max(err_J, np.abs(J - np.vstack([jacp, jacr])).max())
        err_Jd = max(err_Jd, np.abs(Jdot - np.vstack([jdp, jdr])).max())
    print(
        f"\nmax TCP error: position {err_x:.2e} m, rotation {err_R:.2e}, "
        f"J {err_J:.2e}, Jdot (vs mj_jacDot) {err_Jd:.2e}"
    )
    assert max(err_x, err_R, err_J, err_Jd) < TOL


def test_tcp_is_hand_plus_offset(plant: PandaPlant) -> None:
    """The handle is panda_hand + 0.1034 m along the hand's z axis."""
    pm, pd = plant.pin_model, plant.pin_data
    x, *_ = plant.kinematics()
    pin.framesForwardKinematics(pm, pd, plant.q)
    hand = pd.oMf[pm.getFrameId("panda_hand")]
    np.testing.assert_allclose(x, hand.translation + 0.1034 * hand.rotation[:, 2], atol=1e-12)
    assert pm.frames[plant.tcp_frame_id].name == TCP_FRAME
    np.testing.assert_allclose(plant.tcp_position_mujoco(), x, atol=1e-12)


def test_jdot_matches_finite_difference_of_j(plant: PandaPlant) -> None:
    h = 1e-6  # [s]
    err = 0.0
    for q, qd in _random_states(plant, 20, seed=2):
        _set_state(plant, q, qd)
        Jdot = plant.kinematics()[3].copy()
        plant.q[:] = q + 0.5 * h * qd
        J_plus = plant.kinematics()[2].copy()
        plant.q[:] = q - 0.5 * h * qd
        J_minus = plant.kinematics()[2].copy()
        err = max(err, np.abs((J_plus - J_minus) / h - Jdot).max())
    print(f"\nmax |dJ/dt (central difference) - Jdot| = {err:.2e}")
    assert err < 1e-6


# --- step ------------------------------------------------------------------------------
def test_human_force_maps_through_jacobian_transpose(plant: PandaPlant) -> None:
    rng = np.random.default_rng(3)
    err = 0.0
    for q, qd in _random_states(plant, 20, seed=3):
        plant.reset(q)
        plant.qd[:] = qd
        f = rng.uniform(-50.0, 50.0, 3)  # [N] world frame
        J = plant.kinematics()[2].copy()  # at the state the step starts from
        plant.step(np.zeros(7), f)
        assert plant.last_step_warnings == 0
        err = max(err, np.abs(plant.data.qfrc_applied - J[:3].T @ f).max())
    print(f"\nmax |qfrc_applied - Jᵀf| = {err:.2e} N·m")
    assert err < TOL


def test_gravity_compensation_holds_still(plant: PandaPlant) -> None:
    plant.reset()
    q0 = plant.q.copy()
    warnings = 0
    for _ in range(1000):  # 1 s
        _M, nle = plant.dynamics()
        plant.step(nle.copy(), np.zeros(3))
        warnings += plant.last_step_warnings
    drift = np.abs(plant.q - q0).max()
    print(f"\ndrift after 1 s of tau = nle: {drift:.2e} rad")
    assert warnings == 0
    assert plant.warning_counts.sum() == 0 and plant.data.warning.number.sum() == 0
    assert drift < 1e-3
    assert np.abs(plant.qd).max() < 1e-3
    np.testing.assert_allclose(plant.handle_acceleration(), 0.0, atol=1e-9)
    np.testing.assert_allclose(plant.kinematics()[1], 0.0, atol=1e-9)
    assert plant.data.time == pytest.approx(1.0)


def test_without_compensation_the_arm_falls(plant: PandaPlant) -> None:
    plant.reset()
    z0 = plant.kinematics()[0][2]
    for _ in range(200):
        plant.step(np.zeros(7), np.zeros(3))
    x = plant.kinematics()[0]
    assert x[2] < z0 - 0.01
    # MuJoCo's site, refreshed at the current q, agrees with pinocchio while moving
    assert np.abs(plant.qd).max() > 0.1
    np.testing.assert_allclose(plant.tcp_position_mujoco(), x, atol=1e-12)
    R = plant.pin_data.oMf[plant.tcp_frame_id].rotation
    np.testing.assert_allclose(plant.tcp_rotation_mujoco(), R, atol=1e-12)


def test_torques_beyond_limits_are_clipped() -> None:
    a, b = PandaPlant(), PandaPlant()
    signs = np.array([1, -1, 1, -1, 1, -1, 1], dtype=float)
    limit = np.array(TAU_LIMIT)
    for _ in range(5):
        a.step(10.0 * limit * signs, np.zeros(3))
        assert a.last_step_warnings == 0
        b.step(limit * signs, np.zeros(3))
        np.testing.assert_array_equal(a.data.actuator_force, limit * signs)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.qd, b.qd)


def test_handle_acceleration_is_j_qacc_plus_jdot_qd(plant: PandaPlant) -> None:
    rng = np.random.default_rng(4)
    err = 0.0
    for q, qd in _random_states(plant, 20, seed=4):
        plant.reset(q)
        plant.qd[:] = 0.3 * qd
        _x, _e, J, Jdot = (a.copy() for a in plant.kinematics())
        qd_k = plant.qd.copy()
        plant.step(rng.uniform(-5.0, 5.0, 7), rng.uniform(-20.0, 20.0, 3))
        expected = J[:3] @ plant.data.qacc + Jdot[:3] @ qd_k
        err = max(err, np.abs(plant.handle_acceleration() - expected).max())
    print(f"\nmax |handle_acceleration - (J q̈ + J̇ q̇)| = {err:.2e} m/s²")
    assert err < 1e-8


def test_e_hold_convention(plant: PandaPlant) -> None:
    """e_hold = log3(R R_refᵀ) (world frame): R = Exp(e_hold) R_ref, ė ≈ ω (world)."""
    plant.reset()
    np.testing.assert_allclose(plant.kinematics()[1], 0.0, atol=1e-12)
    R_ref = plant.R_ref.copy()
    rng = np.random.default_rng(5)
    plant.q[:] += rng.uniform(-0.3, 0.3, 7)
    _x, e, _J, _Jd = plant.kinematics()
    R = plant.pin_data.oMf[plant.tcp_frame_id].rotation
    np.testing.assert_allclose(pin.exp3(e) @ R_ref, R, atol=1e-12)
    np.testing.assert_allclose(e, R_ref @ pin.log3(R_ref.T @ R), atol=1e-12)
    # small motion from the reference: the angular rows of J give ė
    plant.reset()
    qd = rng.uniform(-1.0, 1.0, 7)
    J = plant.kinematics()[2].copy()
    plant.q[:] += 1e-6 * qd
    np.testing.assert_allclose(plant.kinematics()[1] / 1e-6, J[3:] @ qd, rtol=1e-4, atol=1e-8)


def test_step_never_raises_on_bad_values(
    plant: PandaPlant, monkeypatch: pytest.MonkeyPatch, tmp_path
) -> None:
    monkeypatch.chdir(tmp_path)  # MuJoCo appends its warnings to ./MUJOCO_LOG.TXT
    W = mujoco.mjtWarning
    nan3, nan7, zero3, zero7 = np.full(3, np.nan), np.full(7, np.nan), np.zeros(3), np.zeros(7)
    seen = 0

    def step_expect(tau: np.ndarray, f: np.ndarray, n_new: int, resets: int) -> None:
        nonlocal seen
        plant.step(tau, f)
        assert plant.last_step_warnings == n_new
        seen += n_new
        assert plant.warning_counts.sum() == seen  # only ever grows
        assert plant.sim_resets == resets
        assert np.all(np.isfinite(plant.q)) and np.all(np.isfinite(plant.qd))

    step_expect(zero7, zero3, 0, 0)
    step_expect(nan7, zero3, 1, 0)  # NaN control: zeroed, warned, no reset
    assert plant.warning_counts[W.mjWARN_BADCTRL] == 1
    step_expect(zero7, nan3, 1, 1)  # NaN force -> NaN qacc: MuJoCo resets the state
    assert plant.warning_counts[W.mjWARN_BADQACC] == 1
    # again: MuJoCo's own counters do not show it (before 4.1 the reset zeroed them and
    # counted 1 again; 4.1 neither warns nor resets, and SimHealth resets the NaN state),
    # but the plant's bookkeeping does, and the state is finite
    step_expect(zero7, nan3, 1, 2)
    assert plant.warning_counts[W.mjWARN_BADQACC] == 2
    step_expect(zero7, np.array([1e300, 0.0, 0.0]), 1, 3)  # huge force
    step_expect(zero7, zero3, 0, 3)  # healthy again (from qpos0)
    # ±inf (and huge) torques are not "bad" for MuJoCo 4: silently clamped to ctrlrange
    step_expect(np.full(7, np.inf), zero3, 0, 3)
    np.testing.assert_array_equal(plant.data.actuator_force, TAU_LIMIT)

    plant.reset()
    assert plant.sim_resets == 0 and plant.warning_counts.sum() == 0
    seen = 0
    step_expect(zero7, nan3, 1, 1)  # a reset in the very first step after reset()
    plant.reset()
    plant.data.qvel[:] = 1e12  # huge velocity: BADQVEL
    seen = 0
    step_expect(zero7, zero3, 1, 1)
    assert plant.warning_counts[W.mjWARN_BADQVEL] == 1


def test_reset_validates_and_sets_state(plant: PandaPlant) -> None:
    q0 = np.array([0.1, -0.5, 0.2, -2.0, 0.3, 1.8, 0.4])
    plant.step(np.ones(7), np.ones(3))
    plant.reset(q0)
    np.testing.assert_array_equal(plant.q, q0)
    np.testing.assert_array_equal(plant.qd, 0.0)
    assert plant.data.time == 0.0
    R = plant.pin_data.oMf[plant.tcp_frame_id].rotation
    np.testing.assert_allclose(plant.R_ref, R)
    np.testing.assert_allclose(plant.tcp_rotation_mujoco(), R, atol=1e-12)
    for bad in (np.zeros(6), np.full(7, np.nan)):
        with pytest.raises(ConfigError):
            plant.reset(bad)
    with pytest.raises(ConfigError):
        plant.R_ref = 2.0 * np.eye(3)
    plant.R_ref = np.eye(3)  # hold a different orientation: e_hold = log3(R)
    np.testing.assert_allclose(plant.kinematics()[1], pin.log3(R), atol=1e-12)


def test_outputs_are_preallocated_buffers(plant: PandaPlant) -> None:
    x1, e1, J1, Jd1 = plant.kinematics()
    M1, n1 = plant.dynamics()
    plant.step(np.zeros(7), np.zeros(3))
    x2, e2, J2, Jd2 = plant.kinematics()
    M2, n2 = plant.dynamics()
    assert x1 is x2 and e1 is e2 and J1 is J2 and Jd1 is Jd2 and M1 is M2 and n1 is n2
    assert plant.handle_acceleration() is plant.handle_acceleration()
    assert J1.shape == Jd1.shape == (6, 7) and M1.shape == (7, 7)
    assert x1.shape == e1.shape == (3,) and n1.shape == (7,)
