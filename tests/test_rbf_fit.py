"""The RBF network (11) fits a known function with the update structure of (17):
Ŵ̇ = α·e·S(r), here with e the output error (supervised). With centres spread over the
input range the fit error becomes small (eq. 12: ε small for p large); with the paper's
μ_k = 0, η_k = 1 for all k (one basis function in effect, docs/design.md, E4) it cannot."""

from __future__ import annotations

import numpy as np
import pytest

from hri_core.rbfnn import Estimator, RbfParams, rbf_features


def _target(r: np.ndarray) -> np.ndarray:
    """A smooth F(f, x, ẋ) of the kind (10) posits: x plus a force/velocity term."""
    return r[:, 1] + 0.3 * np.tanh(2.0 * r[:, 0]) + 0.1 * r[:, 2]


def _fit(params: RbfParams, seed: int = 0, epochs: int = 40) -> float:
    est = Estimator(params, 1, 1e-3)
    rng = np.random.default_rng(seed)
    r_train = rng.uniform(-1.0, 1.0, size=(2000, 3))
    y_train = _target(r_train)
    W = np.zeros(params.p)
    S = np.zeros(params.p)
    lr = 0.5
    for _ in range(epochs):
        for r, y in zip(r_train, y_train, strict=True):
            rbf_features(
                r,
                est.centers,
                est.inv_width2,
                est.inv_scale,
                est.offset[0],
                params.normalized_basis,
                S,
            )
            W += lr * (y - W @ S) * S
    r_test = rng.uniform(-0.9, 0.9, size=(500, 3))
    pred = np.empty(500)
    for k, r in enumerate(r_test):
        rbf_features(
            r, est.centers, est.inv_width2, est.inv_scale, est.offset[0], params.normalized_basis, S
        )
        pred[k] = W @ S
    return float(np.sqrt(np.mean((pred - _target(r_test)) ** 2)))


def test_spread_centres_fit_a_known_function() -> None:
    grid = RbfParams(p=125, centers="grid", grid=(5, 5, 5), width=0.5, normalized_basis=True)
    rmse = _fit(grid)
    assert rmse < 0.02, rmse


def test_paper_centres_collapse_and_cannot_fit() -> None:
    paper = RbfParams(p=10, centers="paper")
    rmse_paper = _fit(paper)
    rmse_grid = _fit(
        RbfParams(p=125, centers="grid", grid=(5, 5, 5), width=0.5, normalized_basis=True)
    )
    assert rmse_paper > 0.2, rmse_paper  # the spread of y is ~0.6: barely better than a mean
    assert rmse_paper > 5 * rmse_grid


@pytest.mark.parametrize("p", [1, 10, 50])
def test_paper_network_equals_one_basis_function_with_gain_p(p: int) -> None:
    est = Estimator(RbfParams(p=p, centers="paper"), 1, 1e-3)
    r = np.array([0.3, -0.2, 0.5])
    S = est.features(r)
    assert np.allclose(S, np.exp(-np.sum(r**2)))
    W = np.random.default_rng(1).normal(size=p)
    assert W @ S == pytest.approx(W.sum() * np.exp(-np.sum(r**2)))
