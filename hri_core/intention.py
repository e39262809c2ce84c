"""Intention sources: the trajectory x_Hd(t) planned in the human's CNS (paper eq. 8).

Each source is an immutable description that samples itself at an array of times,
``sample(t: (T,)) -> (T, n)``, so a scripted run evaluates the whole profile once
instead of once per 1 ms step. The live demo feeds x_Hd from the browser instead.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from .errors import ConfigError


class IntentionSource(Protocol):
    @property
    def n(self) -> int:
        """Number of axes."""
        ...

    def sample(self, t: np.ndarray) -> np.ndarray:
        """``(T, n)`` intended positions at times ``t: (T,) [s]``."""
        ...


def min_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk normalised profile s(τ) = 10τ³ - 15τ⁴ + 6τ⁵ on τ ∈ [0, 1]
    (Flash & Hogan 1985); clipped outside, so s(0) = 0, s(1) = 1 and the first two
    derivatives vanish at both ends."""
    c = np.clip(tau, 0.0, 1.0)
    return c**3 * (10.0 + c * (-15.0 + 6.0 * c))


def _vec(name: str, v: tuple[float, ...] | list[float], n: int | None = None) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.size == 0 or not np.all(np.isfinite(a)):
        raise ConfigError(f"must be a non-empty list of finite numbers, got {v!r}", key=name)
    if n is not None and a.size != n:
        raise ConfigError(f"needs {n} values (one per axis), got {a.size}", key=name)
    return a


@dataclass(frozen=True)
class Reach:
    """One minimum-jerk reach to ``target`` starting at ``start: [s]``, lasting
    ``duration: [s]``."""

    target: tuple[float, ...]
    start: float
    duration: float


@dataclass(frozen=True)
class MinJerkSequence:
    """Point-to-point reaches (the paper's first case is one reach; its second case,
    forward and back, is two). Reaches superpose (Flash & Henis, J. Cogn. Neurosci. 1991:
    a second target shown mid-reach adds a second minimum-jerk movement to the first), so
    x_Hd(t) = initial + Σ_k (target_k - target_{k-1}) s((t - start_k)/duration_k), with
    target_{-1} = initial. Non-overlapping reaches are plain sequences with holds between;
    an overlapping one is a change of mind, smooth in position and velocity."""

    initial: tuple[float, ...]
    reaches: tuple[Reach, ...]

    def __post_init__(self) -> None:
        n = _vec("intention.initial", self.initial).size
        prev_start = -math.inf
        for k, r in enumerate(self.reaches):
            _vec(f"intention.reaches[{k}].target", r.target, n)
            if not (math.isfinite(r.start) and math.isfinite(r.duration)) or r.duration <= 0:
                raise ConfigError(
                    "start must be finite and duration > 0 [s]", key=f"intention.reaches[{k}]"
                )
            if r.start < prev_start:
                raise ConfigError(
                    "reaches must be listed in order of their start times",
                    key=f"intention.reaches[{k}].start",
                )
            prev_start = r.start

    @property
    def n(self) -> int:
        return len(self.initial)

    def sample(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        out = np.empty((t.size, self.n))
        out[:] = np.asarray(self.initial, float)
        prev = np.asarray(self.initial, float)
        for r in self.reaches:
            goal = np.asarray(r.target, float)
            out += (goal - prev) * min_jerk((t - r.start) / r.duration)[:, None]
            prev = goal
        return out


@dataclass(frozen=True)
class Sinusoid:
    """x_Hd(t) = center + amplitude · sin(2π f t + phase), per axis; ``ramp: [s]``
    fades the amplitude in with a minimum-jerk envelope so the motion starts at rest."""

    center: tuple[float, ...]
    amplitude: tuple[float, ...]
    frequency_hz: float
    phase: float = 0.0
    ramp: float = 1.0

    def __post_init__(self) -> None:
        n = _vec("intention.center", self.center).size
        _vec("intention.amplitude", self.amplitude, n)
        if not math.isfinite(self.frequency_hz) or self.frequency_hz <= 0:
            raise ConfigError("must be finite and > 0 [Hz]", key="intention.frequency_hz")
        if not math.isfinite(self.ramp) or self.ramp < 0:
            raise ConfigError("must be finite and >= 0 [s]", key="intention.ramp")

    @property
    def n(self) -> int:
        return len(self.center)

    def sample(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        env = min_jerk(t / self.ramp) if self.ramp > 0 else np.ones_like(t)
        wave = np.sin(2 * math.pi * self.frequency_hz * t + self.phase) - math.sin(self.phase)
        return np.asarray(self.center, float) + (env * wave)[:, None] * np.asarray(
            self.amplitude, float
        )


@dataclass(frozen=True)
class FigureEight:
    """A figure-eight (Lissajous 1:2) in the plane spanned by world axes ``axes``,
    centred at ``center: [m]``, ``size: [m]`` wide, one loop every ``period: [s]``,
    faded in over ``ramp: [s]``."""

    center: tuple[float, ...]
    size: float
    period: float
    axes: tuple[int, int] = (1, 2)
    ramp: float = 1.0

    def __post_init__(self) -> None:
        n = _vec("intention.center", self.center).size
        if not (math.isfinite(self.size) and self.size > 0):
            raise ConfigError("must be finite and > 0 [m]", key="intention.size")
        if not (math.isfinite(self.period) and self.period > 0):
            raise ConfigError("must be finite and > 0 [s]", key="intention.period")
        if len(set(self.axes)) != 2 or any(a < 0 or a >= n for a in self.axes):
            raise ConfigError(f"two distinct axes in 0..{n - 1}", key="intention.axes")

    @property
    def n(self) -> int:
        return len(self.center)

    def sample(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        env = min_jerk(t / self.ramp) if self.ramp > 0 else np.ones_like(t)
        w = 2 * math.pi / self.period
        out = np.tile(np.asarray(self.center, float), (t.size, 1))
        out[:, self.axes[0]] += env * 0.5 * self.size * np.sin(w * t)
        out[:, self.axes[1]] += env * 0.25 * self.size * np.sin(2 * w * t)
        return out


@dataclass(frozen=True)
class Recorded:
    """A recorded path: times ``t: (T,) [s]`` strictly increasing and positions
    ``x: (T, n)``; linear interpolation, holding the end values outside."""

    t: tuple[float, ...]
    x: tuple[tuple[float, ...], ...]

    def __post_init__(self) -> None:
        t = np.asarray(self.t, float)
        x = np.asarray(self.x, float)
        if t.ndim != 1 or t.size < 2 or x.ndim != 2 or x.shape[0] != t.size:
            raise ConfigError(
                "needs >= 2 samples with one row of positions per time", key="intention.recording"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(x))):
            raise ConfigError("contains a non-finite value", key="intention.recording")
        if np.any(np.diff(t) <= 0):
            raise ConfigError("times must be strictly increasing", key="intention.recording")

    @property
    def n(self) -> int:
        return len(self.x[0])

    @property
    def duration(self) -> float:
        return self.t[-1] - self.t[0]

    def sample(self, t: np.ndarray) -> np.ndarray:
        tt = np.asarray(self.t, float)
        xx = np.asarray(self.x, float)
        t = np.asarray(t, dtype=float) + tt[0]
        return np.column_stack([np.interp(t, tt, xx[:, i]) for i in range(xx.shape[1])])

    @staticmethod
    def from_csv(path: str | Path, columns: tuple[str, ...] | None = None) -> Recorded:
        """Read a recording: a header row, a column ``t`` [s] and one column per axis
        (by default every column named ``x_Hd*``, else every other column)."""
        p = Path(path)
        try:
            with p.open(newline="") as fh:
                rows = list(csv.DictReader(fh))
        except OSError as exc:
            raise ConfigError(f"cannot read {p}: {exc.strerror}", key="recording") from exc
        except (UnicodeDecodeError, csv.Error) as exc:
            raise ConfigError(f"{p} is not a text CSV file ({exc})", key="recording") from exc
        if not rows or "t" not in rows[0]:
            raise ConfigError(
                f"{p} needs a header with a 't' column and data rows", key="recording"
            )
        header = list(rows[0].keys())
        if columns is None:
            cols = tuple(c for c in header if c.startswith("x_Hd")) or tuple(
                c for c in header if c != "t"
            )
        else:
            cols = columns
        missing = [c for c in cols if c not in header]
        if missing or not cols:
            raise ConfigError(f"{p} lacks columns {missing or 'for positions'}", key="recording")
        try:
            t = tuple(float(r["t"]) for r in rows)
            x = tuple(tuple(float(r[c]) for c in cols) for r in rows)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"{p} has a non-numeric value ({exc})", key="recording") from exc
        return Recorded(t=t, x=x)


def hesitant_reaches(
    initial: tuple[float, ...],
    target: tuple[float, ...],
    start: float,
    duration: float,
    stops: int,
    pause: float,
) -> MinJerkSequence:
    """A hesitant, stop-and-go reach: the way from ``initial`` to ``target`` in
    ``stops + 1`` equal minimum-jerk legs of ``duration / (stops + 1)`` [s] each, with a
    ``pause: [s]`` at rest between legs (start at ``start: [s]``)."""
    if not (isinstance(stops, int) and 0 <= stops <= 20):
        raise ConfigError(f"must be an integer in [0, 20], got {stops!r}", key="intention.stops")
    if not (math.isfinite(pause) and pause >= 0):
        raise ConfigError(f"must be >= 0 [s], got {pause!r}", key="intention.pause")
    a = _vec("intention.initial", initial)
    b = _vec("intention.target", target, a.size)
    legs = stops + 1
    leg = duration / legs
    reaches = tuple(
        Reach(tuple(float(v) for v in a + (b - a) * (j + 1) / legs), start + j * (leg + pause), leg)
        for j in range(legs)
    )
    return MinJerkSequence(initial=tuple(float(v) for v in a), reaches=reaches)


@dataclass(frozen=True)
class Tremor:
    """Physiological tremor added to any intention: x_Hd(t) + amplitude · sin(2π f t + φ)
    per axis, ``frequency_hz`` 8-12 Hz for physiological tremor (e.g. Elble, "Tremor",
    in Handbook of Clinical Neurology, 2011), ``amplitude`` small [m or rad]."""

    base: IntentionSource
    amplitude: tuple[float, ...]
    frequency_hz: float
    phase: float = 0.0

    def __post_init__(self) -> None:
        _vec("intention.tremor.amplitude", self.amplitude, self.base.n)
        if not (math.isfinite(self.frequency_hz) and 0 < self.frequency_hz <= 50):
            raise ConfigError(
                f"must be in (0, 50] Hz, got {self.frequency_hz!r}",
                key="intention.tremor.frequency_hz",
            )

    @property
    def n(self) -> int:
        return self.base.n

    def sample(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        wave = np.sin(2 * math.pi * self.frequency_hz * t + self.phase)
        return self.base.sample(t) + wave[:, None] * np.asarray(self.amplitude, float)


@dataclass(frozen=True)
class Resist:
    """A human who resists for a while: from ``start: [s]`` for ``duration: [s]`` the
    intention holds where it was at ``start`` (whatever the robot does); afterwards the
    plan resumes where it stopped, ``duration`` late: x_Hd(t) = base(t - duration). The
    scenario also stiffens the limb over the window (``intention.resist.stiffness_factor``)."""

    base: IntentionSource
    start: float
    duration: float
    blend: float = 0.3  # [s] (kept for files that give it; the resumed plan is continuous)

    def __post_init__(self) -> None:
        for key, v in (("start", self.start), ("duration", self.duration)):
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError(f"must be >= 0 [s], got {v!r}", key=f"intention.resist.{key}")
        if not (math.isfinite(self.blend) and self.blend > 0):
            raise ConfigError(f"must be > 0 [s], got {self.blend!r}", key="intention.resist.blend")

    @property
    def n(self) -> int:
        return self.base.n

    def sample(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        shifted = np.where(t < self.start, t, np.maximum(self.start, t - self.duration))
        return self.base.sample(shifted)
