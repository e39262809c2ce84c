"""A 1-DOF wrist standing for Nancy's left wrist (paper Section V, Fig. 3).

One hinge carrying a handle plate: inertia, viscous damping and Coulomb friction that
the adaptive controller does not know, gravity switchable. The robot description is one
URDF generated here from :class:`WristParams`; MuJoCo simulates it (ground truth) and
pinocchio models it (for the model-based loop and for the agreement test). The human's
task coordinate is the wrist angle itself: x = q [rad], J = 1, J̇ = 0; the human's
"force" is a torque about the hinge [N·m].

All values are ours: the paper does not give Nancy's wrist parameters. They are the
order of a small humanoid wrist with a hand plate (0.4 kg, 5 cm lever).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from ..errors import ConfigError
from .base import FloatArray, PlantInfo
from .sim_health import SimHealth


@dataclass(frozen=True)
class WristParams:
    """``mass: [kg]`` of the plate at ``lever: [m]`` from the axis, ``inertia_cm:
    [kg·m²]`` about its centre, ``damping: [N·m·s/rad]``, ``friction: [N·m]`` (Coulomb,
    MuJoCo frictionloss), ``gravity``: plate swinging in a vertical plane (True) or a
    horizontal one, ``tau_limit: [N·m]``, ``q_limit: [rad]``, ``qd_max: [rad/s]``,
    ``dt: [s]``. ``hand_inertia: [kg·m²]`` is the human hand's, rigidly on the plate:
    only the simulator carries it (the controller's model does not know it)."""

    mass: float = 0.4
    lever: float = 0.05
    inertia_cm: float = 1.0e-3
    damping: float = 0.02
    friction: float = 0.005
    gravity: bool = False
    tau_limit: float = 5.0
    q_limit: float = 2.5
    qd_max: float = 10.0
    dt: float = 1e-3
    hand_inertia: float = 0.0

    def __post_init__(self) -> None:
        for key in ("mass", "lever", "inertia_cm", "tau_limit", "q_limit", "qd_max", "dt"):
            v = getattr(self, key)
            if not math.isfinite(v) or v <= 0:
                raise ConfigError(f"must be finite and > 0, got {v!r}", key=f"plant.{key}")
        for key in ("damping", "friction", "hand_inertia"):
            v = getattr(self, key)
            if not math.isfinite(v) or v < 0:
                raise ConfigError(f"must be finite and >= 0, got {v!r}", key=f"plant.{key}")
        if self.dt > 0.01:
            raise ConfigError(
                f"must be <= 0.01 s for a stable simulation, got {self.dt}", key="plant.dt"
            )

    @property
    def inertia_about_axis(self) -> float:
        """[kg·m²] I_cm + m·l² (parallel-axis theorem)."""
        return self.inertia_cm + self.mass * self.lever**2

    def urdf(self) -> str:
        """The wrist's URDF: one revolute joint about y; the plate's centre of mass on +x,
        so gravity (-z) pulls with torque m·g·l·cos(q)."""
        i = self.inertia_cm
        return f"""<?xml version="1.0"?>
<robot name="wrist">
  <link name="base">
    <inertial><origin xyz="0 0 0"/><mass value="1.0"/>
      <inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="wrist" type="revolute">
    <parent link="base"/><child link="plate"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="{-self.q_limit}" upper="{self.q_limit}" effort="{self.tau_limit}"
           velocity="{self.qd_max}"/>
    <dynamics damping="{self.damping}" friction="{self.friction}"/>
  </joint>
  <link name="plate">
    <inertial><origin xyz="{self.lever} 0 0"/><mass value="{self.mass}"/>
      <inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="{self.lever} 0 0"/><geometry><box size="0.1 0.06 0.01"/></geometry>
    </visual>
  </link>
</robot>
"""


class WristPlant:
    """MuJoCo simulation + pinocchio model of :class:`WristParams` (implements
    :class:`~hri_core.plants.base.Plant`)."""

    def __init__(self, params: WristParams | None = None) -> None:
        self.params = p = params or WristParams()
        urdf = p.urdf()
        spec = mujoco.MjSpec.from_string(urdf)
        spec.option.timestep = p.dt
        spec.option.gravity = [0.0, 0.0, -9.81 if p.gravity else 0.0]
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
        # the hand: a rigid inertia about the hinge, in the simulator only
        spec.joints[0].armature = spec.joints[0].armature + p.hand_inertia
        self.hand_mass = p.hand_inertia
        act = spec.add_actuator()
        act.name = "wrist_motor"
        act.target = "wrist"
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.ctrllimited = True
        act.ctrlrange = [-p.tau_limit, p.tau_limit]
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.pin_model = pin.buildModelFromXML(urdf)
        self.pin_model.gravity.linear = np.array([0.0, 0.0, -9.81 if p.gravity else 0.0])
        self.pin_data = self.pin_model.createData()
        self.info = PlantInfo(
            name="wrist",
            nq=1,
            n_human=1,
            n_task=1,
            dt=p.dt,
            tau_limit=(p.tau_limit,),
            q_min=(-p.q_limit,),
            q_max=(p.q_limit,),
            qd_max=(p.qd_max,),
            q_home=(0.0,),
            force_unit="N·m",
            position_unit="rad",
        )
        self.q: FloatArray = self.data.qpos
        self.qd: FloatArray = self.data.qvel
        self.health = SimHealth(self.data, p.dt)
        self.warning_counts = self.health.warning_counts  # only ever grows (SimHealth)
        self._ctrl = self.data.ctrl
        self._qfrc = self.data.qfrc_applied
        self._J = np.ones((1, 1))
        self._Jdot = np.zeros((1, 1))
        self._e_hold = np.zeros(0)
        self._M = np.zeros((1, 1))
        self._nle = np.zeros(1)

    def reset(self, q0: FloatArray | None = None) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self.health.clear()
        self.data.qpos[:] = self.info.q_home if q0 is None else q0
        mujoco.mj_forward(self.model, self.data)

    def step(self, tau: FloatArray, f_human: FloatArray) -> None:
        """Motor torque ``tau: (1,) [N·m]``; the human's torque ``f_human: (1,) [N·m]``
        about the hinge (J = 1)."""
        self._ctrl[0] = tau[0]
        self._qfrc[0] = f_human[0]
        self.health.before_step()
        mujoco.mj_step(self.model, self.data)
        self.health.after_step(self.model)

    def handle_acceleration(self) -> FloatArray:
        return self.data.qacc

    def kinematics(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        return self.q, self._e_hold, self._J, self._Jdot

    def dynamics(self) -> tuple[FloatArray, FloatArray]:
        q = self.q.copy()
        qd = self.qd.copy()
        self._M[:] = pin.crba(self.pin_model, self.pin_data, q)
        self._nle[:] = pin.nonLinearEffects(self.pin_model, self.pin_data, q, qd)
        return self._M, self._nle

    def handle_pose(self) -> tuple[FloatArray, FloatArray]:
        """World position [m] and orientation (wxyz) of the plate, for 3D views."""
        return self.data.xpos[1].copy(), self.data.xquat[1].copy()
