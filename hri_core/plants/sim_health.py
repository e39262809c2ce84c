"""MuJoCo warning and silent-reset bookkeeping shared by every plant.

MuJoCo never raises on a bad state: it resets the simulation (``mj_resetData``) on a
NaN/huge qpos, qvel or qacc, zeroes *all* its warning counters and then counts its own
warning, so ``d.warning.number`` can read 1 → 1 while a new warning happened. This class
keeps a count that only grows (until :meth:`clear`) and sees resets from ``d.time``.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

MAX_STATE = float(mujoco.mjMAXVAL)  # a larger |qpos| or |qvel| is a bad state for MuJoCo


class SimHealth:
    """Call :meth:`before_step` and :meth:`after_step` around every ``mj_step``."""

    def __init__(self, data: mujoco.MjData, dt: float) -> None:
        self._d = data
        self._mj_warn: NDArray[np.int32] = data.warning.number  # (mjNWARNING,) view
        self._dt = dt
        self._half_dt = 0.5 * dt
        w = mujoco.mjtWarning
        self._bad_state = [int(w.mjWARN_BADQPOS), int(w.mjWARN_BADQVEL), int(w.mjWARN_BADQACC)]
        # (mjNWARNING,) warnings since clear(), by mjtWarning type; only ever grows.
        self.warning_counts: NDArray[np.int32] = np.zeros(self._mj_warn.shape, np.int32)
        self.last_step_warnings = 0  # warnings raised by the last step
        self.sim_resets = 0  # MuJoCo auto-resets (bad state) since clear()
        self._before = b""
        self._t0 = 0.0

    def clear(self) -> None:
        self.warning_counts[:] = 0
        self.last_step_warnings = 0
        self.sim_resets = 0

    def before_step(self) -> None:
        self._before = self._mj_warn.tobytes()  # 28 bytes; cheaper than a sum (0.1 vs 1.2 µs)
        self._t0 = self._d.time

    def after_step(self, model: mujoco.MjModel | None = None) -> None:
        """Book this step's warnings and resets. With ``model``, a state MuJoCo left
        non-finite or huge without a warning or a reset is reset here as MuJoCo would
        (``mj_resetData``: qpos0) and counted as a bad-state warning and a reset. MuJoCo
        4.1 does so when a bad-state warning repeats, and sees a huge state only at the
        next step."""
        d = self._d
        time_ok = abs(d.time - self._t0 - self._dt) <= self._half_dt
        quiet = self._mj_warn.tobytes() == self._before  # no new MuJoCo warning
        if (
            model is not None
            and time_ok
            and quiet
            and not (np.abs(d.qpos).max() <= MAX_STATE and np.abs(d.qvel).max() <= MAX_STATE)
        ):  # NaN fails the comparison too
            mujoco.mj_resetData(model, d)
            self.warning_counts[self._bad_state[-1]] += 1
            self.sim_resets += 1
            self.last_step_warnings = 1
            return
        if time_ok and quiet:
            self.last_step_warnings = 0  # the hot path
            return
        warn = self._mj_warn
        if time_ok:  # counters grew normally
            new = np.maximum(warn - np.frombuffer(self._before, dtype=warn.dtype), 0)
        else:  # reset mid-step: what the counters hold now all happened in this step
            new = warn.copy()
            if not new.any():
                new[self._bad_state[-1]] = 1
        if not time_ok or new[self._bad_state].any():
            self.sim_resets += 1
        self.warning_counts += new.astype(np.int32)
        self.last_step_warnings = int(new.sum())
