"""Human models that are not optimal in different ways: the members of the population beside the
expert and the rational teacher (agents/population.py says why each is in).

  softmax   Boltzmann-noisy expert: P(a_H) ∝ exp(β · (Q*(a_H) − max Q*) / spread), Q* the
            full-information action values for θ and spread their range at that step (so β means
            the same at every state and on every task); on goal reaching, demonstration moves
            drawn from the MaxEnt policy of rationality β.
  noisy     ε-noisy: the expert's action, replaced by a uniformly random one with probability ε.
  myopic    best for the current step only: the a_H of the largest immediate reward for θ (goal
            reaching: the neighbouring cell of largest θᵀφ), blind to what comes after.
  fumbling  chooses as the expert does, but its hand proxy carries out a different, uniformly
            random action with probability `rate` (`episode.fumble_rate`): the wrong ingredient, the
            other tray, a slip of intent. The world (physics, or the abstraction) executes what the
            hand did, and executes it as well as any action; R sees what physics showed; results
            keep what H chose. This is not a hand that fails: a hand proxy that misses or drops its
            item is the scene's `scene.human.fumble_rate`, in physics, for every human model
            (sim/randomization.HandFumble; docs/physics.md). The two compose: a fumbling human
            with a fumbling hand chooses, slips to another action, and may then fail to carry it out.
Each draws from the human's own seeded stream (HumanInfo.seed), so an episode replays bit for bit.
"""

from __future__ import annotations

import numpy as np

from cirl_mujoco.agents.protocol import HumanInfo, Observation
from cirl_mujoco.errors import UserError


def _rng(info: HumanInfo, stream: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(info.seed, spawn_key=(stream,)))


def _check_probability(value: float, name: str) -> float:
    if not 0.0 <= value <= 1.0:
        raise UserError(f"{name} must lie in [0, 1], got {value}")
    return float(value)


class NoisyHuman:
    """With probability ε a uniformly random action, else `base`'s (which always acts, so its own
    tracking of the episode stays in step)."""

    def __init__(self, base, epsilon: float):
        self.base, self.epsilon = base, _check_probability(epsilon, "ε")

    def reset(self, info: HumanInfo) -> None:
        self.base.reset(info)
        self.rng, self.actions = _rng(info, 0x4E01), info.game.num_human_actions

    def act(self, observation: Observation) -> int:
        chosen = self.base.act(observation)
        return int(self.rng.integers(self.actions)) if self.rng.random() < self.epsilon else chosen


class FumblingHuman:
    """Chooses as `base` does; `slip(action)` is what its hand carries out (see the module docstring)."""

    def __init__(self, base, rate: float):
        self.base, self.rate = base, _check_probability(rate, "the fumble rate")

    def reset(self, info: HumanInfo) -> None:
        self.base.reset(info)
        self.rng, self.actions = _rng(info, 0x4602), info.game.num_human_actions

    def act(self, observation: Observation) -> int:
        return self.base.act(observation)

    def slip(self, action: int) -> int:
        if self.actions < 2 or self.rng.random() >= self.rate:
            return action
        other = int(self.rng.integers(self.actions - 1))
        return other + (other >= action)


# --- finite games (office supplies, ChefWorld) ------------------------------------------------------


class SoftmaxExpertHuman:
    """Boltzmann-noisy expert on a finite game: plays finite.softmax_policy(game, β)."""

    def __init__(self, beta: float):
        if not beta > 0:
            raise UserError(f"β must be > 0, got {beta}")
        self.beta = float(beta)

    def reset(self, info: HumanInfo) -> None:
        from cirl_mujoco.agents.finite import softmax_policy

        self.policy = softmax_policy(info.game, self.beta)  # [t][s, θ, a_H]
        self.theta, self.rng = info.theta_index, _rng(info, 0x5301)

    def act(self, observation: Observation) -> int:
        if observation.state is None or observation.t >= len(self.policy):
            return 0
        probs = self.policy[observation.t][observation.state, self.theta]
        return int(self.rng.choice(probs.size, p=probs))


class MyopicHuman:
    """The a_H of the largest immediate reward max_{a_R} R(s, a_H, a_R; θ) (ties: the task's order)."""

    def reset(self, info: HumanInfo) -> None:
        self.game, self.theta, self.preference = info.game, info.theta_index, info.human_tie_preference

    def act(self, observation: Observation) -> int:
        from cirl_mujoco.agents.finite import _first_best

        if observation.state is None:
            return 0
        immediate = self.game.reward[observation.state, :, :, self.theta].max(axis=1)
        return _first_best(immediate, self.preference)


# --- goal reaching ----------------------------------------------------------------------------------


class SoftmaxDemonstrator:
    """Demonstration moves drawn from the MaxEnt policy of rationality β for θ over the learning
    phase (core/solvers/mdp.soft_value_iteration); stays in deployment."""

    def __init__(self, beta: float):
        if not beta > 0:
            raise UserError(f"β must be > 0, got {beta}")
        self.beta = float(beta)

    def reset(self, info: HumanInfo) -> None:
        import torch

        from cirl_mujoco.core.solvers.mdp import soft_value_iteration

        self.view = view = info.game
        theta = torch.as_tensor([info.theta], dtype=torch.float64)
        self.policy = soft_value_iteration(view.mdp, view.rewards(theta), view.learning_steps, self.beta).policy
        self.rng = _rng(info, 0x5302)

    def act(self, observation: Observation) -> int:
        from cirl_mujoco.domains.goal_reaching.view import STAY

        if observation.t >= self.view.learning_steps:
            return STAY
        probs = self.policy[observation.t, 0, observation.state].numpy()
        return int(self.rng.choice(probs.size, p=probs / probs.sum()))


class MyopicDemonstrator:
    """Moves to the neighbouring cell (or stays) of largest θᵀφ, ties to the lowest move; stays in
    deployment."""

    def reset(self, info: HumanInfo) -> None:
        import torch

        self.view = view = info.game
        self.reward = view.rewards(torch.as_tensor([info.theta], dtype=torch.float64))[0].numpy()

    def act(self, observation: Observation) -> int:
        from cirl_mujoco.domains.goal_reaching.view import STAY

        view, cell = self.view, observation.state
        if observation.t >= view.learning_steps or cell is None:
            return STAY
        moves = [m for m in range(view.num_human_actions) if view.mdp.valid[cell, m]]
        return max(moves, key=lambda m: (self.reward[view.next_cell(cell, m)], -m))


# --- factories (the registry's names) ---------------------------------------------------------------


def softmax_human(beta: float = 10.0) -> SoftmaxExpertHuman:
    return SoftmaxExpertHuman(beta)


def noisy_human(epsilon: float = 0.2) -> NoisyHuman:
    from cirl_mujoco.agents.finite import expert_human

    return NoisyHuman(expert_human(), epsilon)


def fumbling_human(rate: float = 0.2) -> FumblingHuman:
    from cirl_mujoco.agents.finite import expert_human

    return FumblingHuman(expert_human(), rate)


def softmax_demonstrator(beta: float = 10.0) -> SoftmaxDemonstrator:
    return SoftmaxDemonstrator(beta)


def noisy_demonstrator(epsilon: float = 0.2) -> NoisyHuman:
    from cirl_mujoco.agents.navigation import expert_human

    return NoisyHuman(expert_human(), epsilon)


def fumbling_demonstrator(rate: float = 0.2) -> FumblingHuman:
    from cirl_mujoco.agents.navigation import expert_human

    return FumblingHuman(expert_human(), rate)
