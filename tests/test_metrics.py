"""Regret, KL and ℓ2 against explicit path distributions and best paths on a tiny grid."""

import numpy as np
import pytest
import torch
from navigation_brute_force import all_paths, path_distribution

from cirl_mujoco.core.metrics import deployment_kl, regret, regret_by_start, reward_l2
from cirl_mujoco.core.solvers.mdp import rollout, value_iteration
from cirl_mujoco.domains.goal_reaching.navigation import grid_mdp

W, H, T = 3, 3, 3


@pytest.fixture(scope="module")
def case():
    rng = np.random.default_rng(5)
    return (
        grid_mdp(W, H),
        torch.as_tensor(rng.uniform(-1, 1, (3, W * H))),
        torch.as_tensor(rng.uniform(-1, 1, (3, W * H))),
    )


@pytest.mark.parametrize("rationality", [0.5, 2.0])
def test_kl_equals_the_kl_of_explicit_path_distributions(case, rationality):
    mdp, true, est = case
    got = deployment_kl(mdp, true, est, T, rationality)
    for b in range(3):
        total = 0.0
        for s in range(W * H):
            paths = all_paths(W, H, s, T)
            p = path_distribution(true[b].numpy(), paths, rationality)
            q = path_distribution(est[b].numpy(), paths, rationality)
            total += np.sum(p * np.log(p / q)) / (W * H)
        assert got[b].item() == pytest.approx(total, rel=1e-10, abs=1e-13)


def test_kl_is_zero_for_the_same_reward_and_positive_otherwise(case):
    mdp, true, est = case
    assert torch.all(deployment_kl(mdp, true, true, T, 1.0).abs() < 1e-13)
    assert torch.all(deployment_kl(mdp, true, est, T, 1.0) > 1e-3)


def test_regret_is_best_path_value_minus_value_of_the_plan_for_the_estimate(case):
    mdp, true, est = case
    by_start = regret_by_start(mdp, true, est, T)
    plan = value_iteration(mdp, est, T).policy
    for b in range(3):
        r = true[b].numpy()
        for s in range(W * H):
            best = max(r[list(p[1:])].sum() for p in all_paths(W, H, s, T))
            path = rollout(mdp, plan[:, b : b + 1], torch.tensor([s]))[0]
            assert by_start[b, s].item() == pytest.approx(best - r[path[1:].numpy()].sum(), abs=1e-12)
    np.testing.assert_allclose(regret(mdp, true, est, T).numpy(), by_start.mean(dim=1).numpy())
    assert torch.all(by_start >= -1e-12) and torch.any(by_start > 1e-6)


def test_regret_is_zero_for_the_true_reward_or_any_positive_rescaling(case):
    mdp, true, _ = case
    assert torch.all(regret(mdp, true, true, T).abs() < 1e-12)
    assert torch.all(regret(mdp, true, 3.0 * true, T).abs() < 1e-12)


def test_l2_is_the_euclidean_distance_over_cells(case):
    _, true, est = case
    np.testing.assert_allclose(reward_l2(true, est).numpy(), np.linalg.norm((est - true).numpy(), axis=1))
