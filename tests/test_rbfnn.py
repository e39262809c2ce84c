"""The RBF-network intention estimator, eq. (11)-(18), and the decisions on its errata."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from hri_core.errors import ConfigError
from hri_core.rbfnn import DERIVATIVES, Estimator, RbfParams, estimator_step, rbf_features

DT = 1e-3


# --- basis functions ------------------------------------------------------------------------
@settings(max_examples=20, deadline=None)
@given(arrays(np.float64, 3, elements=st.floats(-3.0, 3.0)), st.integers(1, 20))
def test_paper_centers_give_p_identical_basis_functions(r, p) -> None:
    est = Estimator(RbfParams(p=p, centers="paper"), 1, DT)
    S = est.features(r)
    assert S.shape == (p,)
    np.testing.assert_array_equal(S, np.full(p, S[0]))  # all p nodes identical
    assert S[0] == pytest.approx(math.exp(-float(r @ r)), rel=1e-12, abs=1e-300)


def test_grid_centers_shape_and_p_mismatch() -> None:
    rp = RbfParams(p=12, centers="grid", grid=(2, 3, 2))
    c = rp.center_array()
    assert c.shape == (12, 3)
    assert len({tuple(row) for row in c}) == 12  # distinct centres
    np.testing.assert_array_equal(np.unique(c[:, 0]), [-1.0, 1.0])
    np.testing.assert_array_equal(np.unique(c[:, 1]), [-1.0, 0.0, 1.0])
    np.testing.assert_array_equal(rp.width_array(), np.full(12, rp.width))
    assert (
        RbfParams(p=3, centers="grid", grid=(3, 1, 1)).center_array()[:, 1:].tolist()
        == [[0.0, 0.0]] * 3
    )
    np.testing.assert_array_equal(RbfParams(p=4).width_array(), np.ones(4))  # paper: η = 1
    with pytest.raises(ConfigError) as ei:
        RbfParams(p=10, centers="grid", grid=(2, 3, 2))
    assert ei.value.key == "estimator.grid"
    with pytest.raises(ConfigError) as ei:
        RbfParams(p=1, centers="grid", grid=(0, 1, 1))
    assert ei.value.key == "estimator.grid"


def test_explicit_centers() -> None:
    rp = RbfParams(p=2, centers=((0.0, 0.0, 0.0), (1.0, 1.0, 1.0)), width=0.5)
    np.testing.assert_array_equal(rp.center_array(), [[0, 0, 0], [1, 1, 1]])
    S = Estimator(rp, 1, DT).features(np.array([1.0, 1.0, 1.0]))
    np.testing.assert_allclose(S, [math.exp(-3.0 / 0.25), 1.0])
    with pytest.raises(ConfigError, match=r"estimator\.centers"):
        RbfParams(p=3, centers=((0.0, 0.0, 0.0),))
    with pytest.raises(ConfigError, match=r"estimator\.centers"):
        RbfParams(p=1, centers=((0.0, math.nan, 0.0),))
    with pytest.raises(ConfigError, match=r"estimator\.centers"):
        RbfParams(p=1, centers="random")


@settings(max_examples=30, deadline=None)
@given(arrays(np.float64, 3, elements=st.floats(-4.0, 4.0)), st.booleans())
def test_normalized_basis_sums_to_one(r, normalized) -> None:
    rp = RbfParams(
        p=27, centers="grid", grid=(3, 3, 3), width=0.6, input_scale=(2.0, 0.5, 1.0),
        normalized_basis=normalized,
    )  # fmt: skip
    S = Estimator(rp, 1, DT).features(r)
    assert np.all(S >= 0.0)
    if normalized:
        assert S.sum() == pytest.approx(1.0, rel=1e-12)
    else:
        assert np.all(S <= 1.0)


def test_normalized_basis_far_outside_spreads_evenly() -> None:
    rp = RbfParams(p=8, centers="grid", grid=(2, 2, 2), width=0.1, normalized_basis=True)
    S = Estimator(rp, 1, DT).features(np.array([1e3, -1e3, 1e3]))
    np.testing.assert_array_equal(S, np.full(8, 1 / 8))


@st.composite
def _rbf_case(draw):
    p = draw(st.integers(1, 8))
    fl = st.floats(-3.0, 3.0)
    r = draw(arrays(np.float64, 3, elements=fl))
    centers = draw(arrays(np.float64, (p, 3), elements=fl))
    widths = draw(arrays(np.float64, p, elements=st.floats(0.3, 3.0)))
    scale = draw(arrays(np.float64, 3, elements=st.floats(0.2, 5.0)))
    offset = draw(arrays(np.float64, 3, elements=st.floats(-2.0, 2.0)))
    return r, centers, widths, scale, offset, draw(st.booleans())


@settings(max_examples=60, deadline=None)
@given(_rbf_case())
def test_rbf_features_matches_numpy(case) -> None:
    r, centers, widths, scale, offset, normalized = case
    out = np.empty(centers.shape[0])
    rbf_features(r, centers, 1.0 / widths**2, 1.0 / scale, offset, normalized, out)
    rt = (r - offset) / scale
    expected = np.exp(-np.sum((rt - centers) ** 2, axis=1) / widths**2)
    if normalized:
        total = expected.sum()
        expected = expected / total if total > 1e-300 else np.full_like(expected, 1 / expected.size)
    np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-300)


def test_alpha_units() -> None:
    assert RbfParams.alpha_from_per_sample(0.01, 1e-3) == pytest.approx(10.0, rel=1e-15)
    assert RbfParams.alpha_from_per_sample(0.01, 1e-2) == pytest.approx(1.0)


@pytest.mark.parametrize(
    "kw, key",
    [
        ({"p": 0}, "estimator.p"),
        ({"p": 5000}, "estimator.p"),
        ({"p": 2.0}, "estimator.p"),
        ({"alpha": -1.0}, "estimator.alpha"),
        ({"alpha": math.nan}, "estimator.alpha"),
        ({"dead_zone": -0.1}, "estimator.dead_zone"),
        ({"omega_c": math.inf}, "estimator.omega_c"),
        ({"width": 0.0}, "estimator.width"),
        ({"input_scale": (1.0, 0.0, 1.0)}, "estimator.input_scale"),
        ({"input_offset": (1.0, math.nan, 1.0)}, "estimator.input_offset"),
        ({"sign": 0}, "estimator.sign"),
        ({"derivative": "spline"}, "estimator.derivative"),
        ({"init": "random"}, "estimator.init"),
    ],
)
def test_rbf_params_rejects(kw, key) -> None:
    with pytest.raises(ConfigError) as ei:
        RbfParams(**kw)
    assert ei.value.key == key


def test_estimator_rejects_bad_dt() -> None:
    for dt in (0.0, -1e-3, math.nan):
        with pytest.raises(ConfigError, match="dt"):
            Estimator(RbfParams(), 1, dt)


# --- initialisation ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "params",
    [
        RbfParams(),
        RbfParams(p=27, centers="grid", grid=(3, 3, 3), width=0.7, normalized_basis=True),
        RbfParams(p=8, centers="grid", grid=(2, 2, 2), input_scale=(5.0, 2.0, 1.0)),
    ],
)
def test_match_start_init(params: RbfParams) -> None:
    x0 = np.array([0.4, -1.2, 0.0])
    est = Estimator(params, 3, DT)
    est.reset(x0)
    np.testing.assert_allclose(est.ref[3], x0, atol=1e-14)  # x̂_Hd(0) = x(0)
    np.testing.assert_allclose(est.ref[0], x0, atol=1e-14)  # x_d(0) = x̂_Hd(0)
    np.testing.assert_array_equal(est.ref[1:3], 0.0)
    for i in range(3):
        assert float(est.W[i] @ est.features(np.array([0.0, x0[i], 0.0]))) == pytest.approx(
            x0[i], abs=1e-14
        )
    # "zero": Ŵ(0) = 0 and x̂_Hd(0) = 0
    est0 = Estimator(
        RbfParams(init="zero", centers=params.centers, p=params.p, grid=params.grid), 3, DT
    )
    est0.reset(x0)
    np.testing.assert_array_equal(est0.W, 0.0)
    np.testing.assert_array_equal(est0.ref, 0.0)


# --- dead zone (Remark 5) ---------------------------------------------------------------------
def test_dead_zone_pauses_adaptation() -> None:
    params = RbfParams(p=4, dead_zone=0.5, alpha=20.0)
    est = Estimator(params, 3, DT)
    est.reset(np.array([0.1, 0.2, 0.3]))
    W0 = est.W.copy()
    f = np.array([0.1, -0.49, 2.0])  # axes 0, 1 below the dead zone
    paused = estimator_step(
        est.W, est.centers, est.inv_width2, est.inv_scale, est.offset, False,
        est.alpha_signed, params.dead_zone, DERIVATIVES["complementary"], params.omega_c, DT,
        f, np.array([0.1, 0.2, 0.3]), np.zeros(3), np.zeros(4), np.zeros(3), est.ref,
        est.assist_mass, 1.0, np.zeros(3),
    )  # fmt: skip
    assert paused == 2
    np.testing.assert_array_equal(est.W[:2], W0[:2])
    assert np.all(est.W[2] > W0[2])  # f > 0 with sign +1 raises the weights
    # all axes above it: none paused; all below: all paused
    args = (est.centers, est.inv_width2, est.inv_scale, est.offset, False, est.alpha_signed)
    rest = (DERIVATIVES["complementary"], params.omega_c, DT)
    scratch = (np.zeros(4), np.zeros(3), est.ref, est.assist_mass, 1.0, np.zeros(3))
    x, xd = np.array([0.1, 0.2, 0.3]), np.zeros(3)
    assert estimator_step(est.W, *args, 0.5, *rest, np.full(3, -0.5), x, xd, *scratch) == 0
    W1 = est.W.copy()
    assert estimator_step(est.W, *args, 0.5, *rest, np.full(3, 0.3), x, xd, *scratch) == 3
    np.testing.assert_array_equal(est.W, W1)


def test_update_law_increment_is_exact() -> None:
    """Ŵ(k+1) = Ŵ(k) + dt·sign·α·f·S(r) (eq. 17/18 with the derived sign)."""
    for sign in (1, -1):
        params = RbfParams(p=8, centers="grid", grid=(2, 2, 2), alpha=7.0, sign=sign)
        est = Estimator(params, 1, DT)
        est.reset(np.array([0.2]))
        W0 = est.W.copy()
        f, x, xd = np.array([1.3]), np.array([0.2]), np.array([-0.4])
        S = est.features(np.array([f[0], x[0], xd[0]]))
        est.step(f, x, xd)
        np.testing.assert_allclose(est.W[0], W0[0] + DT * sign * 7.0 * 1.3 * S, rtol=1e-14)


# --- the sign of the update law (docs/design.md, E1) ---------------------------------------
def _ideal_loop(params: RbfParams, x_Hd: float = 0.3, G_H: float = 3.0, T: float = 5.0):
    """A robot that follows x = x_d exactly, and a spring human f = G_H (x_Hd - x)."""
    est = Estimator(params, 1, DT)
    x = np.zeros(1)
    xd = np.zeros(1)
    est.reset(x)
    n = round(T / DT)
    f_hist = np.empty(n)
    err = np.empty(n)
    for k in range(n):
        f = G_H * (x_Hd - x)
        ref = est.step(f, x, xd)
        x = ref[0].copy()
        xd = ref[1].copy()
        f_hist[k] = f[0]
        err[k] = abs(ref[3, 0] - x_Hd)
    return f_hist, err


_CONFIGS = {
    "paper": {},
    "grid_normalized": {
        "p": 27, "centers": "grid", "grid": (3, 3, 3), "width": 0.7,
        "input_scale": (2.0, 1.0, 1.0), "normalized_basis": True,
    },
}  # fmt: skip


@pytest.mark.parametrize("config", sorted(_CONFIGS))
def test_derived_sign_converges(config: str) -> None:
    f, err = _ideal_loop(RbfParams(sign=+1, **_CONFIGS[config]))
    assert err[0] == pytest.approx(0.3)
    assert abs(f[-1]) < 1e-3 * abs(f[0])  # f -> 0
    assert err[-1] < 1e-3  # x̂_Hd -> x_Hd
    assert np.max(err[-500:]) < 2e-3


@pytest.mark.parametrize("config", sorted(_CONFIGS))
def test_flipped_sign_diverges(config: str) -> None:
    """Eq. (17) as printed (sign = -1): x̂_Hd runs away from the human's intention."""
    f, err = _ideal_loop(RbfParams(sign=-1, **_CONFIGS[config]))
    assert err[-1] > 2.0 * err[0]  # the estimate moves *away* from x_Hd = 0.3
    assert abs(f[-1]) > 2.0 * abs(f[0])  # the human has to push ever harder
    checkpoints = err[999::1000]  # at t = 1, 2, ..., 5 s
    assert np.all(np.diff(checkpoints) > 0.0)  # and it keeps moving away


# --- derivative methods (docs/design.md, E5) ----------------------------------------------
def _xd_d_variance(derivative: str, seed: int = 0) -> float:
    est = Estimator(RbfParams(derivative=derivative), 1, DT)
    x = np.array([0.5])
    xd = np.zeros(1)
    est.reset(x)
    rng = np.random.default_rng(seed)
    v = np.empty(3000)
    for k in range(v.size):
        f = np.array([0.2 + 0.05 * rng.normal()])  # force with sensor noise
        v[k] = est.step(f, x, xd)[1, 0]
    return float(np.var(v[1000:]))


def test_difference_derivative_amplifies_force_noise() -> None:
    var = {d: _xd_d_variance(d) for d in DERIVATIVES}
    assert var["difference"] > 1e3 * var["complementary"]  # measured ratio ~2e5
    assert var["difference"] > 1e3 * var["filter"]


@pytest.mark.parametrize("derivative", ["complementary", "filter"])
def test_smooth_derivatives_are_consistent(derivative: str) -> None:
    """ẋ_d is the derivative of x_d (integrated, nothing differentiated numerically)."""
    est = Estimator(RbfParams(derivative=derivative), 1, DT)
    x = np.array([0.1])
    est.reset(x)
    xs, vs = [], []
    for k in range(2000):
        ref = est.step(np.array([0.5 * math.sin(3 * k * DT)]), x, np.zeros(1))
        xs.append(ref[0, 0])
        vs.append(ref[1, 0])
    xs_a, vs_a = np.array(xs), np.array(vs)
    np.testing.assert_allclose(np.diff(xs_a), DT * vs_a[1:], rtol=0, atol=1e-14)
    assert np.ptp(vs_a) > 0.0  # it did move


@pytest.mark.parametrize(
    "params, x0",
    [
        (RbfParams(), 4.0),
        (RbfParams(p=8, centers="grid", grid=(2, 2, 2), input_scale=(1.0, 0.05, 1.0)), 0.5),
    ],
)
def test_match_start_outside_receptive_fields(params: RbfParams, x0: float) -> None:
    est = Estimator(params, 1, DT)
    try:
        est.reset(np.array([x0]))
    except ConfigError:
        return  # rejecting the configuration is an acceptable answer
    assert est.ref[3, 0] == pytest.approx(x0)
    assert est.ref[0, 0] == pytest.approx(x0)


def test_offset_from_start_centres_the_position_input() -> None:
    from hri_core.scenario import load_scenario

    from .helpers import SCENARIOS

    sc = load_scenario(SCENARIOS / "panda_reach.toml")
    params = sc.build_lane_configs()["intent"].estimator
    assert params.offset_from_start
    est = Estimator(params, 3, 1e-3)
    x0 = np.array([0.3, 0.0, 0.49])
    est.reset(x0)
    np.testing.assert_allclose(est.offset[:, 1], x0 + params.input_offset[1])
