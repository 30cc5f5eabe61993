"""How well R learned θ: regret, trajectory-distribution KL, squared parameter distance and the
reward map's ℓ2 (docs/theory.md §8).

Regret and KL are computed exactly, batched over trials, for R's deployment phase: R starts in a
state drawn uniformly from the grid and acts for the deployment horizon. Regret is what R loses, in
true reward, by acting optimally for θ̂ instead of θ_GT; the KL compares the MaxEnt path
distributions the two rewards induce, exactly by the chain rule
Σ_t E_{s_t}[KL(π_GT,t(·|s_t) ‖ π̂_t(·|s_t))] rather than by sampling. The paper's third measure is
the squared distance between the parameters, ‖θ_GT − θ̂‖²; the reward map's ℓ2, ‖r̂ − r_GT‖₂ over
every cell, is a different measure (it weighs each θ coordinate by how much of the grid its RBF
covers) and is kept beside it.
"""

from __future__ import annotations

import torch

from cirl_mujoco.core.solvers.mdp import (
    DeterministicMDP,
    evaluate_policy,
    soft_value_iteration,
    state_visitation,
    value_iteration,
)


def _uniform(mdp: DeterministicMDP, batch: int) -> torch.Tensor:
    return torch.full((batch, mdp.num_states), 1.0 / mdp.num_states, dtype=torch.float64, device=mdp.device)


def regret_by_start(
    mdp: DeterministicMDP, true_reward: torch.Tensor, estimated_reward: torch.Tensor, horizon: int
) -> torch.Tensor:
    """V*_GT(s) − V^{π̂}_GT(s) [B, S], π̂ optimal for the estimated reward (lowest action among ties)."""
    best = value_iteration(mdp, true_reward, horizon).value[0]
    chosen = value_iteration(mdp, estimated_reward, horizon).policy
    return best - evaluate_policy(mdp, true_reward, chosen)[0]


def regret(
    mdp: DeterministicMDP, true_reward: torch.Tensor, estimated_reward: torch.Tensor, horizon: int
) -> torch.Tensor:
    """Expected regret [B] over a uniformly random deployment start."""
    return regret_by_start(mdp, true_reward, estimated_reward, horizon).mean(dim=1)


def deployment_kl(
    mdp: DeterministicMDP,
    true_reward: torch.Tensor,
    estimated_reward: torch.Tensor,
    horizon: int,
    rationality: float,
) -> torch.Tensor:
    """KL(P_GT ‖ P̂) [B] between the MaxEnt (rationality λ) path distributions, uniform start.

    The start distribution is shared, so only the per-step policy terms contribute; invalid actions
    have zero probability under both and are left out of the sum (not 0·log(0/0)).
    """
    true_soft = soft_value_iteration(mdp, true_reward, horizon, rationality)
    est_soft = soft_value_iteration(mdp, estimated_reward, horizon, rationality)
    gap = torch.where(mdp.valid, true_soft.log_policy - est_soft.log_policy, torch.zeros(()))
    local = (true_soft.policy * gap).sum(dim=-1)
    visits = state_visitation(mdp, true_soft.policy, _uniform(mdp, true_reward.shape[0]))[:-1]
    return (visits * local).sum(dim=(0, 2))


def reward_l2(true_reward: torch.Tensor, estimated_reward: torch.Tensor) -> torch.Tensor:
    """‖r̂ − r_GT‖₂ [B] over all states (unsquared)."""
    return torch.linalg.vector_norm(estimated_reward - true_reward, dim=-1)


def theta_sq(true_theta: torch.Tensor, estimated_theta: torch.Tensor) -> torch.Tensor:
    """‖θ_GT − θ̂‖² [B]: the paper's squared distance between the reward parameters."""
    return ((estimated_theta - true_theta) ** 2).sum(dim=-1)
