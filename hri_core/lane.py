"""A lane: one plant + one human limb + (optionally) one estimator + one inner loop,
stepped at dt (docs/design.md, "Data flow of one step").

The "fixed" and "intent" lanes are the same code with a different rest policy:
``rest = "fixed"`` keeps x_d at the start position (fixed-rest impedance), ``rest =
"intent"`` sets x_d from the RBF-network estimate x̂_Hd (Section IV: x_d = x̂_Hd).

One lane step is one call of :func:`lane_kernel`, which composes the blocks' own kernels
(limb, sensor, estimator, impedance reference, controller, safety) in the order of the
data flow, then one simulator step. Everything it computes lands in one telemetry row.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numba import types
from numba.experimental import structref

from ._jit import kernel
from .controllers import (
    N_PACK,
    P_DAMPING,
    AdaptiveParams,
    ModelBasedParams,
    adaptive_torque,
    damped_pinv,
    matvec,
    model_based_torque,
    task_inertia_torque,
)
from .errors import ConfigError, PlantError
from .impedance import ImpedanceParams, impedance_reference
from .limb import EFFORT_MAX_GAIN, LimbParams, SensorParams, limb_force, sensor_step
from .plants.base import Plant
from .rbfnn import Estimator, RbfParams
from .rest_policy import (
    MOVING_REST,
    N_RP,
    N_STATE,
    R_FIXED,
    R_ROBUST,
    REST_POLICIES,
    RP_DEAD,
    RP_FLP,
    RP_JL_BAND,
    RP_JL_TIME,
    S_DAMP,
    S_FLP,
    S_XRDD,
    AssistParams,
    RestParams,
    RestPolicy,
    joint_limit_rows,
    pack_rest_params,
    quiet_gain,
    rest_step,
)
from .safety import (
    FLAG_BAD_FORCE,
    FLAG_BAD_STATE,
    FLAG_BAD_TARGET,
    FLAG_FORCE_CAP,
    FLAG_OVERSPEED,
    FLAG_RATE_LIMITED,
    FLAG_SATURATED,
    FLAG_SIM_WARNING,
    FLAG_SPEED_LIMIT,
    FLAG_WORKSPACE,
    SafetyParams,
    safety_step,
)
from .telemetry_layout import (
    F_E_HOLD,
    F_F,
    F_F_LIMB,
    F_F_MEAS,
    F_FLAGS,
    F_Q,
    F_QD,
    F_SIM_WARNINGS,
    F_T,
    F_TAU,
    F_THETA,
    F_U,
    F_W_NORM,
    F_X,
    F_X_D,
    F_X_HAT,
    F_X_HD,
    F_XD,
    F_XD_D,
    F_XDD,
    F_XDD_D,
    F_Z,
    Layout,
)

# Indices into the float64 configuration vector handed to the kernel.
C_DT, C_CAP, C_KLP, C_REST, C_CTRL, C_ALPHA, C_DERIV, C_KZ, C_LAM, C_KQ = range(10)
C_DQ, C_RATE, C_MAXF, C_HAS_WS, C_HOLD_L, C_VMAX, C_DELAY_N, C_RHO, C_KAPPA = range(10, 19)
C_MH, C_DRIFT, C_VALARM, C_FF = range(19, 23)  # C_FF: the feedforward's low-pass (0: off)
C_RP0 = 23  # the rest policy's parameter block (rest_policy.RP_*), N_RP values
N_CFG = C_RP0 + N_RP
# Indices into the per-lane integer state.
I_WARN = 0  # MuJoCo warnings counted so far
I_KPREV = 1  # telemetry row of the previous step (-1: none)
I_FBUF = 2  # next slot of the delay line
N_ISTATE = 3
RECOVER_FLAGS = FLAG_SIM_WARNING | FLAG_BAD_STATE

# Every per-lane array the kernel touches, in one StructRef (one cheap argument instead
# of forty: the call overhead dominated the step otherwise). Lane.__init__ fills them by
# these names and checks that it names every one.
LANE_FIELDS = (
    "rows",  # telemetry (T, width)
    "cols",  # (len(FIELDS) + 1,) int64 column offsets (telemetry_layout.Layout.offsets)
    "cfg",  # configuration vector (N_CFG,)
    "q",  # plant views ...
    "qd",
    "x",
    "e_hold",
    "J",
    "Jdot",
    "xdd",
    "M",
    "nle",
    "warn",
    "limb_gains",  # limb (3, nh): M_H, C_H(t), G_H(t)
    "bias",  # sensor bias (nh,)
    "workspace",  # box (2, nh)
    "imp",  # impedance gains (6, nt)
    "K",  # controller K (nt,)
    "P",  # adaptive params (controllers.N_PACK,)
    "lims",  # safety (4, nq)
    "saf",  # safety scalars (5,)
    "q_home",  # posture (nq,)
    "centers",  # RBF network ...
    "inv_w2",
    "inv_scale",
    "offset",
    "W",
    "ref",
    "assist_mass",  # (nh,) virtual mass of the passive rest point
    "f_sens",  # state ...
    "f_l",
    "theta",
    "tau",
    "last_target",
    "istate",
    "f_true",  # (nh,) limb force applied to the hand this step
    "fbuf",  # (D + 1, nh) delay line of the undelayed limb force
    "aw",  # (4,) anti-windup share of the estimator update; oscillation-guard gain;
    # the joints' speed as a fraction of their limits (max_j |q̇_j|/q̇_max,j, measured);
    # 1 if the safety layer clipped the last torque (saturated or rate-limited), else 0
    "osc",  # (rest_policy.N_STATE, nh) the robust rest policy's filters
    "S",  # scratch ...
    "r",
    "jl",  # (nq, nh + 2) the joints near a limit (rest_policy.joint_limit_rows)
    "xff",  # (nt,) the reference acceleration the model's inertia is fed forward for
    "K_on",  # (nt,) the K (28) applies this step (AssistParams.quiet_gain_ratio)
)


@structref.register
class LaneBuffersType(types.StructRef):
    def preprocess_fields(self, fields: Any) -> Any:
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class LaneBuffers(structref.StructRefProxy):
    """Python handle on a lane's arrays; the arrays are shared, not copied."""

    def __new__(cls, *arrays: np.ndarray) -> LaneBuffers:
        # numba's default constructor is compiled afresh in every process (~1.9 s at
        # each start of the demo's physics process); this one is cached on disk.
        return _new_lane_buffers(*arrays)


structref.define_proxy(LaneBuffers, LaneBuffersType, list(LANE_FIELDS))


@kernel
def _new_lane_buffers(*arrays: np.ndarray) -> LaneBuffers:
    return LaneBuffers(*arrays)


@dataclass(frozen=True)
class HoldParams:
    """Target impedance of the coordinates the robot holds on its own (the Panda's
    orientation): stiff, critically damped, no human torque. Ours."""

    M_d: float = 1.0  # [kg·m²] (only the ratios enter: no force acts here)
    C_d: float = 60.0  # [N·m·s/rad]
    G_d: float = 900.0  # [N·m/rad]  → Λ = Γ = 30 1/s
    # [m] the held coordinates enter the controller as length_scale·(angle): the paper's
    # x mixes positions and orientations, and its robust term (28) has one scalar gain
    # for all of z, so the coordinates are scaled to comparable units (rad·m ≈ m).
    length_scale: float = 0.1

    def __post_init__(self) -> None:
        if not (math.isfinite(self.length_scale) and self.length_scale > 0):
            raise ConfigError(
                f"must be finite and > 0 [m], got {self.length_scale!r}", key="hold.length_scale"
            )

    def impedance(self, n: int) -> ImpedanceParams:
        return ImpedanceParams((self.M_d,) * n, (self.C_d,) * n, (self.G_d,) * n)


@dataclass(frozen=True)
class LaneConfig:
    """Everything that defines one lane. Immutable and validated when built."""

    rest: RestPolicy
    limb: LimbParams
    impedance: ImpedanceParams  # on the human axes
    controller: AdaptiveParams | ModelBasedParams
    estimator: RbfParams = field(default_factory=RbfParams)
    sensor: SensorParams = field(default_factory=SensorParams)
    safety: SafetyParams = field(default_factory=SafetyParams)
    hold: HoldParams = field(default_factory=HoldParams)
    assist: AssistParams = field(default_factory=AssistParams)
    rest_params: RestParams = field(default_factory=RestParams)  # other policies' own

    def __post_init__(self) -> None:
        if self.rest not in REST_POLICIES:
            raise ConfigError(f"one of {sorted(REST_POLICIES)}, got {self.rest!r}", key="rest")
        if self.rest == "variable_admittance" and any(g != 0.0 for g in self.impedance.G_d):
            raise ConfigError(
                "variable admittance schedules the damping of a pure admittance: needs 0",
                key="impedance.G_d",
            )
        if self.impedance.n != self.limb.n:
            raise ConfigError(
                f"impedance has {self.impedance.n} axes but the limb {self.limb.n}", key="impedance"
            )


@kernel
def _put(row: np.ndarray, cols: np.ndarray, field: int, values: np.ndarray) -> None:
    """Write ``values`` into ``field`` (an F_* index) of a telemetry row."""
    a = cols[field]
    for j in range(cols[field + 1] - a):
        row[a + j] = values[j]


@kernel
def _put_nan(row: np.ndarray, cols: np.ndarray, field: int) -> None:
    for j in range(cols[field], cols[field + 1]):
        row[j] = np.nan


@kernel
def lane_kernel(
    B: Any,  # LaneBuffers: every per-lane array (see LANE_FIELDS)
    t: float,  # [s]
    k: int,  # telemetry row of this step
    x_Hd_in: np.ndarray,  # (nh,) commanded target (may be non-finite)
    noise: np.ndarray,  # (nh,) sensor noise sample
) -> int:
    """One lane step (all but the simulator step, which the caller does next)."""
    rows, cols, cfg, q, qd, x, e_hold = B.rows, B.cols, B.cfg, B.q, B.qd, B.x, B.e_hold
    J, Jdot, xdd_prev, M, nle, warn = B.J, B.Jdot, B.xdd, B.M, B.nle, B.warn
    limb_gains, bias, workspace, imp, K, P = B.limb_gains, B.bias, B.workspace, B.imp, B.K, B.P
    lims, saf, q_home = B.lims, B.saf, B.q_home
    centers, inv_w2, inv_scale, offset = B.centers, B.inv_w2, B.inv_scale, B.offset
    W, ref, f_sens, f_l, theta, tau = B.W, B.ref, B.f_sens, B.f_l, B.theta, B.tau
    aw, fbuf, assist_mass, osc = B.aw, B.fbuf, B.assist_mass, B.osc
    no_box = np.empty((2, 0))
    last_target, istate, f_true, scratch_S, scratch_r = (
        B.last_target,
        B.istate,
        B.f_true,
        B.S,
        B.r,
    )
    k_prev = istate[I_KPREV]
    istate[I_KPREV] = k
    nh = x.shape[0]
    nt = J.shape[0]
    dt = cfg[C_DT]
    m_hand = cfg[C_MH]
    rest = int(cfg[C_REST])
    flags = 0
    # -- simulator health: a warning raised by the previous step ------------------------
    total = 0
    for i in range(warn.shape[0]):
        total += warn[i]
    if total != istate[I_WARN]:
        istate[I_WARN] = total
        flags |= FLAG_SIM_WARNING
    if k_prev >= 0:
        # the previous step's acceleration is known now: its row gets ẍ and the exact
        # interaction force at the sensor, f = f_limb - M_H ẍ (the hand is rigid)
        prow = rows[k_prev]
        for i in range(nh):
            prow[cols[F_XDD] + i] = xdd_prev[i]
            prow[cols[F_F] + i] = prow[cols[F_F_LIMB] + i] - m_hand * xdd_prev[i]
    # -- plant state: held coordinates scaled to length units (HoldParams.length_scale) ----
    L = cfg[C_HOLD_L]
    J = J.copy()  # the plant's buffers stay as the plant wrote them
    Jdot = Jdot.copy()
    for i in range(nh, nt):
        for j in range(J.shape[1]):
            J[i, j] *= L
            Jdot[i, j] *= L
    xd_task = matvec(J, qd)  # (nt,)
    ok_state = True
    for i in range(q.shape[0]):
        if not (math.isfinite(q[i]) and math.isfinite(qd[i])):
            ok_state = False
    for i in range(nh):
        if not math.isfinite(x[i]):
            ok_state = False
    if not ok_state:
        for i in range(nh):
            f_true[i] = 0.0
        for i in range(tau.shape[0]):
            tau[i] = 0.0
        rows[k, :] = np.nan
        rows[k, cols[F_T]] = t
        rows[k, cols[F_FLAGS]] = flags | FLAG_BAD_STATE
        rows[k, cols[F_SIM_WARNINGS]] = total
        return flags | FLAG_BAD_STATE
    # -- human's target: sanitised --------------------------------------------------------
    target = np.empty(nh)
    good = True
    for i in range(nh):
        if not math.isfinite(x_Hd_in[i]):
            good = False
    for i in range(nh):
        target[i] = x_Hd_in[i] if good else last_target[i]
    if not good:
        flags |= FLAG_BAD_TARGET
    if cfg[C_HAS_WS] > 0.0:
        for i in range(nh):
            if target[i] < workspace[0, i]:
                target[i] = workspace[0, i]
                flags |= FLAG_WORKSPACE
            elif target[i] > workspace[1, i]:
                target[i] = workspace[1, i]
                flags |= FLAG_WORKSPACE
    last_target[:] = target
    # -- human limb (8)/(9): effort-dependent stiffness, response delay, force cap ------------
    gains = limb_gains.copy()
    kappa = cfg[C_KAPPA]
    if kappa > 0.0:  # co-contraction: G_H = G_0 s(t) + κ|f_limb|, C_H in proportion,
        # at most EFFORT_MAX_GAIN × G_0 s(t) (LimbParams)
        for i in range(nh):
            g0 = limb_gains[2, i]
            if g0 > 0.0:
                scale = 1.0 + min(kappa * abs(f_true[i]) / g0, EFFORT_MAX_GAIN - 1.0)
                gains[1, i] *= scale
                gains[2, i] *= scale
    for i in range(nh):
        gains[0, i] = 0.0  # the hand's mass is simulated by the plant (LimbParams)
    f0 = np.empty(nh)
    limb_force(gains, target, x, xd_task[:nh], xdd_prev, math.inf, f0)
    n_delay = int(cfg[C_DELAY_N])
    if n_delay > 0:
        slot = istate[I_FBUF]
        size = fbuf.shape[0]  # n_delay + 1
        fbuf[slot, :] = f0
        old = (slot + 1) % size  # written n_delay steps ago (zeros before that)
        rho = cfg[C_RHO]
        for i in range(nh):
            f0[i] = (1.0 - rho) * f0[i] + rho * fbuf[old, i]
        istate[I_FBUF] = old
    norm2 = 0.0
    for i in range(nh):
        norm2 += f0[i] * f0[i]
    cap = cfg[C_CAP]
    scale = 1.0
    if math.sqrt(norm2) > cap:
        scale = cap / math.sqrt(norm2)
        flags |= FLAG_FORCE_CAP
    for i in range(nh):
        f_true[i] = f0[i] * scale
    # -- force sensor: interaction force f_limb - M_H ẍ (ẍ of the last step), bias, drift,
    #    noise, low-pass -------------------------------------------------------------------
    f_seen = np.zeros(nt)  # force on task coordinates as the controller sees it
    f_int = np.empty(nh)
    b_now = np.empty(nh)  # bias at time t
    drift = cfg[C_DRIFT] * t
    norm2 = 0.0
    sane = True
    for i in range(nh):
        f_int[i] = f_true[i] - m_hand * xdd_prev[i]
        v = f_int[i] + bias[i] + drift + noise[i]
        b_now[i] = bias[i] + drift
        if not math.isfinite(v):
            sane = False
        norm2 += v * v
    if not sane or math.sqrt(norm2) > cfg[C_MAXF]:
        flags |= FLAG_BAD_FORCE
    else:
        sensor_step(f_int, b_now, noise, cfg[C_KLP], f_sens)
        for i in range(nh):
            f_seen[i] = f_sens[i]
    f_reported = f_seen[:nh].copy()  # telemetry: what the sensor reported
    # -- rest policy: x_d fixed, or from the estimator (12)-(18) (rest_policy.py) ---------
    jl = B.jl[:0]  # the joints near a limit (joint_limit_rows): none yet
    if rest != R_FIXED:
        # anti-windup: while the reference speed is bounded the robot cannot follow x̂_Hd
        # at the rate the force asks for, so Ŵ integrates only the share it can follow
        # (aw[0] = v_max/‖ẋ_r‖ of the previous step; 1 when unbounded); a bad force
        # stops adaptation
        alpha = 0.0 if (flags & FLAG_BAD_FORCE) != 0 else cfg[C_ALPHA] * aw[0]
        if rest == R_ROBUST:  # its speed fade reads the joints' measured speed
            frac = 0.0
            for j in range(qd.shape[0]):
                frac = max(frac, abs(qd[j]) / lims[3, j])
            aw[2] = frac
            # its joint-limit band reads the measured q against the robot's own limits
            band = cfg[C_RP0 + RP_JL_BAND]
            if band > 0.0 and saf[0] > 0.0:
                tau_jl = cfg[C_RP0 + RP_JL_TIME]
                if joint_limit_rows(J, q, lims[1], lims[2], saf[0], band, tau_jl, B.jl):
                    jl = B.jl[:]
        flags |= rest_step(
            rest,
            cfg[C_RP0 : C_RP0 + N_RP],
            alpha,
            workspace if cfg[C_HAS_WS] > 0.0 else no_box,
            W,
            centers,
            inv_w2,
            inv_scale,
            offset,
            ref,
            assist_mass,
            osc,
            aw,
            f_seen[:nh],
            x,
            xd_task[:nh],
            scratch_S,
            scratch_r,
            imp[3:5, :nh],
            jl,
        )
    # -- impedance reference (19)-(27) on all task coordinates ----------------------------
    e = np.empty(nt)
    e_dot = np.empty(nt)
    xd_d = np.zeros(nt)
    xdd_d = np.zeros(nt)
    for i in range(nh):
        e[i] = x[i] - ref[0, i]
        e_dot[i] = xd_task[i] - ref[1, i]
        xd_d[i] = ref[1, i]
        # the complementary rest trajectory's ẍ_d is not fed forward (docs/design.md, E5)
        xdd_d[i] = ref[2, i] if cfg[C_DERIV] != 0.0 else 0.0
    for i in range(nh, nt):
        e[i] = L * e_hold[i - nh]
        e_dot[i] = xd_task[i]
    z = np.empty(nt)
    xr_dot = np.empty(nt)
    xr_ddot = np.empty(nt)
    gains = imp
    if rest != R_FIXED:  # a policy may schedule the target damping (S_DAMP, rest_policy)
        scaled = False
        for i in range(nh):
            if osc[S_DAMP, i] != 0.0:
                scaled = True
        if scaled:
            gains = imp.copy()
            for i in range(nh):
                gains[4, i] *= 1.0 + osc[S_DAMP, i]
                # Γ = K_d - Λ, eq. (20) with Λ unchanged (exact for G_d = 0: Λ = 0)
                gains[1, i] = gains[4, i] * gains[2, i] - gains[0, i]
    impedance_reference(gains, dt, e, e_dot, xd_d, xdd_d, f_seen, f_l, z, xr_dot, xr_ddot)
    # -- safety: the reference speed of the handle is bounded (SafetyParams.max_speed) ---
    vmax = cfg[C_VMAX]
    scale = 1.0
    if vmax > 0.0:
        v2 = 0.0
        for i in range(nh):
            v2 += xr_dot[i] * xr_dot[i]
        aw[0] = 1.0
        if v2 > vmax * vmax:
            scale = vmax / math.sqrt(v2)
            aw[0] = scale
            for i in range(nh):
                xr_dot[i] *= scale
                z[i] = xd_task[i] - xr_dot[i]  # (27) with the bounded reference
            flags |= FLAG_SPEED_LIMIT
    valarm = cfg[C_VALARM]  # the measured speed, monitored (SafetyParams.speed_alarm)
    if valarm > 0.0:
        v2 = 0.0
        for i in range(nh):
            v2 += xd_task[i] * xd_task[i]
        if v2 > valarm * valarm:
            flags |= FLAG_OVERSPEED
    f_ctrl = f_seen  # the force the inner loop compensates (the -f term of (28))
    if rest == R_ROBUST:  # the robust policy's inner loop sees the low-passed force and
        # ẍ_r, and its admittance the lightly filtered one (AssistParams.force_cutoff_hz).
        # While the reference speed is bounded the robot stops yielding and must hold the
        # bounded reference against the human: the inner loop then compensates the force
        # (7) sees, unlagged, and the low-pass restarts from it when the bound releases
        # (with the 2 Hz lag a 50 N pull carried the Panda 16 % past the bound).
        kf = cfg[C_RP0 + RP_FLP]
        for i in range(nh):  # f_seen is not read after (7): overwritten in place
            if scale < 1.0:
                osc[S_FLP, i] = f_seen[i]
            f_ctrl[i] = osc[S_FLP, i]
            osc[S_XRDD, i] += kf * (xr_ddot[i] - osc[S_XRDD, i])
            xr_ddot[i] = osc[S_XRDD, i]
    if scale < 1.0:
        for i in range(nh):
            xr_ddot[i] *= scale
    # -- inner loop ---------------------------------------------------------------------------
    u = np.zeros(nt)
    phi = np.zeros(4)
    if cfg[C_CTRL] == 0.0:
        limited = aw[3] != 0.0  # the safety layer clipped the last step's torque
        K_on = B.K_on
        share = quiet_gain(cfg[C_RP0 : C_RP0 + N_RP], osc) if rest == R_ROBUST else 1.0
        for i in range(nt):  # the robust policy's gain on the human axes from its tare
            K_on[i] = K[i] * share if i < nh else K[i]
        tau_cmd = adaptive_torque(
            P,
            K_on,
            t,
            dt,
            J,
            Jdot,
            q,
            qd,
            q_home,
            z,
            xr_dot,
            xr_ddot,
            f_ctrl,
            theta,
            u,
            phi,
            limited,
        )
        kff = cfg[C_FF]
        if kff > 0.0:  # the robot's own model's inertia for ẍ_r (AdaptiveParams)
            xff = B.xff
            for i in range(nt):
                if i >= nh:  # the held axes: their ẍ_r carries no force
                    xff[i] = xr_ddot[i]
                elif scale < 1.0:  # the reference speed is bounded and the robot holds
                    # it: no lagged acceleration pushes past the bound, and the filter
                    # restarts from rest when the bound releases
                    xff[i] = 0.0
                else:
                    xff[i] += kff * (xr_ddot[i] - xff[i])
            Jp = damped_pinv(J, P[P_DAMPING])
            tau_cmd += task_inertia_torque(M, J, Jp, Jdot, qd, xff)
            tau_cmd += nle
    else:
        tau_cmd = model_based_torque(
            cfg[C_KZ],
            cfg[C_LAM],
            cfg[C_KQ],
            cfg[C_DQ],
            M,
            nle,
            J,
            Jdot,
            q,
            qd,
            q_home,
            z,
            xr_ddot,
            f_ctrl,
            u,
        )
    # -- safety layer ---------------------------------------------------------------------------
    acted = safety_step(tau_cmd, q, qd, lims[0], lims[1], lims[2], lims[3], cfg[C_RATE], saf, tau)
    aw[3] = 1.0 if (acted & (FLAG_SATURATED | FLAG_RATE_LIMITED)) != 0 else 0.0
    flags |= acted
    # -- telemetry row, written field by field from the layout (telemetry_layout.FIELDS) --------
    row = rows[k]
    row[cols[F_T]] = t
    _put(row, cols, F_X_HD, target)
    _put(row, cols, F_X, x)
    _put(row, cols, F_XD, xd_task)
    _put_nan(row, cols, F_XDD)  # filled by the next step
    if rest == R_ROBUST:  # the robust policy's estimate of the intention is its rest point
        _put(row, cols, F_X_HAT, ref[0])
    elif rest != R_FIXED:
        _put(row, cols, F_X_HAT, ref[3])
    else:
        _put_nan(row, cols, F_X_HAT)
    _put(row, cols, F_X_D, ref[0])
    _put(row, cols, F_XD_D, ref[1])
    _put(row, cols, F_XDD_D, ref[2])
    _put(row, cols, F_F, f_int)  # made exact by the next step (f_limb - M_H ẍ)
    _put(row, cols, F_F_MEAS, f_reported)
    _put(row, cols, F_F_LIMB, f_true)
    _put(row, cols, F_U, u)
    _put(row, cols, F_TAU, tau)
    _put(row, cols, F_Q, q)
    _put(row, cols, F_QD, qd)
    _put(row, cols, F_THETA, theta)
    _put(row, cols, F_Z, z)
    _put(row, cols, F_E_HOLD, e_hold)  # [rad], unscaled
    a = cols[F_W_NORM]
    for i in range(nh):
        s2 = 0.0
        for j in range(W.shape[1]):
            s2 += W[i, j] * W[i, j]
        row[a + i] = math.sqrt(s2)
    row[cols[F_FLAGS]] = flags
    row[cols[F_SIM_WARNINGS]] = total
    return flags


class Lane:
    """One lane on one plant. ``step(t, x_Hd, row)`` advances the simulation by dt and
    writes the telemetry row ``row`` of :attr:`rows`."""

    def __init__(
        self,
        name: str,
        config: LaneConfig,
        plant: Plant,
        rows: np.ndarray | None = None,
        capacity: int = 1,
        alloc: Callable[[str, tuple[int, ...]], np.ndarray] | None = None,
    ) -> None:
        info = plant.info
        if config.limb.n != info.n_human:
            raise ConfigError(
                f"the limb has {config.limb.n} axes but the {info.name} plant needs {info.n_human}",
                key="limb",
            )
        self.name = name
        self.config = config
        self.plant = plant
        self.layout = Layout(info.n_human, info.n_task, info.nq)
        # ``alloc(what, shape)`` may place the telemetry rows and the impedance gains,
        # the two buffers other processes read, in shared memory (app.session_process);
        # it must return a C-contiguous float64 ndarray of that shape.
        new = alloc or (lambda _what, shape: np.empty(shape))
        if rows is None:
            rows = new("rows", (capacity, self.layout.width))
            rows[:] = np.nan
        self.rows = rows
        nh, nt, nq = info.n_human, info.n_task, info.nq
        self.dt = info.dt
        hold = config.hold.impedance(nt - nh) if nt > nh else None
        full = ImpedanceParams.concat(config.impedance, hold) if hold else config.impedance
        gains = full.gains()
        self.imp = new("imp", gains.shape)
        self.imp[:] = gains
        ctrl = config.controller
        if isinstance(ctrl, AdaptiveParams):
            if len(ctrl.K) not in (1, nt):
                raise ConfigError(f"needs 1 or {nt} values", key="controller.K")
            self.K = np.broadcast_to(np.asarray(ctrl.K, float), (nt,)).copy()
            self.P = ctrl.pack()
            self.theta0 = np.asarray(ctrl.theta0, float)
        else:
            self.K = np.zeros(nt)
            self.P = np.zeros(N_PACK)
            self.theta0 = np.zeros(4)
        self.model_based = isinstance(ctrl, ModelBasedParams)
        ff = ctrl.feedforward_cutoff_hz if isinstance(ctrl, AdaptiveParams) else None
        # whether the inner loop reads the robot's own model (M, C q̇) at every step
        self.needs_model = self.model_based or ff is not None
        est_params = config.estimator
        if config.rest == "intent_robust":  # the passive rest point (AssistParams)
            est_params = replace(est_params, derivative="passive")
        self.estimator = Estimator(est_params, nh, self.dt)
        self.estimator.assist_mass[:] = config.assist.mass_ratio * np.asarray(
            config.impedance.M_d, float
        )
        hand = config.limb.hand_mass
        plant_hand = float(getattr(plant, "hand_mass", 0.0))
        if abs(hand - plant_hand) > 1e-12 * max(1.0, hand):
            raise ConfigError(
                f"the limb's hand mass {hand:g} differs from the plant's {plant_hand:g}: build "
                "the plant with it (Scenario.make_plant)",
                key="limb.M_H",
            )
        cfg = np.zeros(N_CFG)
        cfg[C_DT] = self.dt
        cfg[C_CAP] = config.limb.force_cap
        cfg[C_KLP] = config.sensor.filter_coefficient(self.dt)
        cfg[C_REST] = REST_POLICIES[config.rest]
        cfg[C_CTRL] = 1.0 if self.model_based else 0.0
        cfg[C_ALPHA] = self.estimator.alpha_signed
        cfg[C_DERIV] = self.estimator.derivative
        cfg[C_RP0 : C_RP0 + N_RP] = pack_rest_params(
            est_params, config.assist, self.dt, config.rest_params
        )
        if isinstance(ctrl, ModelBasedParams):
            cfg[C_KZ], cfg[C_LAM] = ctrl.K_z, ctrl.damping
            cfg[C_KQ], cfg[C_DQ] = ctrl.posture.K_q, ctrl.posture.D_q
        saf = config.safety
        cfg[C_RATE] = saf.tau_rate_limit * self.dt if saf.tau_rate_limit is not None else np.inf
        cfg[C_MAXF] = saf.max_sensor_force
        cfg[C_HOLD_L] = config.hold.length_scale
        cfg[C_VMAX] = saf.max_speed if saf.max_speed is not None else -1.0
        cfg[C_VALARM] = saf.speed_alarm if saf.speed_alarm is not None else -1.0
        limb = config.limb
        n_delay = limb.delay_steps(self.dt)
        cfg[C_DELAY_N] = n_delay
        cfg[C_RHO] = limb.delayed_fraction
        cfg[C_KAPPA] = limb.effort_stiffness
        cfg[C_MH] = hand
        cfg[C_DRIFT] = config.sensor.drift_rate
        if ff is not None:
            cfg[C_FF] = SensorParams(cutoff_hz=ff).filter_coefficient(self.dt)
        self.fbuf = np.zeros((n_delay + 1, nh))
        self.workspace = np.zeros((2, nh))
        if saf.workspace_min is not None and saf.workspace_max is not None:
            if len(saf.workspace_min) != nh:
                raise ConfigError(f"needs {nh} values", key="safety.workspace_min")
            self.workspace[0] = saf.workspace_min
            self.workspace[1] = saf.workspace_max
            cfg[C_HAS_WS] = 1.0
        self.cfg = cfg
        self.lims = np.vstack(
            [
                np.asarray(info.tau_limit, float) if saf.saturate else np.full(nq, np.inf),
                info.q_min,
                info.q_max,
                info.qd_max,
            ]
        )
        self.saf = saf.scalars()
        self.q_home = np.asarray(info.q_home, float)
        sensor = config.sensor
        self.bias = np.zeros(nh) if sensor.bias is None else np.asarray(sensor.bias, float)
        if self.bias.shape != (nh,):
            raise ConfigError(f"needs {nh} values", key="sensor.bias")
        self._seed = sensor.seed
        self._rng = np.random.default_rng(sensor.seed)
        self._noise_std = sensor.noise_std
        # sensor noise, drawn in blocks of 4096 steps; starting at the block's end draws
        # the first block at the first step (a zero start block once left the first
        # 4.1 s of every run noise-free)
        self._noise = np.zeros((4096, nh))
        self._noise_i = self._noise.shape[0]
        self._limb = config.limb
        self._limb_sched = not (
            config.limb.stiffness_schedule.times == (0.0,)
            and config.limb.damping_schedule.times == (0.0,)
        )
        self._limb_const = not self._limb_sched
        self.limb_gains = config.limb.gains_at(0.0)
        self._gains0 = self.limb_gains.copy()
        self.recoveries = 0
        self._q0: np.ndarray | None = None
        # state
        self.f_sens = np.zeros(nh)
        self.f_l = np.zeros(nt)
        self.theta = self.theta0.copy()
        self.tau = np.zeros(nq)
        self.last_target = np.zeros(nh)
        self.istate = np.zeros(N_ISTATE, dtype=np.int64)  # I_WARN, I_KPREV, I_FBUF
        self.aw = np.ones(4)
        self.osc = np.zeros((N_STATE, nh))
        self.f_true = np.zeros(nh)
        self._S = np.zeros(est_params.p)
        self._r = np.zeros(3)
        self._jl = np.zeros((nq, nh + 2))
        self.xff = np.zeros(nt)
        self.K_on = np.zeros(nt)
        self._dummy_M = np.eye(nq)
        self._dummy_nle = np.zeros(nq)
        self.istate[I_KPREV] = -1
        est = self.estimator
        x, e_hold, J, Jdot = plant.kinematics()
        M, nle = plant.dynamics() if self.needs_model else (self._dummy_M, self._dummy_nle)
        again = plant.kinematics()
        if any(a is not b for a, b in zip(again, (x, e_hold, J, Jdot), strict=True)):
            raise PlantError(
                f"{info.name}: kinematics() must return the same preallocated buffers at every call"
            )
        self.cols = self.layout.offsets()
        arrays = {
            "rows": self.rows,
            "cols": self.cols,
            "cfg": self.cfg,
            "q": plant.q,
            "qd": plant.qd,
            "x": x,
            "e_hold": e_hold,
            "J": J,
            "Jdot": Jdot,
            "xdd": plant.handle_acceleration(),
            "M": M,
            "nle": nle,
            "warn": plant.warning_counts,
            "limb_gains": self.limb_gains,
            "bias": self.bias,
            "workspace": self.workspace,
            "imp": self.imp,
            "K": self.K,
            "P": self.P,
            "lims": self.lims,
            "saf": self.saf,
            "q_home": self.q_home,
            "centers": est.centers,
            "inv_w2": est.inv_width2,
            "inv_scale": est.inv_scale,
            "offset": est.offset,
            "W": est.W,
            "ref": est.ref,
            "assist_mass": est.assist_mass,
            "f_sens": self.f_sens,
            "f_l": self.f_l,
            "theta": self.theta,
            "tau": self.tau,
            "last_target": self.last_target,
            "istate": self.istate,
            "f_true": self.f_true,
            "fbuf": self.fbuf,
            "aw": self.aw,
            "osc": self.osc,
            "S": self._S,
            "r": self._r,
            "jl": self._jl,
            "xff": self.xff,
            "K_on": self.K_on,
        }
        if set(arrays) != set(LANE_FIELDS):
            raise PlantError(
                f"lane buffers out of step with LANE_FIELDS: {set(arrays) ^ set(LANE_FIELDS)}"
            )
        for name, arr in arrays.items():
            if not (isinstance(arr, np.ndarray) and arr.flags.c_contiguous):
                raise PlantError(f"{info.name}: buffer {name!r} must be a C-contiguous array")
        self.buffers = LaneBuffers(*(arrays[name] for name in LANE_FIELDS))

    # ------------------------------------------------------------------------------------
    def reset(self, q0: np.ndarray | None = None, x_Hd0: np.ndarray | None = None) -> None:
        """Plant at rest at ``q0``; estimator, filters and θ̂ back to their initial values;
        rest position x_d = the handle's start position."""
        self._q0 = None if q0 is None else np.array(q0, dtype=float)
        self.plant.reset(q0)
        x, *_ = self.plant.kinematics()
        x0 = np.array(x, dtype=float)
        self.estimator.reset(x0)
        if self.config.rest not in MOVING_REST:  # x_d = x(0)
            self.estimator.ref[:] = 0.0
            self.estimator.ref[0] = x0
            self.estimator.ref[3] = np.nan
        self.f_sens[:] = 0.0
        self.f_l[:] = 0.0
        self.theta[:] = self.theta0
        self.tau[:] = 0.0
        self.last_target[:] = x0 if x_Hd0 is None else x_Hd0
        self.istate[I_WARN] = int(self.plant.warning_counts.sum())
        self.istate[I_KPREV] = -1
        self.istate[I_FBUF] = 0
        self.fbuf[:] = 0.0
        self.f_true[:] = 0.0
        self.aw[:] = 1.0
        self.aw[2] = 0.0  # at rest
        self.aw[3] = 0.0  # no torque clipped yet
        self.osc[:] = 0.0
        self.xff[:] = 0.0
        self._rng = np.random.default_rng(self._seed)  # the same noise after every reset
        self._noise_i = self._noise.shape[0]
        self.x0 = x0

    def _next_noise(self) -> np.ndarray:
        if self._noise_std == 0.0:
            return self._noise[0]
        if self._noise_i >= self._noise.shape[0]:
            self._noise = self._rng.normal(0.0, self._noise_std, self._noise.shape)
            self._noise_i = 0
        row = self._noise[self._noise_i]
        self._noise_i += 1
        return row

    def set_limb_gains(self, C_H: float | np.ndarray, G_H: float | np.ndarray) -> None:
        """Change the limb's damping [N·s/m] and stiffness [N/m] (live demo, ramped by
        the caller). Validated: finite and >= 0."""
        c = np.broadcast_to(np.asarray(C_H, float), (self.layout.nh,))
        g = np.broadcast_to(np.asarray(G_H, float), (self.layout.nh,))
        if not (
            np.all(np.isfinite(c)) and np.all(np.isfinite(g)) and c.min() >= 0 and g.min() >= 0
        ):
            raise ConfigError("C_H and G_H must be finite and >= 0", key="limb")
        self._gains0[1] = c
        self._gains0[2] = g
        self._limb_const = False  # re-evaluated at the next step

    def set_adaptation(self, alpha: float, dead_zone: float) -> None:
        """Change the estimator's rate ``alpha: [position/(force·s)]`` and ``dead_zone:
        [N]`` (live demo)."""
        if not (math.isfinite(alpha) and alpha >= 0 and math.isfinite(dead_zone)):
            raise ConfigError("alpha and dead_zone must be finite, alpha >= 0", key="estimator")
        self.cfg[C_ALPHA] = self.estimator.params.sign * alpha
        self.cfg[C_RP0 + RP_DEAD] = max(dead_zone, 0.0)

    def set_impedance(self, imp: ImpedanceParams) -> None:
        """Change the target impedance (7) on the human axes (live demo); the robust
        policy's rest-point mass follows M_d (``assist.mass_ratio``)."""
        if imp.n != self.layout.nh:
            raise ConfigError(f"needs {self.layout.nh} axes", key="impedance")
        self.imp[:, : self.layout.nh] = imp.gains()
        self.estimator.assist_mass[:] = self.config.assist.mass_ratio * np.asarray(imp.M_d)

    def step(
        self,
        t: float,
        x_Hd: np.ndarray,
        k: int,
        noise: np.ndarray | None = None,
        presence: float = 1.0,
    ) -> int:
        """Advance by dt with the human's target ``x_Hd: (nh,)`` at time ``t: [s]``; the
        record goes to row ``k``. ``noise`` overrides the sensor noise sample (fault
        injection); ``presence`` in [0, 1] scales the human's limb (0: the human let go,
        e.g. stale input). Returns the step's flag bits.

        A MuJoCo warning or a non-finite state (the simulator may have reset itself
        silently) is detected by the kernel within one step; the lane then recovers
        explicitly: plant, estimator and controller state back to rest at the start
        posture (:attr:`recoveries` counts it; the record carries the flag)."""
        plant = self.plant
        plant.kinematics()  # fills the buffers the kernel reads
        plant.handle_acceleration()
        if self.needs_model:
            plant.dynamics()
        if not self._limb_const or presence != 1.0:
            base = self._limb.gains_at(t) if self._limb_sched else self._gains0
            self.limb_gains[:] = base * min(max(presence, 0.0), 1.0)
            self._limb_const = presence == 1.0 and not self._limb_sched
            if self._limb_const:
                self.limb_gains[:] = self._gains0
        flags: int = lane_kernel(
            self.buffers, t, k, x_Hd, self._next_noise() if noise is None else noise
        )
        if flags & RECOVER_FLAGS:
            self.recover()
            return flags
        plant.step(self.tau, self.f_true)
        return flags

    def recover(self) -> None:
        """Explicit reset after a simulator fault: plant at rest at the start posture,
        estimator, filters and θ̂ cleared; telemetry continues."""
        k_prev = int(self.istate[I_KPREV])
        target = self.last_target.copy()
        self.reset(self._q0)
        self.istate[I_KPREV] = k_prev
        self.last_target[:] = target
        self.recoveries += 1

    def finish(self) -> None:
        """Write the last step's handle acceleration (known only after it ran)."""
        k_prev = int(self.istate[I_KPREV])
        if k_prev >= 0:
            nh = self.layout.nh
            sl = self.layout.slices()
            xdd = self.plant.handle_acceleration()[:nh]
            self.rows[k_prev, sl["xdd"]] = xdd
            self.rows[k_prev, sl["f"]] = self.rows[k_prev, sl["f_limb"]] - self.cfg[C_MH] * xdd
