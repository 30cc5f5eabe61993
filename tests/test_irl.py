"""MaxEnt IRL: likelihood derivatives against finite differences, the fit against an independent
brute-force implementation (every path enumerated, optimised by scipy's L-BFGS-B in the box), and
the failures that must be errors rather than silent results."""

import numpy as np
import pytest
import torch
from navigation_brute_force import all_paths, counts, path_distribution
from scipy.optimize import minimize

from cirl_mujoco.core.features import cell_centres, rbf_features
from cirl_mujoco.core.irl import (
    IRLError,
    fit_maxent_irl,
    log_likelihood,
    log_likelihood_gradient,
    path_feature_counts,
    trajectory_moments,
)
from cirl_mujoco.domains.goal_reaching.navigation import grid_mdp

W, H, T, START = 3, 3, 3, 4


def _features(width, height, centres, sigma=1.0):
    return torch.as_tensor(rbf_features(cell_centres(width, height), np.asarray(centres, float), sigma))


@pytest.fixture(scope="module")
def tiny():
    mdp = grid_mdp(W, H)
    phi = _features(W, H, [[0, 0], [2, 1], [1, 2]])
    paths = all_paths(W, H, START, T)
    return mdp, phi, paths, counts(phi.numpy(), paths)


def test_moments_match_the_enumerated_path_distribution(tiny):
    mdp, phi, paths, F = tiny
    theta = torch.tensor([[0.7, -0.4, 0.2]], dtype=torch.float64)
    m = trajectory_moments(mdp, phi[None], torch.tensor([START]), theta, T, 1.3, order=2)
    p = path_distribution((phi @ theta[0]).numpy(), paths, 1.3)
    mean = p @ F
    np.testing.assert_allclose(m.mean[0].numpy(), mean, atol=1e-12)
    np.testing.assert_allclose(m.covariance[0].numpy(), (F - mean).T @ ((F - mean) * p[:, None]), atol=1e-12)


def test_gradient_and_hessian_match_finite_differences():
    """On the real 10×10 game with k = 3, at an interior θ, central differences with h = 1e-5."""
    mdp = grid_mdp(10, 10)
    phi = _features(10, 10, [[2, 7], [5, 5], [8, 1]])[None]
    demo = torch.tensor([[55, 56, 57, 47, 37, 38, 28, 18, 8]])
    counts_d, start = path_feature_counts(phi, demo), demo[:, 0]
    theta = torch.tensor([[0.3, -0.6, 0.45]], dtype=torch.float64)
    lam, h = 0.9, 1e-5
    grad = log_likelihood_gradient(mdp, phi, counts_d, start, theta, 8, lam)[0]
    hess = -(lam**2) * trajectory_moments(mdp, phi, start, theta, 8, lam, order=2).covariance[0]
    for i in range(3):
        step = torch.zeros_like(theta)
        step[0, i] = h
        up = log_likelihood(mdp, phi, counts_d, start, theta + step, 8, lam)
        down = log_likelihood(mdp, phi, counts_d, start, theta - step, 8, lam)
        assert grad[i].item() == pytest.approx(((up - down) / (2 * h)).item(), abs=1e-7)
        g_up = log_likelihood_gradient(mdp, phi, counts_d, start, theta + step, 8, lam)[0]
        g_down = log_likelihood_gradient(mdp, phi, counts_d, start, theta - step, 8, lam)[0]
        np.testing.assert_allclose(hess[:, i].numpy(), ((g_up - g_down) / (2 * h)).numpy(), atol=1e-6)


def _reference_fit(F, F_demo, rationality):
    """Independent MaxEnt IRL: enumerated paths, exact log-likelihood, L-BFGS-B on [-1, 1]^k."""

    def negative(theta):
        score = rationality * F @ theta
        top = score.max()
        log_z = top + np.log(np.exp(score - top).sum())
        p = np.exp(score - log_z)
        return log_z - rationality * F_demo @ theta, rationality * (p @ F - F_demo)

    k = F.shape[1]
    res = minimize(
        negative,
        np.zeros(k),
        jac=True,
        method="L-BFGS-B",
        bounds=[(-1, 1)] * k,
        options={"ftol": 1e-15, "gtol": 1e-12, "maxiter": 10_000},
    )
    return res.x


@pytest.mark.parametrize("rationality", [0.2, 1.0, 3.0])
def test_fit_matches_an_independent_brute_force_fit(tiny, rationality):
    mdp, phi, paths, F = tiny
    rng = np.random.default_rng(11)
    chosen = rng.choice(len(paths), size=12, replace=False)
    demos = torch.tensor([paths[i] for i in chosen])
    batch_phi = phi.expand(len(chosen), -1, -1)
    fit = fit_maxent_irl(mdp, batch_phi, path_feature_counts(batch_phi, demos), demos[:, 0], T, rationality)
    at_bound = interior = 0
    for row, i in enumerate(chosen):
        expected = _reference_fit(F, F[i], rationality)
        np.testing.assert_allclose(fit.theta[row].numpy(), expected, atol=2e-5)
        at_bound += np.any(np.abs(expected) > 1 - 1e-9)
        interior += np.any(np.abs(expected) < 1 - 1e-3)
    assert at_bound > 0  # the box constraint was exercised ...
    assert interior > 0  # ... and so were coordinates the Newton step moves freely


def test_fit_respects_the_box_and_beats_its_neighbours(tiny):
    mdp, phi, paths, F = tiny
    demos = torch.tensor([paths[3], paths[40], paths[77]])
    batch_phi = phi.expand(3, -1, -1)
    demo_counts = path_feature_counts(batch_phi, demos)
    fit = fit_maxent_irl(mdp, batch_phi, demo_counts, demos[:, 0], T, 1.0)
    assert torch.all(fit.theta.abs() <= 1.0)
    for delta in (0.01 * torch.eye(3, dtype=torch.float64)).unbind():
        for sign in (1, -1):
            other = (fit.theta + sign * delta).clamp(-1, 1)
            assert torch.all(
                log_likelihood(mdp, batch_phi, demo_counts, demos[:, 0], other, T, 1.0)
                <= fit.log_likelihood + 1e-12
            )


def test_a_stalled_fit_is_an_error_that_says_so(tiny):
    mdp, phi, paths, _ = tiny
    demos = torch.tensor([paths[10]])
    with pytest.raises(IRLError, match="stalled"):
        fit_maxent_irl(
            mdp, phi[None], path_feature_counts(phi[None], demos), demos[:, 0], T, 1.0, max_iters=1, tol=1e-14
        )


def test_nan_is_an_error_that_says_so(tiny):
    mdp, phi, paths, _ = tiny
    bad = phi.clone()
    bad[2, 1] = float("nan")
    demos = torch.tensor([paths[10]])
    with pytest.raises(IRLError, match="NaN"):
        fit_maxent_irl(mdp, bad[None], path_feature_counts(phi[None], demos), demos[:, 0], T, 1.0)


def test_fixed_steps_and_history(tiny):
    mdp, phi, paths, _ = tiny
    demos = torch.tensor([paths[5], paths[60]])
    batch_phi = phi.expand(2, -1, -1)
    fit = fit_maxent_irl(
        mdp,
        batch_phi,
        path_feature_counts(batch_phi, demos),
        demos[:, 0],
        T,
        1.0,
        steps=3,
        record_history=True,
    )
    assert fit.iterations.tolist() == [3, 3]
    assert fit.history.shape == (4, 2, 3)
    assert torch.all(fit.history[0] == 0) and torch.equal(fit.history[-1], fit.theta)


def test_batched_fit_equals_fits_one_at_a_time(tiny):
    mdp, phi, paths, _ = tiny
    demos = torch.tensor([paths[1], paths[33], paths[50], paths[80]])
    batch_phi = phi.expand(4, -1, -1)
    together = fit_maxent_irl(mdp, batch_phi, path_feature_counts(batch_phi, demos), demos[:, 0], T, 1.0)
    for b in range(4):
        alone = fit_maxent_irl(
            mdp, phi[None], path_feature_counts(phi[None], demos[b : b + 1]), demos[b : b + 1, 0], T, 1.0
        )
        np.testing.assert_allclose(together.theta[b].numpy(), alone.theta[0].numpy(), atol=1e-10)
