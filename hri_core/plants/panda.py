"""Franka Emika Panda plant: MuJoCo (ground truth) + pinocchio (the controller's model).

Both are built from the *same* URDF, the one shipped in the ``example-robot-data`` wheel
(``cmeel.prefix/share/example-robot-data/robots/panda_description/urdf/panda.urdf``),
located at run time through the installed distribution's file list.

Modelling decisions (each is checked by ``tests/test_panda_plant.py``)
-----------------------------------------------------------------------
- **Fingers welded.** The two prismatic finger joints are removed (MuJoCo) / locked at
  0 m, fingers closed (pinocchio, ``buildReducedModel``). The URDF's finger ``<mimic>``
  becomes a MuJoCo joint equality on import; it is deleted with the joints. The finger
  masses stay on the hand in both models.
- **Static bodies fused.** MuJoCo's ``fusestatic`` (the URDF default) merges
  ``panda_link0`` into the world and ``panda_link8``, ``panda_hand``, ``panda_hand_tcp``
  and the fingers into ``panda_link7`` (inertias combined exactly). The TCP survives as
  the site :data:`TCP_SITE`, which is created on ``panda_hand_tcp`` before compilation,
  so its pose is the URDF's. Fusing saves ~0.5 µs per ``mj_step``.
- **TCP / handle.** The handle the human holds is the URDF's ``panda_hand_tcp`` frame:
  ``panda_hand`` + 0.1034 m along the hand's z axis (= ``panda_link7`` + 0.2104 m along
  z, rotated −45° about z). Should a URDF lack that link, the same frame is created from
  ``panda_hand`` and :data:`TCP_OFFSET_M` in both models.
- **No contacts.** ``opt.disableflags |= mjDSBL_CONTACT`` and every geom has
  ``contype = conaffinity = 0``: the arm cannot self-collide (adjacent Panda collision
  meshes overlap and would otherwise produce spurious contact forces). Geoms (the
  collision STLs; URDF import drops the .dae visuals) are kept for MuJoCo's own viewer.
  Joint *limits* stay active (MuJoCo soft constraints): they are the arm's hard stops.
- **Integrator: semi-implicit Euler** (``mjINT_EULER``, default; ``"implicitfast"`` is
  accepted). The actuators are pure torque motors (no velocity-dependent gains) and
  the only passive velocity force is the URDF joint damping, which MuJoCo's Euler
  already integrates implicitly; implicitfast would buy nothing here and costs more.
  Controller damping enters through ``ctrl`` and is explicit in either integrator.
- **Joint damping:** the URDF's 0.003 N·m·s/rad per arm joint (a tiny unmodelled
  friction: pinocchio's ``nle`` does not contain it). No armature (URDF has none), no
  friction loss, so MuJoCo's ``M`` and ``qfrc_bias`` equal pinocchio's ``crba``/``nle``.
- **Actuators:** 7 ``motor`` actuators, gear 1, ``ctrlrange = ±TAU_LIMIT`` with
  ``ctrllimited``: MuJoCo clamps out-of-range torques; NaN/inf controls are zeroed by
  MuJoCo with a ``mjWARN_BADCTRL`` warning.
- **Step split.** :meth:`PandaPlant.step` runs ``mj_step1`` (kinematics at the current
  state), applies the human's force with ``mj_applyFT`` at the *current* TCP position
  (MuJoCo's own Jacobian), then ``mj_step2``. With the Euler integrator this equals one
  ``mj_step``; without the split the force would be mapped with the previous step's
  Jacobian.
- **Gravity compensated by the "firmware"** (``gravity_compensation=True``, default).
  Franka's torque interface takes torques *without* gravity: the robot adds its own
  gravity compensation (libfranka documentation, torque control). We model that with
  MuJoCo's per-body ``gravcomp = 1`` on every arm body: the *simulator* applies the
  exact gravity torques (into ``qfrc_passive``), the controller still receives no M, C,
  G. The model the controller may query (:meth:`PandaPlant.dynamics`, model-based loop
  only) then sees the arm as the torque interface presents it: pinocchio's gravity set
  to zero, so ``nle`` is C(q, q̇) q̇ alone. ``gravity_compensation=False`` leaves gravity
  to the controller (the adaptive law's θ_4 term) and keeps pinocchio's gravity.
- **Handle acceleration** comes from a MuJoCo ``framelinacc`` sensor on the TCP site,
  evaluated inside ``mj_step2`` at the state the step started from: the classical
  linear acceleration ``J(q_k) q̈_k + J̇(q_k, q̇_k) q̇_k`` [m/s²], world frame. MuJoCo's
  sensor reads ``a − g`` (its RNE starts from a world acceleration of −g); gravity is
  added back, so a TCP at rest reads 0.

Orientation error convention (``e_hold``)
-----------------------------------------
``R`` is the TCP rotation (columns: TCP axes in world coordinates) and ``R_ref`` the one
stored by :meth:`PandaPlant.reset`. ``e_hold = R_ref · log3(R_refᵀ R) = log3(R R_refᵀ)``
[rad], a rotation vector in the **world** frame such that ``R = Exp(e_hold) · R_ref``.
For small errors ``ė_hold ≈ ω`` (world-frame angular velocity), which is what the
angular rows of the LOCAL_WORLD_ALIGNED Jacobian produce, so ``(x, e_hold)`` and ``J``
are consistent. No quaternions are handed out (MuJoCo's internal ones are wxyz).
"""

from __future__ import annotations

import importlib.metadata
import sysconfig
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from hri_core.errors import ConfigError, PlantError
from hri_core.plants.base import FloatArray, Plant, PlantInfo
from hri_core.plants.sim_health import SimHealth

__all__ = [
    "ARM_JOINTS",
    "FINGER_JOINTS",
    "Q_HOME",
    "TAU_LIMIT",
    "TCP_FRAME",
    "TCP_OFFSET_M",
    "TCP_SITE",
    "PandaModels",
    "PandaPlant",
    "build_mujoco_model",
    "build_panda_models",
    "build_pinocchio_model",
    "find_panda_urdf",
]

_URDF_REL = "robots/panda_description/urdf/panda.urdf"
_PACKAGE_PREFIX = "package://example-robot-data/robots"

ARM_JOINTS: tuple[str, ...] = tuple(f"panda_joint{i}" for i in range(1, 8))
FINGER_JOINTS: tuple[str, ...] = ("panda_finger_joint1", "panda_finger_joint2")
TAU_LIMIT: tuple[float, ...] = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)  # (7,) [N·m]
Q_HOME: tuple[float, ...] = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)  # (7,) [rad]
TCP_FRAME = "panda_hand_tcp"  # pinocchio frame (URDF link) of the handle
TCP_SITE = "tcp"  # MuJoCo site of the handle
TCP_OFFSET_M = 0.1034  # [m] TCP along panda_hand's z axis (fallback if the URDF lacks it)
_HAND = "panda_hand"

_INTEGRATORS = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}


# --------------------------------------------------------------------------------------
# locating the URDF
# --------------------------------------------------------------------------------------
def find_panda_urdf() -> Path:
    """Path of ``panda.urdf`` inside the installed ``example-robot-data`` wheel.

    Looks in the distribution's file list first, then under every site-packages
    ``cmeel.prefix``. Raises :class:`PlantError` if neither has it.
    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
        for f in dist.files or ():
            if str(f).replace("\\", "/").endswith(_URDF_REL):
                p = Path(str(dist.locate_file(f)))
                if p.is_file():
                    return p.resolve()
    except importlib.metadata.PackageNotFoundError:
        pass
    roots = {sysconfig.get_paths()[k] for k in ("purelib", "platlib")}
    for root in roots:
        p = Path(root) / "cmeel.prefix" / "share" / "example-robot-data" / _URDF_REL
        if p.is_file():
            return p.resolve()
    raise PlantError("panda.urdf not found: is the example-robot-data wheel installed?")


def _robots_dir(urdf: Path) -> Path:
    """The ``.../example-robot-data/robots`` folder that ``package://`` URIs refer to."""
    return urdf.parents[2]  # urdf/ -> panda_description/ -> robots/


# --------------------------------------------------------------------------------------
# MuJoCo
# --------------------------------------------------------------------------------------
def build_mujoco_model(
    dt: float = 0.001,
    integrator: str = "euler",
    joint_damping: float | None = None,
    urdf: Path | None = None,
    gravity_compensation: bool = False,
    hand_mass: float = 0.0,
) -> mujoco.MjModel:
    """Compile the Panda (fingers welded, 7 torque motors, TCP site) as a MuJoCo model.

    ``dt`` [s] is the timestep; ``integrator`` is ``"euler"`` or ``"implicitfast"``;
    ``joint_damping`` [N·m·s/rad] overrides the URDF's (0.003) when given;
    ``gravity_compensation`` sets ``gravcomp = 1`` on every body (module docstring).
    ``hand_mass: [kg]`` adds the human hand as a point mass rigidly at the TCP, in the
    simulator only; its weight is carried by the human (gravcomp), its inertia by both.
    """
    if not (np.isfinite(dt) and 0.0 < dt <= 0.01):
        raise ConfigError(f"must be in (0, 0.01] s, got {dt!r}", key="plant.dt")
    if integrator not in _INTEGRATORS:
        raise ConfigError(
            f"must be one of {sorted(_INTEGRATORS)}, got {integrator!r}", key="plant.integrator"
        )
    if joint_damping is not None and not (np.isfinite(joint_damping) and joint_damping >= 0):
        raise ConfigError(f"must be >= 0, got {joint_damping!r}", key="plant.joint_damping")
    urdf = find_panda_urdf() if urdf is None else urdf
    robots = str(_robots_dir(urdf))

    spec = mujoco.MjSpec.from_file(str(urdf))
    for mesh in spec.meshes:  # package:// URIs -> installed files
        if mesh.file.startswith(_PACKAGE_PREFIX):
            mesh.file = robots + mesh.file[len(_PACKAGE_PREFIX) :]
    spec.compiler.discardvisual = False  # keep the (non-colliding) geoms for viewers
    spec.compiler.fusestatic = True

    # Weld the fingers: the mimic equality references the finger joints, so it goes first.
    for eq in list(spec.equalities):
        if eq.name1 in FINGER_JOINTS or eq.name2 in FINGER_JOINTS:
            spec.delete(eq)
    for jnt in list(spec.joints):
        if jnt.name in FINGER_JOINTS:
            spec.delete(jnt)
    names = [j.name for j in spec.joints]
    if tuple(names) != ARM_JOINTS:
        raise PlantError(f"unexpected joints after welding the fingers: {names}")

    # TCP site (pose of the URDF's panda_hand_tcp link; fallback: hand + offset on z).
    tcp_body = spec.body(TCP_FRAME)
    if tcp_body is not None:
        tcp_body.add_site(name=TCP_SITE, pos=[0.0, 0.0, 0.0])
    else:
        spec.body(_HAND).add_site(name=TCP_SITE, pos=[0.0, 0.0, TCP_OFFSET_M])

    if not (np.isfinite(hand_mass) and hand_mass >= 0):
        raise ConfigError(f"must be >= 0 [kg], got {hand_mass!r}", key="limb.M_H")
    if hand_mass > 0.0:
        parent = tcp_body if tcp_body is not None else spec.body(_HAND)
        hand = parent.add_body(name="human_hand", pos=[0.0, 0.0, 0.0])
        hand.mass = hand_mass
        hand.inertia = [1e-6 * hand_mass] * 3  # [kg·m²] a point mass, nearly
        hand.explicitinertial = True
        hand.gravcomp = 1.0

    if gravity_compensation:
        for body in spec.bodies:
            if body.name != "world":
                body.gravcomp = 1.0

    for geom in spec.geoms:
        geom.contype = 0
        geom.conaffinity = 0

    for jnt, lim in zip(spec.joints, TAU_LIMIT, strict=True):
        jnt.armature = 0.0
        jnt.frictionloss = 0.0
        if joint_damping is not None:
            jnt.damping[0] = joint_damping
        spec.add_actuator(
            name=f"{jnt.name}_motor",
            target=jnt.name,
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            gear=[1.0, 0, 0, 0, 0, 0],
            ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
            ctrlrange=[-lim, lim],
        )

    spec.add_sensor(
        name="tcp_linacc",
        type=mujoco.mjtSensor.mjSENS_FRAMELINACC,
        objtype=mujoco.mjtObj.mjOBJ_SITE,
        objname=TCP_SITE,
    )

    opt = spec.option
    opt.timestep = dt
    opt.integrator = _INTEGRATORS[integrator]
    opt.gravity = [0.0, 0.0, -9.81]  # [m/s²], same as pinocchio's default
    opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    return spec.compile()


# --------------------------------------------------------------------------------------
# pinocchio
# --------------------------------------------------------------------------------------
def build_pinocchio_model(urdf: Path | None = None) -> tuple[pin.Model, int]:
    """Reduced pinocchio model (fingers locked at 0 m) and the TCP frame id."""
    urdf = find_panda_urdf() if urdf is None else urdf
    full = pin.buildModelFromUrdf(str(urdf))
    lock = [full.getJointId(n) for n in FINGER_JOINTS if full.existJointName(n)]
    q_ref = pin.neutral(full)  # fingers at 0 m (closed), matching MuJoCo's qpos0
    model = pin.buildReducedModel(full, lock, q_ref)
    if tuple(model.names[1:]) != ARM_JOINTS:
        raise PlantError(f"unexpected pinocchio joints: {list(model.names)}")
    if not model.existFrame(TCP_FRAME):
        hand = model.frames[model.getFrameId(_HAND)]
        placement = hand.placement * pin.SE3(np.eye(3), np.array([0.0, 0.0, TCP_OFFSET_M]))
        model.addFrame(pin.Frame(TCP_FRAME, hand.parentJoint, placement, pin.FrameType.OP_FRAME))
    return model, model.getFrameId(TCP_FRAME)


@dataclass(frozen=True)
class PandaModels:
    """Everything built from the URDF."""

    mj_model: mujoco.MjModel
    pin_model: pin.Model
    tcp_frame_id: int  # pinocchio frame id of the TCP
    info: PlantInfo


def build_panda_models(
    dt: float = 0.001,
    integrator: str = "euler",
    joint_damping: float | None = None,
    gravity_compensation: bool = False,
    hand_mass: float = 0.0,
) -> PandaModels:
    """Build the MuJoCo model, the pinocchio model and the :class:`PlantInfo`."""
    urdf = find_panda_urdf()
    mj_model = build_mujoco_model(
        dt, integrator, joint_damping, urdf, gravity_compensation, hand_mass
    )
    pin_model, fid = build_pinocchio_model(urdf)
    if gravity_compensation:  # the controller's view through Franka's torque interface
        pin_model.gravity.linear = np.zeros(3)
    info = PlantInfo(
        name="panda",
        nq=7,
        n_human=3,
        n_task=6,
        dt=dt,
        tau_limit=TAU_LIMIT,
        q_min=tuple(float(v) for v in pin_model.lowerPositionLimit),
        q_max=tuple(float(v) for v in pin_model.upperPositionLimit),
        qd_max=tuple(float(v) for v in pin_model.velocityLimit),
        q_home=Q_HOME,
        force_unit="N",
        position_unit="m",
    )
    return PandaModels(mj_model, pin_model, fid, info)


# --------------------------------------------------------------------------------------
# the plant
# --------------------------------------------------------------------------------------
class PandaPlant:
    """Franka Panda implementing :class:`hri_core.plants.base.Plant`.

    - human coordinates (``n_human = 3``): TCP position in the world frame [m];
      ``f_human`` is a world-frame force [N] applied at the TCP;
    - task coordinates (``n_task = 6``): TCP position [m], then TCP orientation error
      ``e_hold`` [rad] (see module docstring).

    Attributes ``model``/``data`` are the MuJoCo ``MjModel``/``MjData``; ``pin_model``/
    ``pin_data`` the pinocchio ones; ``R_ref`` (3, 3) the held TCP orientation.
    Every returned array is a buffer owned by the plant, overwritten by the next call.
    """

    def __init__(
        self,
        dt: float = 0.001,
        integrator: str = "euler",
        joint_damping: float | None = None,
        gravity_compensation: bool = False,
        hand_mass: float = 0.0,
    ) -> None:
        self.gravity_compensation = gravity_compensation
        self.hand_mass = hand_mass  # [kg] the human hand at the TCP (simulator only)
        models = build_panda_models(dt, integrator, joint_damping, gravity_compensation, hand_mass)
        self.info: PlantInfo = models.info
        self.model: mujoco.MjModel = models.mj_model
        self.data: mujoco.MjData = mujoco.MjData(self.model)
        self.pin_model: pin.Model = models.pin_model
        self.pin_data: pin.Data = self.pin_model.createData()
        self.tcp_frame_id: int = models.tcp_frame_id

        m, d = self.model, self.data
        self.tcp_site_id: int = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, TCP_SITE)
        self._tcp_body: int = int(m.site_bodyid[self.tcp_site_id])
        sens = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "tcp_linacc")
        adr = int(m.sensor_adr[sens])

        # views into MjData (stable: MjData never reallocates its arrays)
        self.q: FloatArray = d.qpos  # (7,) [rad]
        self.qd: FloatArray = d.qvel  # (7,) [rad/s]
        self._ctrl: FloatArray = d.ctrl  # (7,) [N·m]
        self._qfrc_applied: FloatArray = d.qfrc_applied  # (7,) [N·m]
        self._site_xpos: FloatArray = d.site_xpos[self.tcp_site_id]  # (3,) [m] world
        self._site_xmat: FloatArray = d.site_xmat[self.tcp_site_id]  # (9,) row-major R
        self._sens_acc: FloatArray = d.sensordata[adr : adr + 3]  # (3,) [m/s²] world

        # preallocated outputs
        self._zero3: FloatArray = np.zeros(3)
        self._acc: FloatArray = np.zeros(3)  # (3,) [m/s²] world
        self._x: FloatArray = np.zeros(3)  # (3,) [m] TCP position, world
        self._e_hold: FloatArray = np.zeros(3)  # (3,) [rad] world rotation vector
        self._J: FloatArray = np.zeros((6, 7))  # [m/rad; 1] LOCAL_WORLD_ALIGNED, lin first
        self._Jdot: FloatArray = np.zeros((6, 7))  # time derivative of _J [1/s ...]
        self._M: FloatArray = np.zeros((7, 7))  # [kg·m²]
        self._nle: FloatArray = np.zeros(7)  # [N·m] Coriolis + centrifugal + gravity
        self._tcp_pos: FloatArray = np.zeros(3)  # (3,) [m] world, from MuJoCo
        self._tcp_R: FloatArray = np.zeros((3, 3))  # TCP rotation, world, from MuJoCo
        self._gravity: FloatArray = m.opt.gravity  # (3,) [m/s²] world (view)
        self.health = SimHealth(d, float(m.opt.timestep))
        # (mjNWARNING,) MuJoCo warnings since reset(); only ever grows (see SimHealth).
        self.warning_counts: NDArray[np.int32] = self.health.warning_counts
        self._R_ref: FloatArray = np.eye(3)  # (3, 3) held TCP orientation, world
        self._ref_inv = pin.SE3.Identity()  # rotation R_refᵀ, no translation
        self._lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self.reset()

    # --- simulator ---------------------------------------------------------------------
    def reset(self, q0: FloatArray | None = None) -> None:
        """Reset MuJoCo (``mj_resetData``: time, warnings, ctrl, applied forces) and put
        the arm at ``q0`` (7,) [rad] (default ``info.q_home``) at rest; store ``R_ref``."""
        q = np.asarray(self.info.q_home if q0 is None else q0, dtype=np.float64)
        if q.shape != (7,) or not np.all(np.isfinite(q)):
            raise ConfigError(f"must be 7 finite joint angles [rad], got {q0!r}", key="q0")
        mujoco.mj_resetData(self.model, self.data)
        self.health.clear()
        self.q[:] = q
        self.qd[:] = 0.0
        mujoco.mj_forward(self.model, self.data)
        self._acc[:] = 0.0
        pin.framesForwardKinematics(self.pin_model, self.pin_data, self.q)
        self.R_ref = self.pin_data.oMf[self.tcp_frame_id].rotation

    @property
    def R_ref(self) -> FloatArray:
        """(3, 3) reference TCP orientation (columns = TCP axes in world) for ``e_hold``;
        set by :meth:`reset`, may be reassigned (a copy is kept). Returns a copy."""
        return self._R_ref.copy()

    @R_ref.setter
    def R_ref(self, R: FloatArray) -> None:
        R = np.array(R, dtype=np.float64)
        if R.shape != (3, 3) or not np.allclose(R.T @ R, np.eye(3), atol=1e-9):
            raise ConfigError("must be a 3x3 rotation matrix", key="R_ref")
        self._R_ref = R
        self._ref_inv = pin.SE3(np.ascontiguousarray(R.T), np.zeros(3))

    def step(self, tau: FloatArray, f_human: FloatArray) -> None:
        """Advance one ``dt``: joint torques ``tau`` (7,) [N·m] (MuJoCo clamps them to
        ±``TAU_LIMIT``) and the human's force ``f_human`` (3,) [N, world frame] at the TCP.

        Never raises on bad values. ±inf or huge torques are silently clamped to
        ±``TAU_LIMIT`` (MuJoCo raises no warning for them); NaN controls are zeroed by
        MuJoCo (``mjWARN_BADCTRL``); a NaN/huge ``qpos``/``qvel``/``qacc`` makes MuJoCo
        reset the state to ``qpos0`` (all joints at 0 rad, *not* ``q_home``) and warn.
        New warnings are added to :attr:`warning_counts`, their number is stored in
        :attr:`last_step_warnings`, and every such MuJoCo reset increments
        :attr:`sim_resets` (bookkeeping in :class:`SimHealth`). Wrong array shapes are
        programming errors and do raise.
        """
        m, d = self.model, self.data
        self.health.before_step()
        self._ctrl[:] = tau
        mujoco.mj_step1(m, d)  # positions/velocities -> kinematics at the current state
        self._qfrc_applied[:] = 0.0
        mujoco.mj_applyFT(
            m, d, f_human, self._zero3, self._site_xpos, self._tcp_body, self._qfrc_applied
        )
        mujoco.mj_step2(m, d)  # forces, acceleration (and sensors), integration
        self.health.after_step(self.model)

    @property
    def last_step_warnings(self) -> int:
        return self.health.last_step_warnings

    @property
    def sim_resets(self) -> int:
        return self.health.sim_resets

    def handle_acceleration(self) -> FloatArray:
        """(3,) [m/s²] TCP linear acceleration, world frame, of the last step: MuJoCo's
        ``framelinacc`` sensor at the state the step started from, plus gravity (MuJoCo's
        RNE starts from a world acceleration of −g, so the raw sensor reads +9.81 m/s²
        upward at rest; this returns 0 at rest)."""
        np.add(self._sens_acc, self._gravity, out=self._acc)
        return self._acc

    def tcp_position_mujoco(self) -> FloatArray:
        """(3,) [m] TCP site position in the world frame at the *current* ``q``.

        Runs ``mj_kinematics`` (after a step MuJoCo's positions lag by one step)."""
        mujoco.mj_kinematics(self.model, self.data)
        self._tcp_pos[:] = self._site_xpos
        return self._tcp_pos

    def tcp_rotation_mujoco(self) -> FloatArray:
        """(3, 3) TCP site rotation (columns = TCP axes in world) at the current ``q``."""
        mujoco.mj_kinematics(self.model, self.data)
        self._tcp_R.reshape(9)[:] = self._site_xmat
        return self._tcp_R

    # --- model -------------------------------------------------------------------------
    def kinematics(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Pinocchio at the current simulator ``q``, ``qd``: ``(x, e_hold, J, Jdot)``.

        - ``x`` (3,) [m] TCP position, world;
        - ``e_hold`` (3,) [rad] ``log3(R R_refᵀ) = R_ref log3(R_refᵀ R)``, world frame;
        - ``J`` (6, 7) TCP frame Jacobian, LOCAL_WORLD_ALIGNED, rows (v [m/s], ω [rad/s]);
        - ``Jdot`` (6, 7) its time derivative along the current motion.
        """
        pm, pd, fid = self.pin_model, self.pin_data, self.tcp_frame_id
        pin.computeJointJacobiansTimeVariation(pm, pd, self.q, self.qd)
        oMf = pin.updateFramePlacement(pm, pd, fid)
        self._J[:] = pin.getFrameJacobian(pm, pd, fid, self._lwa)
        self._Jdot[:] = pin.getFrameJacobianTimeVariation(pm, pd, fid, self._lwa)
        self._x[:] = oMf.translation
        self._e_hold[:] = pin.log3((oMf * self._ref_inv).rotation)  # log3(R R_refᵀ)
        return self._x, self._e_hold, self._J, self._Jdot

    def dynamics(self) -> tuple[FloatArray, FloatArray]:
        """Pinocchio ``(M (7, 7) [kg·m²], nle (7,) [N·m])`` at the current ``q``, ``qd``.

        ``M`` is exactly symmetric; ``nle`` = C(q, q̇)q̇ + g(q). Joint damping
        (0.003 N·m·s/rad in the simulator) is not in this model."""
        pm, pd = self.pin_model, self.pin_data
        # pinocchio's Python crba already mirrors the upper triangle it computes into the
        # lower one (checked by the tests: M == Mᵀ exactly), so no extra symmetrisation
        self._M[:] = pin.crba(pm, pd, self.q)
        self._nle[:] = pin.nonLinearEffects(pm, pd, self.q, self.qd)
        return self._M, self._nle


if TYPE_CHECKING:  # mypy: PandaPlant satisfies the Plant protocol structurally

    def _is_a_plant(p: PandaPlant) -> Plant:
        return p
