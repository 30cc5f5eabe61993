"""The robot's view of a task as a dm_env.Environment, with the human model inside.

Each reset starts a new episode: its seed is the environment's seed plus the number of episodes
begun so far (so a fresh environment replays the same episodes), θ is drawn with that seed (from a
finite game's prior, or with goal reaching's trial; a finite game's θ may be fixed by `theta`), the
human model is reset with θ, and a fresh world is built (the physical scene with its seeded
randomization, or the abstract game). A step takes R's abstract action; the reward is H's reward as
the world paid it, the discount the game's.
"""

from __future__ import annotations

import dm_env
import numpy as np
from dm_env import specs

from cirl_mujoco.agents.protocol import TaskInfo
from cirl_mujoco.agents.registry import make_human
from cirl_mujoco.domains import registry
from cirl_mujoco.domains.spec import human_options
from cirl_mujoco.envs.observation import ROBOT, dm_spec, encode, observation_space
from cirl_mujoco.episode import Session
from cirl_mujoco.errors import UserError


def check_theta(task, theta: int | None) -> None:
    """A fixed θ is an index into a finite game's Θ; goal reaching's comes with each seed's trial."""
    if theta is None:
        return
    if task.family != "finite":
        raise UserError(f"{task.name} draws θ with each episode's trial from its seed: theta cannot be fixed")
    if not 0 <= theta < task.game.num_theta:
        raise UserError(f"theta index {theta} is outside 0..{task.game.num_theta - 1}")


class RobotEnvironment(dm_env.Environment):
    def __init__(self, task, human: str | object | None = None, physics: bool = True, seed: int = 0,
                 beta: float | None = None, theta: int | None = None):
        self.task, self.physics = task, bool(physics)
        name = task.config["episode"]["human"] if human is None else human
        if isinstance(name, str):
            options = human_options(task.config, name, task.beta_for(name, beta))
            self.human = make_human(name, family=task.family, **options)
        else:
            self.human = name
        check_theta(task, theta)
        self._seed, self._theta, self._episodes = int(seed), theta, 0
        self.session: Session | None = None
        self.robot_info: TaskInfo | None = None
        # The game as R sees it before any episode (every episode's has the same shape and spaces).
        self.game = task.info(self._seed).game

    def reseed(self, seed: int) -> None:
        """Start the episode sequence again from `seed`."""
        self._seed, self._episodes = int(seed), 0

    def reset(self) -> dm_env.TimeStep:
        seed = self._seed + self._episodes
        self._episodes += 1
        theta = self.task.sample_theta(seed) if self._theta is None else self._theta
        self.robot_info = self.task.info(seed)
        self.game = self.robot_info.game
        self.human.reset(self.task.human_info(seed, theta))
        world = self.task.new_world(seed, theta, self.physics)
        self.session = Session(self.game, world, self.human, theta)
        return dm_env.restart(encode(self.session.start(), self.game))

    def step(self, action) -> dm_env.TimeStep:
        if self.session is None or self.session.done:
            return self.reset()
        observation, reward, done = self.session.step(int(action))
        if done:
            return dm_env.termination(reward, encode(observation, self.game))
        return dm_env.transition(reward, encode(observation, self.game), discount=self.game.discount)

    def observation_spec(self):
        return {name: dm_spec(space, name) for name, space in observation_space(self.game, ROBOT).items()}

    def action_spec(self):
        return specs.DiscreteArray(self.game.num_robot_actions, dtype=np.int64, name="robot_action")


def make(task: str, human: str | object | None = None, physics: bool = True, seed: int = 0,
         overrides: dict | None = None, beta: float | None = None, theta: int | None = None) -> RobotEnvironment:
    """The robot's view of `task` (a spec name, as `cirl-mujoco list` shows) as a dm_env.Environment,
    with the human model `human` (a registry name or an object; default: the spec's) inside it.
    `physics=False` steps the abstract game instead of the MuJoCo scene."""
    return RobotEnvironment(registry.load(task, seed=seed, overrides=overrides), human, physics, seed, beta, theta)
