"""`BeliefObservation`: the exact Bayesian belief over θ as features, for a learner on a finite game.

A policy that must infer θ from a history of moves has to learn Bayes' rule first. On a finite game
(office, ChefWorld) the belief is computable exactly, so this wrapper adds it to the observation as
`belief`, a Box [|Θ|] of probabilities: the posterior that a built-in robot holds after the same
observations (the `bayes` robot's by default: H Boltzmann-rational with β 5 in units of the spread
of its action values, physics' execution noise ε from TaskInfo; `model="irl"` assumes an expert
H instead). It is computed from what R observed only, never from θ. Goal reaching's Θ is
continuous, so the wrapper refuses it.

    env = BeliefObservation(gymnasium.make("cirl_mujoco/ChefWorldTrio-v1", physics=False))
"""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium import spaces

from cirl_mujoco.agents.registry import make_robot
from cirl_mujoco.errors import UserError

MODELS = ("bayes", "irl")


class BeliefObservation(gymnasium.ObservationWrapper, gymnasium.utils.RecordConstructorArgs):
    def __init__(self, env: gymnasium.Env, model: str = "bayes"):
        gymnasium.utils.RecordConstructorArgs.__init__(self, model=model)
        gymnasium.ObservationWrapper.__init__(self, env)
        if model not in MODELS:
            raise UserError(f"belief model must be one of {', '.join(MODELS)}, got {model!r}")
        game = env.unwrapped._env.game
        if not hasattr(game, "theta_values"):
            raise UserError("BeliefObservation needs a finite Θ (office, ChefWorld); goal reaching's is continuous")
        self._tracker = make_robot(model, family="finite")
        self.observation_space = spaces.Dict({
            **env.observation_space.spaces,
            "belief": spaces.Box(0.0, 1.0, (game.num_theta,), dtype=np.float64),
        })

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._tracker.reset(self.env.unwrapped.task_info)
        return self._with_belief(obs), info

    def observation(self, observation):
        return self._with_belief(observation)

    def _with_belief(self, observation: dict) -> dict:
        """The observation and the tracker's belief after it (at the episode's end: the belief of R's
        last decision, for no decision follows)."""
        episodes = self.env.unwrapped.episodes
        if not episodes.done:
            self._tracker.act(episodes.observation)  # the tracker's own Bayes update, on what R saw
        return {**observation, "belief": np.clip(self._tracker.belief.probs, 0.0, 1.0).astype(np.float64)}
