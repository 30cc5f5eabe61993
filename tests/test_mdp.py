"""Finite-horizon value iteration, hard and soft, against enumerating every path on tiny grids."""

import numpy as np
import pytest
import torch
from navigation_brute_force import all_paths, log_partition, path_distribution

from cirl_mujoco.core.solvers.mdp import (
    DeterministicMDP,
    evaluate_policy,
    expected_future,
    rollout,
    soft_value_iteration,
    state_visitation,
    value_iteration,
)
from cirl_mujoco.domains.goal_reaching.navigation import grid_mdp

W, H, T = 3, 3, 3


@pytest.fixture(scope="module")
def mdp():
    return grid_mdp(W, H)


@pytest.fixture(scope="module")
def rewards():
    return torch.as_tensor(np.random.default_rng(7).uniform(-1, 1, size=(4, W * H)))


def test_grid_moves_follow_the_action_names(mdp):
    centre = 4  # (x, y) = (1, 1)
    assert mdp.next_state[centre].tolist() == [7, 1, 5, 3, 4]  # N = +y, S, E, W, no-op
    assert mdp.valid[0].tolist() == [True, False, True, False, True]  # corner (0, 0): no S, no W


@pytest.mark.parametrize("rationality", [0.3, 1.0, 4.0])
def test_soft_value_is_the_log_partition_over_all_paths(mdp, rewards, rationality):
    soft = soft_value_iteration(mdp, rewards, T, rationality)
    for b in range(rewards.shape[0]):
        for s in range(W * H):
            expected = log_partition(rewards[b].numpy(), all_paths(W, H, s, T), rationality)
            assert soft.value[0, b, s].item() == pytest.approx(expected, abs=1e-12)


def test_soft_policy_draws_each_path_with_its_maxent_probability(mdp, rewards):
    rationality = 1.7
    soft = soft_value_iteration(mdp, rewards, T, rationality)
    start = 0
    paths = all_paths(W, H, start, T)
    for b in range(rewards.shape[0]):
        expected = path_distribution(rewards[b].numpy(), paths, rationality)
        got = []
        for p in paths:
            prob = 1.0
            for t in range(T):
                action = next(
                    a for a in range(5) if mdp.valid[p[t], a] and mdp.next_state[p[t], a] == p[t + 1]
                )
                prob *= soft.policy[t, b, p[t], action].item()
            got.append(prob)
        np.testing.assert_allclose(got, expected, rtol=1e-10)
        assert sum(got) == pytest.approx(1.0, abs=1e-12)


def test_invalid_actions_get_no_probability(mdp, rewards):
    soft = soft_value_iteration(mdp, rewards, T, 1.0)
    assert torch.all(soft.policy[:, :, ~mdp.valid] == 0)


def test_visitation_and_expected_future_match_path_marginals(mdp, rewards):
    rationality, start = 0.8, 4
    soft = soft_value_iteration(mdp, rewards, T, rationality)
    initial = torch.zeros(rewards.shape[0], W * H, dtype=torch.float64)
    initial[:, start] = 1.0
    visits = state_visitation(mdp, soft.policy, initial)
    features = torch.eye(W * H, dtype=torch.float64).expand(rewards.shape[0], -1, -1)
    future = expected_future(mdp, soft.policy, features)
    paths = all_paths(W, H, start, T)
    for b in range(rewards.shape[0]):
        prob = path_distribution(rewards[b].numpy(), paths, rationality)
        for t in range(T + 1):
            marginal = np.zeros(W * H)
            for p, q in zip(paths, prob, strict=True):
                marginal[p[t]] += q
            np.testing.assert_allclose(visits[t, b].numpy(), marginal, atol=1e-12)
        # G_0(start) = E[Σ_{t ≥ 1} 1{s_t = ·}] = Σ_t marginal_t
        occupancy = visits[1:, b].sum(dim=0).numpy()
        np.testing.assert_allclose(future[0, b, start].numpy(), occupancy, atol=1e-12)


def test_hard_value_iteration_finds_the_best_path_and_its_value(mdp, rewards):
    solution = value_iteration(mdp, rewards, T)
    starts = torch.arange(W * H).repeat(rewards.shape[0], 1)
    for b in range(rewards.shape[0]):
        r = rewards[b].numpy()
        for s in range(W * H):
            best = max(r[list(p[1:])].sum() for p in all_paths(W, H, s, T))
            assert solution.value[0, b, s].item() == pytest.approx(best, abs=1e-12)
        path = rollout(mdp, solution.policy[:, b : b + 1].expand(-1, W * H, -1).contiguous(), starts[b])
        earned = r[path[:, 1:].numpy()].sum(axis=1)
        np.testing.assert_allclose(earned, solution.value[0, b].numpy(), atol=1e-12)
    np.testing.assert_allclose(evaluate_policy(mdp, rewards, solution.policy), solution.value, atol=1e-12)


def test_ties_go_to_the_lowest_action():
    mdp = grid_mdp(W, H)
    flat = torch.zeros(1, W * H, dtype=torch.float64)
    policy = value_iteration(mdp, flat, 2).policy
    assert torch.all(policy[:, 0, 4] == 0)  # N first
    assert torch.all(policy[:, 0, 7] == 1)  # top row: N unavailable, S next


def test_a_worse_policy_evaluates_lower(mdp, rewards):
    best = value_iteration(mdp, rewards, T)
    stay = torch.full_like(best.policy, 4)
    assert torch.all(evaluate_policy(mdp, rewards, stay)[0] <= best.value[0] + 1e-12)
    assert torch.any(evaluate_policy(mdp, rewards, stay)[0] < best.value[0] - 1e-6)


def test_batch_elements_are_solved_independently(mdp, rewards):
    together = soft_value_iteration(mdp, rewards, T, 1.0).value
    for b in range(rewards.shape[0]):
        alone = soft_value_iteration(mdp, rewards[b : b + 1], T, 1.0).value
        np.testing.assert_allclose(together[:, b], alone[:, 0], rtol=0, atol=1e-13)


def test_bad_inputs_are_rejected(mdp, rewards):
    with pytest.raises(ValueError, match="no valid action"):
        DeterministicMDP.from_arrays(np.zeros((2, 1), int), np.array([[True], [False]]))
    with pytest.raises(ValueError, match="rationality"):
        soft_value_iteration(mdp, rewards, T, 0.0)
    with pytest.raises(ValueError, match="reward must be"):
        value_iteration(mdp, rewards[:, :5], T)
