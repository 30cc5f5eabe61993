"""Any finite CIRL game as an environment in the ecosystem's own forms.

`CIRLEnvironment` is a dm_env.Environment whose step takes the joint action (a_H, a_R) and returns
a `dm_env.TimeStep` with the shared reward; `TwoAgentCIRL` wraps it in the PettingZoo parallel
API (agents "human" and "robot", per-agent observations, rewards, terminations) without importing
pettingzoo. H's observation includes θ; R's never does: it gets the state and H's last action,
which is exactly the information structure of the CIRL game (PAPERS.md §1).
"""

from __future__ import annotations

import dm_env
import numpy as np
from dm_env import specs

from cirl_mujoco.core.game import CIRLGame

HUMAN, ROBOT = "human", "robot"


class CIRLEnvironment(dm_env.Environment):
    """The joint two-player step of a CIRLGame; (s0, θ) are drawn from P0 at each reset."""

    def __init__(self, game: CIRLGame, seed: int = 0, theta_index: int | None = None):
        if theta_index is not None and not 0 <= theta_index < game.num_theta:
            raise ValueError(f"theta index {theta_index} is outside 0..{game.num_theta - 1}")
        self.game = game
        self._rng = np.random.default_rng(seed)
        self._fixed_theta = theta_index
        self._state = self._theta = self._t = 0
        self._last_human_action = -1
        self._needs_reset = True

    def reseed(self, seed: int) -> None:
        """Start a fresh random stream for the (s0, θ) draws and transitions."""
        self._rng = np.random.default_rng(seed)

    def reset(self) -> dm_env.TimeStep:
        g = self.game
        if self._fixed_theta is None:
            flat = self._rng.choice(g.initial.size, p=g.initial.ravel())
            self._state, self._theta = np.unravel_index(flat, g.initial.shape)
        else:
            self._theta = self._fixed_theta
            column = g.initial[:, self._theta]
            if column.sum() <= 0:
                raise ValueError(f"theta index {self._theta} has zero prior probability")
            self._state = self._rng.choice(g.num_states, p=column / column.sum())
        self._t, self._last_human_action, self._needs_reset = 0, -1, False
        return dm_env.restart(self._observation())

    def step(self, action) -> dm_env.TimeStep:
        if self._needs_reset:
            return self.reset()
        a_h, a_r = (int(a) for a in action)
        g = self.game
        if not (0 <= a_h < g.num_human_actions and 0 <= a_r < g.num_robot_actions):
            raise ValueError(f"joint action {(a_h, a_r)} is outside the game's action sets")
        reward = float(g.reward[self._state, a_h, a_r, self._theta])
        self._state = int(self._rng.choice(g.num_states, p=g.transition[self._state, a_h, a_r]))
        self._t += 1
        self._last_human_action = a_h
        if self._t >= g.horizon:
            self._needs_reset = True
            return dm_env.termination(reward, self._observation())
        return dm_env.transition(reward, self._observation(), discount=g.discount)

    def _observation(self) -> dict:
        return {
            "state": np.int64(self._state),
            "t": np.int64(self._t),
            "theta": np.int64(self._theta),
            "last_human_action": np.int64(self._last_human_action),
        }

    def observation_spec(self):
        g = self.game
        return {
            "state": specs.BoundedArray((), np.int64, 0, g.num_states - 1, "state"),
            "t": specs.BoundedArray((), np.int64, 0, g.horizon, "t"),
            "theta": specs.BoundedArray((), np.int64, 0, g.num_theta - 1, "theta"),
            "last_human_action": specs.BoundedArray((), np.int64, -1, g.num_human_actions - 1, "last_human_action"),
        }

    def action_spec(self):
        g = self.game
        return specs.BoundedArray(
            (2,), np.int64, [0, 0], [g.num_human_actions - 1, g.num_robot_actions - 1], "joint_action"
        )


class TwoAgentCIRL:
    """PettingZoo parallel-API view: each agent sees only what CIRL lets it see."""

    possible_agents = (HUMAN, ROBOT)

    def __init__(self, game: CIRLGame, seed: int = 0, theta_index: int | None = None):
        self._env = CIRLEnvironment(game, seed, theta_index)
        self.agents: list[str] = []

    def reset(self, seed: int | None = None, options=None):
        if seed is not None:
            self._env.reseed(seed)
        ts = self._env.reset()
        self.agents = list(self.possible_agents)
        return self._split(ts.observation), {a: {} for a in self.agents}

    def step(self, actions: dict):
        if not self.agents:
            raise RuntimeError("the episode is over (or not started): call reset() first")
        ts = self._env.step((actions[HUMAN], actions[ROBOT]))
        done = ts.last()
        obs = self._split(ts.observation)
        rewards = {a: float(ts.reward) for a in self.possible_agents}
        terminations = {a: done for a in self.possible_agents}
        truncations = {a: False for a in self.possible_agents}
        if done:
            self.agents = []
        return obs, rewards, terminations, truncations, {a: {} for a in self.possible_agents}

    @staticmethod
    def _split(observation: dict) -> dict:
        shared = {k: int(observation[k]) for k in ("state", "t", "last_human_action")}
        return {HUMAN: {**shared, "theta": int(observation["theta"])}, ROBOT: shared}
