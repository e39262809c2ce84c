"""The target impedance model (7) and the error machinery of Section IV, eq. (19)-(27).

Per task coordinate (diagonal M_d, C_d, G_d):

- (19) K_d = M_d⁻¹ C_d, K_p = M_d⁻¹ G_d, K_f = M_d⁻¹;
- (20) constant positive Λ, Γ with Λ + Γ = K_d and ΓΛ = K_p: the two roots of
  s² - K_d s + K_p = 0. Real roots need C_d² >= 4 M_d G_d (a non-oscillatory target);
  Λ takes the smaller root. **G_d = 0** (the paper's experiment, docs/design.md, E6)
  gives K_p = 0, hence Λ = 0 (only semidefinite) and Γ = K_d: z = ė - f_l, and the
  proof's conclusion z → 0 still gives w → 0 because Γ > 0 in (24);
- (21) ḟ_l + Γ f_l = K_f f, integrated exactly over a step (zero-order hold on f);
- (23) z = ė + Λe - f_l, (26) ẋ_r = ẋ_d - Λe + f_l, so that (27) z = ẋ - ẋ_r;
- ẍ_r = ẍ_d - Λė + ḟ_l with ḟ_l = K_f f - Γ f_l known exactly (Λ constant).

The robot-held coordinates (the Panda's orientation) use the same machinery with no human
force and a stiff, critically damped target.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._jit import kernel
from .errors import ConfigError


@dataclass(frozen=True)
class ImpedanceParams:
    """Target impedance (7), one value per task coordinate.

    ``M_d: [kg]``/``[kg·m²]`` > 0, ``C_d: [N·s/m]``/``[N·m·s/rad]`` > 0,
    ``G_d: [N/m]``/``[N·m/rad]`` >= 0. Paper, Section V: M_d = 0.01, C_d = 0.8, G_d = 0.
    """

    M_d: tuple[float, ...]
    C_d: tuple[float, ...]
    G_d: tuple[float, ...]

    def __post_init__(self) -> None:
        n = len(self.M_d)
        if n == 0 or len(self.C_d) != n or len(self.G_d) != n:
            raise ConfigError("M_d, C_d, G_d need one value per coordinate", key="impedance")
        for key, vals, strict in (
            ("impedance.M_d", self.M_d, True),
            ("impedance.C_d", self.C_d, True),
            ("impedance.G_d", self.G_d, False),
        ):
            for v in vals:
                if not math.isfinite(v) or v < 0 or (strict and v == 0):
                    raise ConfigError(
                        f"must be finite and {'>' if strict else '>='} 0, got {v!r}", key=key
                    )
        for m, c, g in zip(self.M_d, self.C_d, self.G_d, strict=True):
            if c * c < 4.0 * m * g * (1.0 - 1e-12):
                raise ConfigError(
                    f"C_d² >= 4·M_d·G_d is needed for real Λ, Γ in eq. (20) "
                    f"(got C_d = {c}, M_d = {m}, G_d = {g}; raise C_d to >= "
                    f"{2 * math.sqrt(m * g):.4g})",
                    key="impedance.C_d",
                )

    @property
    def n(self) -> int:
        return len(self.M_d)

    def gains(self) -> np.ndarray:
        """``(6, n)`` rows Λ, Γ, K_f, M_d, C_d, G_d (eq. 19-20)."""
        m = np.asarray(self.M_d, float)
        c = np.asarray(self.C_d, float)
        g = np.asarray(self.G_d, float)
        lam, gam = solve_lambda_gamma(c / m, g / m)
        return np.vstack([lam, gam, 1.0 / m, m, c, g])

    @staticmethod
    def concat(*parts: ImpedanceParams) -> ImpedanceParams:
        return ImpedanceParams(
            M_d=tuple(v for p in parts for v in p.M_d),
            C_d=tuple(v for p in parts for v in p.C_d),
            G_d=tuple(v for p in parts for v in p.G_d),
        )


def solve_lambda_gamma(K_d: np.ndarray, K_p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Constant solution of eq. (20): Λ + Γ = K_d, ΓΛ = K_p (Λ̇ = 0), Λ the smaller root.

    K_p = 0 gives Λ = 0, Γ = K_d exactly (no rounding)."""
    K_d = np.asarray(K_d, float)
    K_p = np.asarray(K_p, float)
    disc = np.maximum(K_d * K_d - 4.0 * K_p, 0.0)
    gam = 0.5 * (K_d + np.sqrt(disc))
    lam = np.where(K_p == 0.0, 0.0, K_p / np.where(gam > 0, gam, 1.0))
    return lam, K_d - lam


@kernel
def impedance_reference(
    gains: np.ndarray,  # (6, n): Λ, Γ, K_f, M_d, C_d, G_d
    dt: float,
    e: np.ndarray,  # (n,) x - x_d
    e_dot: np.ndarray,  # (n,) ẋ - ẋ_d
    xd_d: np.ndarray,  # (n,) ẋ_d
    xdd_d: np.ndarray,  # (n,) ẍ_d
    f: np.ndarray,  # (n,) measured human force (0 on robot-held coordinates)
    f_l: np.ndarray,  # (n,) state of (21), updated in place
    z: np.ndarray,  # (n,) out, eq. (23)
    xr_dot: np.ndarray,  # (n,) out, eq. (26)
    xr_ddot: np.ndarray,  # (n,) out
) -> None:
    """Advance f_l by (21) and form z (23), ẋ_r (26), ẍ_r for one step."""
    for i in range(e.shape[0]):
        lam = gains[0, i]
        gam = gains[1, i]
        kf_f = gains[2, i] * f[i]
        fl_dot = kf_f - gam * f_l[i]
        z[i] = e_dot[i] + lam * e[i] - f_l[i]
        xr_dot[i] = xd_d[i] - lam * e[i] + f_l[i]
        xr_ddot[i] = xdd_d[i] - lam * e_dot[i] + fl_dot
        # exact zero-order-hold step of (21) for the next sample
        if gam > 0.0:
            a = math.exp(-gam * dt)
            f_l[i] = a * f_l[i] + (1.0 - a) * kf_f / gam
        else:
            f_l[i] += dt * kf_f


def impedance_error(
    gains: np.ndarray, e: np.ndarray, e_dot: np.ndarray, e_ddot: np.ndarray, f: np.ndarray
) -> np.ndarray:
    """w = M_d ë + C_d ė + G_d e - f (Section IV), broadcasting over leading axes:
    ``e, e_dot, e_ddot, f: (..., n)``. Zero when the robot realises the target (7)."""
    return gains[3] * e_ddot + gains[4] * e_dot + gains[5] * e - f
