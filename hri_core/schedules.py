"""Time schedules a_j(t), σ_j(t) of the adaptive robust law (28)-(29).

The paper (below eq. 29) asks both to be positive, to tend to 0 and to be integrable.
That makes the robust term a discontinuous switching law in the limit σ_j → 0, which
chatters at a finite control rate (docs/design.md, E7). So the kind is configurable:

- ``"exponential"``: v(t) = v0·exp(-t/T); → 0, ∫v = v0·T < ∞ (meets the paper's conditions);
- ``"inverse_square"``: v(t) = v0/(1 + t/T)²; → 0, ∫v = v0·T (meets them too);
- ``"constant"``: v(t) = v0 (does not meet them: bounded residual z instead of z → 0, no
  chattering; the practical choice).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from ._jit import kernel
from .errors import ConfigError

KINDS = {"constant": 0, "exponential": 1, "inverse_square": 2}


@dataclass(frozen=True)
class Schedule:
    kind: Literal["constant", "exponential", "inverse_square"] = "constant"
    v0: float = 0.0
    T: float = 1.0  # [s] time constant (ignored for "constant")

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ConfigError(f"one of {sorted(KINDS)}, got {self.kind!r}", key="schedule.kind")
        if not math.isfinite(self.v0) or self.v0 < 0:
            raise ConfigError(f"must be finite and >= 0, got {self.v0!r}", key="schedule.v0")
        if not math.isfinite(self.T) or self.T <= 0:
            raise ConfigError(f"must be finite and > 0 [s], got {self.T!r}", key="schedule.T")

    @property
    def meets_paper_conditions(self) -> bool:
        """→ 0 and integrable (the conditions below eq. 29)."""
        return self.kind != "constant" or self.v0 == 0.0

    def code(self) -> tuple[float, float, float]:
        return (float(KINDS[self.kind]), self.v0, self.T)

    def __call__(self, t: float) -> float:
        return schedule_value(float(KINDS[self.kind]), self.v0, self.T, t)


@kernel
def schedule_value(kind: float, v0: float, T: float, t: float) -> float:
    if kind == 0.0:
        return v0
    if kind == 1.0:
        return v0 * math.exp(-t / T)
    return v0 / ((1.0 + t / T) * (1.0 + t / T))
