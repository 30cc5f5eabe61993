"""The two-agent view of a task as a PettingZoo ParallelEnv: agents "human" and "robot".

Both act every step, as in a CIRL game; the world (physics, or the abstract game) executes the
joint action (in goal reaching, H's move while H demonstrates, R's after). Each agent sees what CIRL
lets it see: the robot the step, the state read back from physics, H's last action as physics
showed it and its own last action (and in goal reaching the episode's RBF centres); the human the
same and θ (`theta`: an index into a finite game's theta_values, or goal reaching's θ vector). Both
are paid H's reward as the world paid it. An episode's seed is the environment's seed plus the
episodes begun (reset(seed=S) restarts at S), and θ is drawn with it (envs/robot_env.py).
"""

from __future__ import annotations

import functools

from gymnasium import spaces
from pettingzoo import ParallelEnv

from cirl_mujoco.domains import registry
from cirl_mujoco.envs.observation import HUMAN, ROBOT, encode, observation_space
from cirl_mujoco.episode import Session


class TwoAgentEnv(ParallelEnv):
    metadata = {"name": "cirl_mujoco_two_agent_v1", "render_modes": []}

    def __init__(self, task: str, physics: bool = True, seed: int = 0, overrides: dict | None = None):
        self.task = registry.load(task, seed=seed, overrides=overrides)
        self.physics = bool(physics)
        self.possible_agents = [HUMAN, ROBOT]
        self.agents: list[str] = []
        self._seed, self._episodes = int(seed), 0
        self._session: Session | None = None
        self._theta = None
        # The game as the agents see it before any episode (every episode's has the same spaces).
        self.game = self.task.info(self._seed).game

    @functools.cache  # noqa: B019 - one space object per agent, as PettingZoo asks
    def observation_space(self, agent: str) -> spaces.Dict:
        return observation_space(self.game, agent)

    @functools.cache  # noqa: B019
    def action_space(self, agent: str) -> spaces.Discrete:
        return spaces.Discrete(self.game.num_human_actions if agent == HUMAN else self.game.num_robot_actions)

    def reset(self, seed: int | None = None, options=None):
        if seed is not None:
            self._seed, self._episodes = int(seed), 0
        episode_seed = self._seed + self._episodes
        self._episodes += 1
        self._theta = self.task.sample_theta(episode_seed)
        self.game = self.task.info(episode_seed).game
        world = self.task.new_world(episode_seed, self._theta, self.physics)
        self._session = Session(self.game, world, None, self._theta)
        self.agents = list(self.possible_agents)
        return self._observations(self._session.start()), {a: {} for a in self.agents}

    def step(self, actions: dict):
        if not self.agents:
            raise RuntimeError("the episode is over (or not started): call reset() first")
        observation, reward, done = self._session.step(int(actions[ROBOT]), int(actions[HUMAN]))
        agents = list(self.agents)
        if done:
            self.agents = []
        return (
            self._observations(observation),
            {a: float(reward) for a in agents},
            {a: done for a in agents},
            {a: False for a in agents},
            {a: {} for a in agents},
        )

    def _observations(self, observation) -> dict:
        return {HUMAN: encode(observation, self.game, self._theta), ROBOT: encode(observation, self.game)}
