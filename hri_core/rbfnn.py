"""Online RBF-network estimate of the human's motion intention, paper eq. (11)-(18).

One network per human axis i (eq. 12): input r_i = [f_i, x_i, ẋ_i], output
x̂_Hd,i = Ŵ_iᵀ S(r_i), weights adapted online to drive E_i = ½ f_i² (13) down.

Decisions on the paper's open points (docs/design.md, E1 and E3-E5), each checked
by a test:

1. **Sign of the update law (17).** The paper writes Ŵ̇ = -α f S, from ∂f/∂x_Hd = +G_H
   (15). But the robot never moves the *true* x_Hd: it moves x̂_Hd, the robot follows it,
   and the force changes through the robot's own motion, ∂f/∂x̂_Hd ≈ ∂f/∂x = -G_H (eq. 9).
   Steepest descent of E through the quantity the robot controls therefore gives
   **Ŵ̇ = +α f S** (``sign = +1``): f > 0 (human pulls ahead) raises x̂_Hd. The
   paper's literal sign (``sign = -1``) makes x̂_Hd run away from the human; see
   ``tests/test_rbfnn.py::test_flipped_sign_diverges``.
2. **Units of α.** (18) is continuous time, so ``alpha`` here is per second:
   [position / (force · s)], e.g. rad/(N·m·s) on the wrist. The paper's α = 0.01 was most
   likely applied per sample; at a sample time dt it corresponds to α_SI = α_sample / dt
   (0.01 per sample at 1 kHz = 10 rad/(N·m·s)). :meth:`RbfParams.alpha_from_per_sample`
   does the conversion.
3. **μ_k = 0, η_k = 1 for every k** (Section V) makes all p basis functions identical:
   the network is one basis function with gain p. ``centers = "paper"`` reproduces that
   as stated; ``centers = "grid"`` spreads the centres over the normalised input ranges
   (inputs scaled by ``input_scale`` around ``input_offset``), optionally with normalised
   basis functions (S / ΣS, a partition of unity, so x̂_Hd is a weighted mean of weights).
4. **ẋ_d and ẍ_d.** x_d = x̂_Hd enters (26) and ẍ_r through its derivatives. Of
   d/dt(ŴᵀS) = Ŵ̇ᵀS + ŴᵀṠ the first part is known exactly from the update law,
   Ŵ̇ᵀS = α f SᵀS; the second needs ḟ and ẍ, which are noisy. ``derivative =
   "complementary"`` (default) builds x_d by integrating
   ẋ_d = Ŵ̇ᵀS + ω_c (x̂_Hd - x_d): the exactly known part at high frequency and x̂_Hd itself
   at low frequency (ω_c, rad/s), so x_d, ẋ_d are consistent, nothing is differentiated
   numerically, and the assist adds no phase lag (a lagging assist is not passive and
   oscillates with a stiff human). Its ẍ_d = Δẋ_d/dt is recorded (the target model (7)
   and w use it) but **not fed forward** into ẍ_r: it contains ḟ, hence the human's
   damping C_H ẍ, and feeding that forward closes an algebraic loop of gain
   α·SᵀS·C_H (> 1 at useful α: measured unstable on the wrist at α = 10).
   ``"filter"`` passes x̂_Hd through a critically damped 2nd-order filter (ω_c) and
   reads its exact derivatives;
   ``"difference"`` differentiates x̂_Hd numerically (the naive method, kept to show its
   noise feedback).
5. **Dead zone (Remark 5).** Adaptation pauses while |f_i| < ``dead_zone``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import product
from typing import Literal

import numpy as np

from ._jit import kernel
from .errors import ConfigError

DERIVATIVES = {"complementary": 0, "filter": 1, "difference": 2, "passive": 3}
DerivativeName = Literal["complementary", "filter", "difference", "passive"]


@dataclass(frozen=True)
class RbfParams:
    """Parameters of one RBF network (the same structure on every human axis).

    - ``p``: number of nodes (paper: 10).
    - ``centers``: ``"paper"`` (all μ_k = 0, η_k = 1: the network collapses to one
      basis function), ``"grid"`` (``grid`` = nodes per input f, x, ẋ spread over [-1, 1]
      in normalised units; p must equal their product) or explicit ``(p, 3)`` centres.
    - ``width``: η for ``"grid"``/explicit centres (normalised units); ``"paper"`` uses 1.
    - ``input_scale: (3,)`` and ``input_offset: (3,)``: r̃ = (r - offset) / scale with r =
      [f, x, ẋ] in SI units; scale 1 and offset 0 feed raw SI values as the paper does;
      ``offset_from_start`` adds each axis' start position to the x offset.
    - ``normalized_basis``: use S / ΣS.
    - ``alpha``: adaptation rate [position/(force·s)], SI per second (see module doc).
    - ``sign``: +1 (derived closed-loop sign) or -1 (eq. 17 as printed).
    - ``dead_zone``: |f| below which adaptation pauses [N or N·m] (Remark 5).
    - ``derivative``, ``omega_c: [rad/s]``: how x_d, ẋ_d, ẍ_d are formed (module doc).
    - ``init``: ``"zero"`` (Ŵ(0) = 0) or ``"match_start"`` (minimum-norm Ŵ(0) with
      x̂_Hd(0) = x(0)).
    """

    p: int = 10
    centers: str | tuple[tuple[float, float, float], ...] = "paper"
    grid: tuple[int, int, int] = (1, 1, 1)
    width: float = 1.0
    input_scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    input_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    offset_from_start: bool = False
    normalized_basis: bool = False
    alpha: float = 10.0
    sign: int = 1
    dead_zone: float = 0.0
    derivative: DerivativeName = "complementary"
    omega_c: float = 2.0
    init: Literal["zero", "match_start"] = "match_start"

    def __post_init__(self) -> None:
        if not isinstance(self.p, int) or isinstance(self.p, bool) or self.p < 1:
            raise ConfigError(f"must be an integer >= 1, got {self.p!r}", key="estimator.p")
        if self.p > 4096:
            raise ConfigError(f"must be <= 4096, got {self.p}", key="estimator.p")
        for key, v, lo in (
            ("estimator.alpha", self.alpha, 0.0),
            ("estimator.dead_zone", self.dead_zone, 0.0),
            ("estimator.omega_c", self.omega_c, 0.0),
        ):
            if not math.isfinite(v) or v < lo:
                raise ConfigError(f"must be finite and >= {lo}, got {v!r}", key=key)
        if not math.isfinite(self.width) or self.width <= 0:
            raise ConfigError(f"must be finite and > 0, got {self.width!r}", key="estimator.width")
        if any(not math.isfinite(s) or s <= 0 for s in self.input_scale):
            raise ConfigError("three finite values > 0 (f, x, ẋ)", key="estimator.input_scale")
        if any(not math.isfinite(s) for s in self.input_offset):
            raise ConfigError("three finite values (f, x, ẋ)", key="estimator.input_offset")
        if self.sign not in (1, -1):
            raise ConfigError(f"must be +1 or -1, got {self.sign!r}", key="estimator.sign")
        if self.derivative not in DERIVATIVES:
            raise ConfigError(
                f"one of {sorted(DERIVATIVES)}, got {self.derivative!r}", key="estimator.derivative"
            )
        if self.init not in ("zero", "match_start"):
            raise ConfigError(f"'zero' or 'match_start', got {self.init!r}", key="estimator.init")
        if isinstance(self.centers, str):
            if self.centers == "grid":
                if any(g < 1 for g in self.grid) or math.prod(self.grid) != self.p:
                    raise ConfigError(
                        f"grid {self.grid} has {math.prod(self.grid)} nodes but p = {self.p}",
                        key="estimator.grid",
                    )
            elif self.centers != "paper":
                raise ConfigError(
                    f"'paper', 'grid' or a list of p centres, got {self.centers!r}",
                    key="estimator.centers",
                )
        else:
            c = np.asarray(self.centers, float)
            if c.shape != (self.p, 3) or not np.all(np.isfinite(c)):
                raise ConfigError(
                    f"needs shape ({self.p}, 3) of finite values", key="estimator.centers"
                )

    @staticmethod
    def alpha_from_per_sample(alpha_per_sample: float, dt: float) -> float:
        """α [1/s-based SI] from a per-sample adaptation ratio applied every ``dt: [s]``."""
        return alpha_per_sample / dt

    def center_array(self) -> np.ndarray:
        """``(p, 3)`` centres μ_k in normalised input units."""
        if isinstance(self.centers, str):
            if self.centers == "paper":
                return np.zeros((self.p, 3))
            axes = [np.linspace(-1.0, 1.0, g) if g > 1 else np.zeros(1) for g in self.grid]
            return np.array(list(product(*axes)), dtype=float)
        return np.asarray(self.centers, float)

    def width_array(self) -> np.ndarray:
        """``(p,)`` widths η_k (normalised units); 1 for the paper's setting."""
        return np.full(self.p, 1.0 if self.centers == "paper" else self.width)


@kernel
def rbf_features(
    r: np.ndarray,  # (3,) raw input [f, x, ẋ] (SI)
    centers: np.ndarray,  # (p, 3) normalised
    inv_width2: np.ndarray,  # (p,) 1/η_k²
    inv_scale: np.ndarray,  # (3,)
    offset: np.ndarray,  # (3,) this axis' input offset
    normalized: bool,
    out: np.ndarray,  # (p,) S(r), eq. (11)
) -> None:
    """Gaussian basis s_k(r) = exp(-‖r̃ - μ_k‖² / η_k²), eq. (11)."""
    r0 = (r[0] - offset[0]) * inv_scale[0]
    r1 = (r[1] - offset[1]) * inv_scale[1]
    r2 = (r[2] - offset[2]) * inv_scale[2]
    total = 0.0
    for k in range(centers.shape[0]):
        d0 = r0 - centers[k, 0]
        d1 = r1 - centers[k, 1]
        d2 = r2 - centers[k, 2]
        s = math.exp(-(d0 * d0 + d1 * d1 + d2 * d2) * inv_width2[k])
        out[k] = s
        total += s
    if normalized:
        if total > 1e-300:
            for k in range(centers.shape[0]):
                out[k] /= total
        else:  # far outside every receptive field: spread evenly
            for k in range(centers.shape[0]):
                out[k] = 1.0 / centers.shape[0]


@kernel
def estimator_step(
    W: np.ndarray,  # (n, p) weights Ŵ_i, updated in place
    centers: np.ndarray,  # (p, 3)
    inv_width2: np.ndarray,  # (p,)
    inv_scale: np.ndarray,  # (3,)
    offset: np.ndarray,  # (n, 3) input offsets per axis
    normalized: bool,
    alpha_signed: float,  # sign · α [position/(force·s)]
    dead_zone: float,
    derivative: int,  # DERIVATIVES[...]
    omega_c: float,  # [rad/s]
    dt: float,  # [s]
    f: np.ndarray,  # (n,) measured force
    x: np.ndarray,  # (n,)
    xd: np.ndarray,  # (n,)
    S: np.ndarray,  # (p,) scratch
    r: np.ndarray,  # (3,) scratch
    ref: np.ndarray,  # (4, n) state: rows x_d, ẋ_d, ẍ_d, x̂_Hd (in/out)
    assist_mass: np.ndarray,  # (n,) [kg or kg·m²] virtual mass of the "passive" rest point
    assist_gain: float,  # [-] the passive rest point's β is this × α SᵀS
    brake: np.ndarray,  # (n,) [N·s/m or N·m·s/rad] damping added to the passive rest point
) -> int:
    """One estimator step for every axis: x̂_Hd (12), Ŵ update (17)/(18) with the derived
    sign, and the rest trajectory x_d, ẋ_d, ẍ_d. Returns the number of axes whose
    adaptation the dead zone paused."""
    paused = 0
    p = W.shape[1]
    for i in range(W.shape[0]):
        r[0] = f[i]
        r[1] = x[i]
        r[2] = xd[i]
        rbf_features(r, centers, inv_width2, inv_scale, offset[i], normalized, S)
        xhat = 0.0
        ss = 0.0
        for k in range(p):
            xhat += W[i, k] * S[k]
            ss += S[k] * S[k]
        adapt = abs(f[i]) >= dead_zone
        w_dot_s = 0.0  # Ŵ̇ᵀS, the exactly known part of dx̂_Hd/dt
        if adapt:
            g = alpha_signed * f[i]
            for k in range(p):
                W[i, k] += dt * g * S[k]
            w_dot_s = g * ss
        else:
            paused += 1
        xd_prev = ref[1, i]
        if derivative == 0:  # complementary
            v = w_dot_s + omega_c * (xhat - ref[0, i])
            ref[0, i] += dt * v
            ref[1, i] = v
            ref[2, i] = (v - xd_prev) / dt  # recorded; not fed forward (module doc, 4)
        elif derivative == 3:  # passive rest point (module doc, point 6)
            # M_a v̇ = f - (1/β + b) v with β = α SᵀS ≥ 0 and the brake b ≥ 0: the rest
            # point is a virtual mass M_a on a damper pushed by the force; implicit Euler
            # of the damper (stable for every β and b, v = 0 when β = 0). Its Ŵ̇ᵀS = β f
            # is the paper's rate.
            beta = max(assist_gain * alpha_signed * ss, 0.0)
            bm = beta * assist_mass[i]
            push = beta * f[i] if adapt else 0.0  # in the dead zone the rest point coasts
            v = (bm * xd_prev + dt * push) / (bm + dt * (1.0 + beta * brake[i]))
            ref[0, i] += dt * v
            ref[1, i] = v
            ref[2, i] = (v - xd_prev) / dt  # fed forward: the series element's ẍ_d
        elif derivative == 1:  # 2nd-order critically damped filter of x̂_Hd
            a = omega_c * omega_c * (xhat - ref[0, i]) - 2.0 * omega_c * ref[1, i]
            ref[1, i] += dt * a
            ref[0, i] += dt * ref[1, i]
            ref[2, i] = a
        else:  # naive numerical differentiation
            v = (xhat - ref[3, i]) / dt
            ref[0, i] = xhat
            ref[1, i] = v
            ref[2, i] = (v - xd_prev) / dt
        ref[3, i] = xhat
    return paused


class Estimator:
    """Stateful wrapper: the networks of ``n`` axes, with ``reset`` and ``step``.

    ``step(f, x, ẋ)`` returns ``(x_d, ẋ_d, ẍ_d, x̂_Hd)`` rows of :attr:`ref` (views).
    """

    def __init__(self, params: RbfParams, n: int, dt: float) -> None:
        if not math.isfinite(dt) or dt <= 0:
            raise ConfigError(f"must be finite and > 0, got {dt!r}", key="dt")
        self.params = params
        self.n = n
        self.dt = dt
        self.centers = params.center_array()
        self.inv_width2 = 1.0 / params.width_array() ** 2
        self.inv_scale = 1.0 / np.asarray(params.input_scale, float)
        self.offset = np.tile(np.asarray(params.input_offset, float), (n, 1))  # (n, 3)
        self.alpha_signed = float(params.sign * params.alpha)
        self.derivative = DERIVATIVES[params.derivative]
        self.W = np.zeros((n, params.p))
        self.ref = np.zeros((4, n))
        # [kg or kg·m²] virtual mass of the passive rest point (derivative "passive");
        # the lane sets it from its target impedance (LaneConfig)
        self.assist_mass = np.zeros(n)
        self._no_brake = np.zeros(n)  # the wrapper's rest point has no brake
        self._S = np.zeros(params.p)
        self._r = np.zeros(3)

    def reset(
        self, x0: np.ndarray, f0: np.ndarray | None = None, xd0: np.ndarray | None = None
    ) -> None:
        """Start at rest at ``x0``: Ŵ(0) per ``params.init``, x_d = x̂_Hd(0), ẋ_d = ẍ_d = 0.
        With ``offset_from_start`` each axis' position input is centred on ``x0``."""
        x0 = np.asarray(x0, float)
        self.offset[:] = np.asarray(self.params.input_offset, float)
        if self.params.offset_from_start:
            self.offset[:, 1] += x0
        f0 = np.zeros(self.n) if f0 is None else np.asarray(f0, float)
        xd0 = np.zeros(self.n) if xd0 is None else np.asarray(xd0, float)
        self.W[:] = 0.0
        for i in range(self.n):
            S = self.features(np.array([f0[i], x0[i], xd0[i]]), axis=i)
            if self.params.init == "match_start":
                if float(S @ S) <= 1e-12:
                    raise ConfigError(
                        f"the start position x = {x0[i]:.4g} of axis {i} lies outside every "
                        "receptive field (S(r)·S(r) < 1e-12), so x̂_Hd(0) = x(0) cannot be "
                        "met: normalise the inputs (input_scale, offset_from_start) or use "
                        "normalized_basis",
                        key="estimator.init",
                    )
                self.W[i] = x0[i] * S / float(S @ S)
            xhat = float(self.W[i] @ S)
            self.ref[:, i] = (xhat, 0.0, 0.0, xhat)

    def features(self, r: np.ndarray, axis: int = 0) -> np.ndarray:
        """S(r): (p,) for one raw input r = [f, x, ẋ] of ``axis`` (a copy)."""
        out = np.zeros(self.params.p)
        rbf_features(
            np.asarray(r, float),
            self.centers,
            self.inv_width2,
            self.inv_scale,
            self.offset[axis],
            self.params.normalized_basis,
            out,
        )
        return out

    def step(self, f: np.ndarray, x: np.ndarray, xd: np.ndarray) -> np.ndarray:
        estimator_step(
            self.W,
            self.centers,
            self.inv_width2,
            self.inv_scale,
            self.offset,
            self.params.normalized_basis,
            self.alpha_signed,
            self.params.dead_zone,
            self.derivative,
            self.params.omega_c,
            self.dt,
            np.asarray(f, float),
            np.asarray(x, float),
            np.asarray(xd, float),
            self._S,
            self._r,
            self.ref,
            self.assist_mass,
            1.0,
            self._no_brake,
        )
        return self.ref
