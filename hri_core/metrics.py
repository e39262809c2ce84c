"""Per-lane metrics from telemetry (SI units). Names follow ``summary.json``."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from .safety import FLAG_RATE_LIMITED

if TYPE_CHECKING:  # a type only: RunResult.summary calls these (docs/design.md, "Layers")
    from .telemetry import LaneTelemetry


def _rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(a * a, axis=1)))) if a.size else 0.0


def time_to_target(
    t: np.ndarray, x: np.ndarray, start: float, target: np.ndarray, tol: float
) -> float | None:
    """First time after ``start: [s]`` at which ‖x - target‖ <= ``tol``, minus ``start``;
    None if never."""
    after = t >= start
    inside = np.linalg.norm(x - target, axis=1) <= tol
    idx = np.flatnonzero(after & inside)
    return float(t[idx[0]] - start) if idx.size else None


def total_variation_rate(tau: np.ndarray, t: np.ndarray) -> float:
    """Σ|Δτ| per second, summed over joints [N·m/s]: a chattering measure."""
    if tau.shape[0] < 2:
        return 0.0
    return float(np.sum(np.abs(np.diff(tau, axis=0))) / (t[-1] - t[0]))


HOLD_SETTLE_S = 0.5  # [s] a hold counts once the intention has been still this long
HOLD_STILL_SPEED = 1e-4  # [m/s or rad/s] the intention's speed below which it is still


def still_steps(x_Hd: np.ndarray, dt: float) -> np.ndarray:
    """(T - 1,) bools: the intention ``x_Hd: (T, n)`` moved slower than
    :data:`HOLD_STILL_SPEED` over each step of ``dt: [s]``."""
    return np.linalg.norm(np.diff(x_Hd, axis=0), axis=1) < HOLD_STILL_SPEED * dt


def hold_speed_rms(t: np.ndarray, x_Hd: np.ndarray, xd: np.ndarray) -> float | None:
    """RMS handle speed [m/s or rad/s] while the human's intention has been still for at
    least :data:`HOLD_SETTLE_S` (speed below :data:`HOLD_STILL_SPEED`): what the arm does
    while the human holds. A lane that rings or drifts at the human's hold shows here
    even when its torque is smooth enough to pass :func:`stability`. None when the
    intention never holds that long (a sinusoid, a tremor)."""
    if t.size < 2:
        return None
    dt = float(np.median(np.diff(t)))
    still = still_steps(x_Hd, dt)
    need = round(HOLD_SETTLE_S / dt)
    k = np.arange(still.size)
    # the length of the current still stretch at each step: steps since the last motion
    run = k - np.maximum.accumulate(np.where(still, -1, k))
    held = run >= need
    if not held.any():
        return None
    v = np.linalg.norm(xd[1:][held], axis=1)
    return float(np.sqrt(np.mean(v * v)))


TREMOR_BAND_HZ = (8.0, 12.0)  # physiological tremor (Elble & Deuschl, 2011)
MIN_TREMOR = 1e-4  # [m or rad] band RMS of x_Hd below which a run has no tremor (a 2 s
# minimum-jerk reach of 0.6 rad has ~2e-6 rad RMS in the band)


def band_rms(t: np.ndarray, y: np.ndarray, band: tuple[float, float]) -> float:
    """RMS over time of the part of ``y: (T, n)`` in ``band: [Hz]``, summed over axes
    (√Σ_axes mean y_band²), by Parseval on the FFT of the linearly detrended,
    Blackman-windowed signal (the window's power is divided out; its side lobes, -58 dB,
    keep the reaches out of the band)."""
    if y.shape[0] < 4:
        return 0.0
    dt = float(t[1] - t[0])
    n = y.shape[0]
    tt = np.arange(n)
    win = np.blackman(n)
    total = 0.0
    for col in y.T:
        c = col - np.polyval(np.polyfit(tt, col, 1), tt)
        spec = np.fft.rfft(c * win)
        freq = np.fft.rfftfreq(n, dt)
        sel = (freq >= band[0]) & (freq <= band[1])
        # one-sided Parseval: mean power = 2 Σ|Y_k|² / (N Σw²) (k not DC/Nyquist)
        total += 2.0 * float(np.sum(np.abs(spec[sel]) ** 2)) / (n * float(np.sum(win * win)))
    return float(np.sqrt(total))


def lowpass_peak(t: np.ndarray, y: np.ndarray, cutoff_hz: float) -> float:
    """Peak of ‖y‖ over time after a zero-phase low-pass of ``y: (T, n)`` at
    ``cutoff_hz: [Hz]`` (a 2nd-order Butterworth run forward and back): the part of a
    peak force that lies in the band below the cutoff (the voluntary band below ~5 Hz);
    the rest is what sensor noise and fast transients add above it. Each end is padded
    with the median of its first (last) two periods of the cutoff, so that a noisy first
    sample does not set the filter's start (the usual odd extension would)."""
    from scipy.signal import butter, sosfiltfilt

    if not np.isfinite(cutoff_hz):
        raise ValueError(f"cutoff_hz must be a finite frequency, got {cutoff_hz!r}")
    if y.size == 0:
        return 0.0
    if t.size < 2:  # one sample: nothing to filter
        return float(np.linalg.norm(y, axis=1).max())
    fs = 1.0 / float(t[1] - t[0])
    if not 0.0 < cutoff_hz < fs / 2:
        raise ValueError(f"cutoff_hz must be in (0, {fs / 2:g}) Hz, got {cutoff_hz!r}")
    pad = max(1, round(2.0 * fs / cutoff_hz))  # two periods of the cutoff
    y2 = y.reshape(y.shape[0], -1)
    head = np.median(y2[:pad], axis=0)
    tail = np.median(y2[-pad:], axis=0)
    padded = np.concatenate([np.tile(head, (pad, 1)), y2, np.tile(tail, (pad, 1))])
    sos = butter(2, cutoff_hz, fs=fs, output="sos")
    z = sosfiltfilt(sos, padded, axis=0, padtype=None)[pad : pad + y2.shape[0]]
    return float(np.linalg.norm(z, axis=1).max())


def tremor_transmission(
    t: np.ndarray, x: np.ndarray, x_Hd: np.ndarray, band: tuple[float, float] = TREMOR_BAND_HZ
) -> float | None:
    """**Steadiness** [-]: the handle's motion in the tremor band per unit of the human's
    tremor, T = RMS_band(x) / RMS_band(x_Hd) (:func:`band_rms`, band 8-12 Hz). For a
    linear admittance M_d ẍ + C_d ẋ = f driven by the limb (9), f = G_H (x_Hd - x) - C_H ẋ,
    and a tremor at one frequency ω, T = |G_H / (G_H - M_d ω² + j(C_d + C_H) ω)|: lower is
    steadier. None when x_Hd has no tremor (band RMS below :data:`MIN_TREMOR`)."""
    ref = band_rms(t, x_Hd, band)
    if ref < MIN_TREMOR:
        return None
    return band_rms(t, x, band) / ref


def target_precision(
    t: np.ndarray, x: np.ndarray, targets: list[tuple[float, tuple[float, ...]]]
) -> tuple[list[float], list[float]]:
    """**Precision** at each target hold [m or rad]: target i (shown at s_i) is held until
    the next one is shown (or the run ends).

    - overshoot_i = max(0, max_t (x(t) - g_i)·d_i) over the hold, with d_i the unit
      direction from x(s_i) to g_i: how far the handle ran past the target;
    - settling error_i = mean ‖x - g_i‖ over the last 10 % of the hold (at least 0.1 s):
      where it came to rest.

    The usual step-response measures (e.g. Ogata, *Modern Control Engineering*, 5th ed.,
    Sec. 5-3) on the handle's path."""
    over: list[float] = []
    settle: list[float] = []
    for i, (s, g) in enumerate(targets):
        end = targets[i + 1][0] if i + 1 < len(targets) else float(t[-1]) + 1e-12
        win = (t >= s) & (t < end)
        if not win.any():
            continue
        xi = x[win]
        goal = np.asarray(g, float)
        d = goal - xi[0]
        dist = float(np.linalg.norm(d))
        over.append(float(max(0.0, ((xi - goal) @ (d / dist)).max())) if dist > 0 else 0.0)
        tail = t[win] >= max(t[win][-1] - 0.1 * (t[win][-1] - s), t[win][-1] - 0.1)
        tail |= t[win] >= t[win][-1] - 0.1
        settle.append(float(np.linalg.norm(xi[tail] - goal, axis=1).mean()))
    return over, settle


def precision_error(overshoots: list[float], settling: list[float]) -> float | None:
    """One precision figure [m or rad]: max over the targets of overshoot_i + settling
    error_i (:func:`target_precision`); None without targets."""
    both = [o + s for o, s in zip(overshoots, settling, strict=True)]
    return max(both) if both else None


def jerk_metrics(t: np.ndarray, xd: np.ndarray, xdd: np.ndarray) -> tuple[float, float | None]:
    """**Smoothness** of the handle's motion: (RMS jerk [m/s³ or rad/s³], log dimensionless
    jerk [-]). Jerk j = d ẍ/dt by finite differences of the recorded ẍ. The log
    dimensionless jerk (Balasubramanian, Melendez-Calderon & Burdet, IEEE TBME 59(8), 2012;
    velocity form of Balasubramanian et al., J NeuroEng Rehabil 12:112, 2015) is
    LDLJ = -ln( (T³ / v_peak²) ∫ ‖j‖² dt ), T the run's duration and v_peak the peak speed:
    higher (less negative) is smoother; None when the handle never moved."""
    ok = np.isfinite(xdd).all(axis=1)
    if ok.sum() < 3:
        return 0.0, None
    tt, a = t[ok], xdd[ok]
    j = np.diff(a, axis=0) / np.diff(tt)[:, None]
    j2 = np.sum(j * j, axis=1)
    dur = float(tt[-1] - tt[0])
    rms = float(np.sqrt(j2.mean()))
    v_peak = float(np.linalg.norm(xd, axis=1).max()) if xd.size else 0.0
    integral = float(np.sum(j2 * np.diff(tt)))
    if v_peak <= 0.0 or integral <= 0.0:
        return rms, None
    return rms, float(-np.log(dur**3 / v_peak**2 * integral))


def _limit_metrics(tel: LaneTelemetry, tau: np.ndarray, dtau: np.ndarray) -> dict[str, Any]:
    """How close the lane came to the plant's limits (fractions of each limit, max over
    joints and time; <= 1 means within)."""
    info = tel.info
    q = tel["q"]
    qd = tel["qd"]
    q = q[np.isfinite(q).all(axis=1)]
    qd = qd[np.isfinite(qd).all(axis=1)]
    lo, hi = np.asarray(info.q_min), np.asarray(info.q_max)
    margin = np.minimum(q - lo, hi - q) if q.size else np.array([[np.inf]])
    return {
        "tau_fraction_of_limit": float((np.abs(tau) / np.asarray(info.tau_limit)).max())
        if tau.size
        else 0.0,
        "tau_step_fraction_of_rate_limit": float(dtau.max() / (1000.0 * tel.dt)),
        "qd_fraction_of_limit": float((np.abs(qd) / np.asarray(info.qd_max)).max())
        if qd.size
        else 0.0,
        "min_joint_limit_margin_rad": float(margin.min()),
    }


def lane_metrics(
    tel: LaneTelemetry, targets: list[tuple[float, tuple[float, ...]]], tol: float
) -> dict[str, Any]:
    t = tel.t
    ok = np.isfinite(tel["x"]).all(axis=1) & np.isfinite(tel["f"]).all(axis=1)
    f = tel["f"][ok]
    x = tel["x"][ok]
    xd = tel["xd"][ok]
    x_Hd = tel["x_Hd"][ok]
    tt = t[ok]
    fnorm = np.linalg.norm(f, axis=1)
    x_hat = tel["x_hat"][ok]
    est = None
    if np.isfinite(x_hat).all() and x_hat.size:
        est = _rms(x_hat - x_Hd)
    w = tel.w()[ok]
    w_ok = np.isfinite(w).all(axis=1)
    times = [time_to_target(tt, x, s, np.asarray(g), tol) for s, g in targets]
    tau = tel["tau"][ok]
    dtau = np.abs(np.diff(tau, axis=0)) if tau.shape[0] > 1 else np.zeros((1, tau.shape[1]))
    overshoots, settling = target_precision(tt, x, targets)
    rms_jerk, ldlj = jerk_metrics(tt, xd, tel["xdd"][ok])
    return {
        "peak_abs_force": float(fnorm.max()) if fnorm.size else 0.0,
        "rms_force": _rms(f),
        "human_work": float(np.sum(np.abs(np.sum(f * xd, axis=1))) * tel.dt),
        "estimation_rmse": est,
        "tracking_rmse": _rms(x - x_Hd),
        "time_to_target_s": times[0] if times else None,
        "time_to_targets_s": times,
        "impedance_error_rms": _rms(w[w_ok]),
        "max_abs_velocity": float(np.linalg.norm(xd, axis=1).max()) if xd.size else 0.0,
        "hold_speed_rms": hold_speed_rms(tt, x_Hd, xd),
        "max_abs_tau": float(np.abs(tau).max()) if tau.size else 0.0,
        "max_tau_step": float(dtau.max()),
        "tau_total_variation_per_s": total_variation_rate(tau, tt) if tt.size > 1 else 0.0,
        **_limit_metrics(tel, tau, dtau),
        # the other side of the trade-off (issue #15)
        "tremor_transmission": tremor_transmission(tt, x, x_Hd) if tt.size > 3 else None,
        "overshoot": max(overshoots) if overshoots else None,
        "settling_error": max(settling) if settling else None,
        "overshoots": overshoots,
        "settling_errors": settling,
        "precision_error": precision_error(overshoots, settling),
        "rms_jerk": rms_jerk,
        "log_dimensionless_jerk": ldlj,
        "theta_final": [float(v) for v in tel["theta"][-1]] if ok.any() else None,
        "flags": tel.flag_counts(),
        "sim_warnings": int(tel["sim_warnings"][-1]) if t.size else 0,
        "steps": int(t.size),
    }


# Flags that say the safety layer or the simulator had to step in (not the workspace
# clamp of the human's target, the limb's own force cap or the estimator's dead zone).
SAFETY_FLAG_NAMES = (
    "saturated",
    "rate_limited",
    "nonfinite_torque",
    "joint_limit",
    "velocity_limit",
    "speed_limit",
    "overspeed",
    "sim_warning",
    "bad_state",
)
CHATTER_TV_RATIO = 3.0  # [-] torque total variation per second vs the reference lane


def stability(m: dict[str, Any], ref: dict[str, Any] | None) -> dict[str, Any]:
    """Whether a lane ran stably, from its metrics ``m`` and those of a reference lane
    ``ref`` (the fixed-rest lane): **diverged** when the simulator or the safety layer had
    to step in (any of :data:`SAFETY_FLAG_NAMES`), **chatter** when its torque total
    variation per second exceeds :data:`CHATTER_TV_RATIO` × the reference's (issue #11's
    criterion). ``stable`` is neither."""
    flags = {k: v for k, v in m.get("flags", {}).items() if k in SAFETY_FLAG_NAMES}
    tv_ratio = None
    if ref is not None and ref.get("tau_total_variation_per_s"):
        tv_ratio = m["tau_total_variation_per_s"] / ref["tau_total_variation_per_s"]
    diverged = bool(flags) or m.get("sim_warnings", 0) > 0
    chatter = tv_ratio is not None and tv_ratio > CHATTER_TV_RATIO
    return {
        "stable": not (diverged or chatter),
        "diverged": diverged,
        "chatter": chatter,
        "tv_ratio_to_fixed": tv_ratio,
        "safety_flags": flags,
    }


RATE_LIMITED_SHARE_WARN = 0.25  # [-] share of a second's steps at the torque-rate limit
OSCILLATION_HOLD_S = 3.0  # [s] the intention still this long before a lane "oscillates"


class LiveWindow(NamedTuple):
    """The last second of one lane, as :func:`live_warnings` reads it."""

    name: str
    rest: str  # its rest policy (rest_policy.REST_POLICIES): "fixed" is the reference
    tau: np.ndarray  # (T, nq) [N·m]
    x: np.ndarray  # (T, nh) [m or rad]
    x_hat: np.ndarray  # (T, nh) [m or rad]
    f: np.ndarray  # (T, nh) [N or N·m]
    flags: np.ndarray  # (T,) safety.FLAG_* bits per step
    leash: float  # [m or rad]; 0: none


def live_warnings(
    lanes: dict[str, LiveWindow],
    x_Hd: np.ndarray,
    dt: float,
    windup_distance: float,
    overspeed: dict[str, float] | None = None,
    speed_unit: str = "m/s",
) -> list[str]:
    """Warnings for a live view from the last second of each lane (``lanes[slot]``) and
    the human's intention ``x_Hd: (H, nh)`` [m or rad] over the last
    :data:`OSCILLATION_HOLD_S` (the same for every lane):

    - **oscillates**: the intention has been still (:func:`still_steps`) for
      :data:`OSCILLATION_HOLD_S` and the torque total variation per second exceeds
      :data:`CHATTER_TV_RATIO` × that of the first lane shown with the fixed rest policy,
      and 1 N·m/s (the chatter criterion of :func:`stability`); without a fixed-rest lane
      on screen there is no reference and no such warning. While the hand moves, and
      while an arm settles after it stopped, a lane that follows the hand varies its
      torque more than one that stays put: a drag that a slow browser sent as 3 steps
      per second made the robust lane's torque vary 4-6x the fixed lane's, one swing per
      step, and for 1-2 s after a 0.35 m drag stopped it varied up to 123x the settled
      fixed lane's. Neither is an oscillation; a lane that oscillates keeps on;
    - **rate limit**: on more than :data:`RATE_LIMITED_SHARE_WARN` of the steps the safety
      layer held the torque to its rate limit: a controller that chatters or cycles
      against its actuator, whatever the other lanes do (the fixed lane too);
    - **winds up**: its estimate x̂_Hd runs ahead of the handle, in the direction the
      human pushes, by more than ``windup_distance: [m or rad]`` (or sits on its leash);
    - **overspeed**: ``overspeed[slot]`` is the peak handle speed [``speed_unit``] of a
      recent run of steps flagged ``overspeed`` (past ``safety.speed_alarm``): the
      human pulled harder than the joint torques can resist.
    """
    out: list[str] = []
    tv: dict[str, float] = {}
    for slot, w in lanes.items():
        span = max((w.tau.shape[0] - 1) * dt, dt)
        tv[slot] = float(np.abs(np.diff(w.tau, axis=0)).sum() / span) if w.tau.shape[0] > 1 else 0.0
    ref_slot = next((slot for slot, w in lanes.items() if w.rest == "fixed"), None)
    long_enough = x_Hd.shape[0] * dt >= OSCILLATION_HOLD_S - 0.5 * dt
    held = long_enough and bool(still_steps(x_Hd, dt).all())
    for slot, w in lanes.items():
        if ref_slot is not None and slot != ref_slot and held:
            ref = tv[ref_slot]
            if tv[slot] > max(CHATTER_TV_RATIO * ref, 1.0):
                times = tv[slot] / max(ref, 1e-9)
                fixed = lanes[ref_slot].name
                # a fixed lane at rest varies its torque by next to nothing: a ratio
                # of 10^8 says no more than "over 1000x"
                how = f"{times:.0f}x" if times < 1000.0 else "over 1000x"
                out.append(
                    f"{w.name} lane oscillates (torque varies {tv[slot]:.3g} N·m/s, "
                    f"{how} the {fixed} lane's)"
                )
        if w.flags.shape[0] > 0:
            share = float(np.mean((w.flags.astype(np.int64) & FLAG_RATE_LIMITED) != 0))
            if share > RATE_LIMITED_SHARE_WARN:
                out.append(
                    f"{w.name} lane's torque was at its rate limit on {share:.0%} of the last "
                    "second's steps: it chatters or cycles against its actuator"
                )
        ok = np.isfinite(w.x_hat).all(axis=1) & np.isfinite(w.f).all(axis=1)
        if ok.any():
            ahead = w.x_hat[ok][-1] - w.x[ok][-1]
            gap = float(np.linalg.norm(ahead))
            limit = min(windup_distance, 0.999 * w.leash) if w.leash > 0 else windup_distance
            if gap >= limit and float(ahead @ w.f[ok][-1]) > 0.0:
                out.append(f"{w.name} lane's estimate winds up ({gap:.2g} ahead of the handle)")
        if overspeed and slot in overspeed:
            out.append(
                f"{w.name} arm moved at {overspeed[slot]:.2g} {speed_unit}, past the speed "
                "alarm: the human pulls harder than its joint torques can resist"
            )
    return out
