"""The robot's view of a task as a dm_env.Environment, with the human model inside.

Each reset starts a new episode: its index in the split (train by default, splits.py) is the
environment's seed plus the number of episodes begun so far (so a fresh environment replays the
same episodes), its root seed is that index's in the split, θ is drawn with the root (from a
finite game's prior, or with goal reaching's trial; a finite game's θ may be fixed by `theta`), the
human model is reset with θ, and a fresh world is built (the physical scene with its seeded
randomization, or the abstract game). A step takes R's abstract action; the reward is H's reward as
the world paid it, the discount the game's.
"""

from __future__ import annotations

import dm_env
import numpy as np
from dm_env import specs

from cirl_mujoco.agents import population
from cirl_mujoco.agents.protocol import TaskInfo
from cirl_mujoco.agents.registry import make_human
from cirl_mujoco.domains import registry
from cirl_mujoco.domains.spec import human_options
from cirl_mujoco.envs.observation import ROBOT, dm_spec, encode, observation_space
from cirl_mujoco.episode import Session
from cirl_mujoco.errors import UserError
from cirl_mujoco.splits import MAX_INDEX, agent_seed, check_index, check_split, episode_seed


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
                 beta: float | None = None, theta: int | None = None, split: str = "train"):
        self.task, self.physics, self.split = task, bool(physics), check_split(split)
        name = task.config["episode"]["human"] if human is None else human
        self._beta, self._humans = beta, {}
        # A name is resolved every episode as evaluate resolves it (agents/population.py): a population
        # plays the member the episode's own population stream draws, a member's name that member,
        # any other name the registry's model. Resolving it once here refuses a bad name up front.
        self._human_name = name if isinstance(name, str) else None
        self.human = self._resolved(0) if self._human_name is not None else name
        # Only a population's member depends on the episode (its population stream): any other name
        # is the same model every episode, and its seed is not computed.
        self._drawn = self._human_name is not None and population.joined(self._human_name) is not None
        check_theta(task, theta)
        self._seed, self._theta, self._episodes = int(seed), theta, 0
        self.session: Session | None = None
        self.robot_info: TaskInfo | None = None
        self._root = self._episode_theta = None  # the current episode's (for a render of the abstraction)
        # The game as R sees it before any episode (every episode's has the same shape and spaces).
        self.game = task.info(self._seed).game

    def _resolved(self, population_seed: int):
        name, beta, _ = population.resolve(self.task.family, self._human_name, self._beta, population_seed)
        return self._human(name, beta)

    def _human(self, name: str, beta=None):
        """The registry's human model `name` (one object per name and β, reset every episode)."""
        beta = self._beta if beta is None else beta
        if (name, beta) not in self._humans:
            options = human_options(self.task.config, name, self.task.beta_for(name, beta))
            self._humans[(name, beta)] = make_human(name, family=self.task.family, **options)
        return self._humans[(name, beta)]

    def reseed(self, seed: int) -> None:
        """Start the episode sequence again from `seed`."""
        self._seed, self._episodes = int(seed), 0

    def reset(self) -> dm_env.TimeStep:
        self.begin()
        return dm_env.restart(encode(self.session.observation, self.game))

    def next_root(self) -> int:
        """The root seed of the next episode, counted as begun."""
        seed = episode_seed(self.split, check_index(self._seed + self._episodes))
        self._episodes += 1
        return seed

    def upcoming_roots(self, count: int) -> list[int]:
        """The root seeds of the next `count` episodes (fewer at the end of the index range), not begun."""
        first = self._seed + self._episodes
        return [episode_seed(self.split, i) for i in range(first, min(first + count, MAX_INDEX))]

    def episode_theta(self, root: int):
        """θ of the episode `root`: drawn with it, or the one fixed."""
        return self.task.sample_theta(root) if self._theta is None else self._theta

    def human_of(self, root: int):
        """The human model of the episode `root` (a population's member drawn from its stream)."""
        if self._drawn:
            self.human = self._resolved(agent_seed(root, "population"))
        return self.human

    def begin(self) -> None:
        """Start the next episode (reset without dm_env's TimeStep: what the Gymnasium view uses)."""
        seed = self.next_root()
        theta = self.episode_theta(seed)
        self._root, self._episode_theta = seed, theta  # for a render of the abstraction's scene only
        self.robot_info = self.task.info(seed)
        self.game = self.robot_info.game
        self.human_of(seed).reset(self.task.human_info(seed, theta))
        world = self.task.new_world(seed, theta, self.physics)
        self.session = Session(self.game, world, self.human, theta)
        self.session.start()

    def step(self, action) -> dm_env.TimeStep:
        if self.session is None or self.session.done:
            return self.reset()
        observation, reward, done = self.session.step(int(action))
        if done:
            return dm_env.termination(reward, encode(observation, self.game))
        return dm_env.transition(reward, encode(observation, self.game), discount=self.game.discount)

    def physical_world(self):
        """The current episode's world in physics: the session's own, or on the abstraction one built
        for the episode's seed and θ as it starts (what a render of the abstraction shows)."""
        if self.physics:
            return self.session.world
        return self.task.new_world(self._root, self._episode_theta, physics=True)

    def observation_spec(self):
        return {name: dm_spec(space, name) for name, space in observation_space(self.game, ROBOT).items()}

    def action_spec(self):
        return specs.DiscreteArray(self.game.num_robot_actions, dtype=np.int64, name="robot_action")


def make(task: str, human: str | object | None = None, physics: bool = True, seed: int = 0,
         overrides: dict | None = None, beta: float | None = None, theta: int | None = None,
         split: str = "train") -> RobotEnvironment:
    """The robot's view of `task` (a spec name, as `cirl-mujoco list` shows) as a dm_env.Environment,
    with the human model `human` (a registry name, a population member's name, "population" for a
    member drawn per episode as evaluate draws it, or an object; default: the spec's) inside it.
    `physics=False` steps the abstract game instead of the MuJoCo scene; `split` is the seed split
    the episodes come from (splits.py: train, validation, or test without its key)."""
    return RobotEnvironment(registry.load(task, seed=seed, overrides=overrides), human, physics, seed, beta, theta,
                            split)
