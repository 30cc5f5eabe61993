"""The robot's view of every task registered with Gymnasium: `gymnasium.make("cirl_mujoco/<Task>-v<N>")`.

`register_all` runs when cirl_mujoco.envs is imported, which `import cirl_mujoco` does (Gymnasium
1.x loads no plug-ins by itself). Ids are the task specs' names in CamelCase: office-supplies-v1 ->
cirl_mujoco/OfficeSupplies-v1. Keyword arguments of gymnasium.make go to `CIRLGymEnv`: human,
physics, beta, overrides.
"""

from __future__ import annotations

import gymnasium
from gymnasium import spaces

from cirl_mujoco.envs.observation import ROBOT, observation_space
from cirl_mujoco.envs.robot_env import make

NAMESPACE = "cirl_mujoco"


class CIRLGymEnv(gymnasium.Env):
    """A Gymnasium Env over envs.robot_env.RobotEnvironment: observations are dicts of integers (the
    step, the state read back, H's last action as physics showed it, R's last action; -1 for none;
    in goal reaching also the RBF centres, a Box), actions R's abstract actions. `reset(seed=S)`
    restarts the episode sequence at seed S."""

    metadata = {"render_modes": []}

    def __init__(self, task: str, human=None, physics: bool = True, beta=None, overrides=None):
        self._env = make(task, human=human, physics=physics, seed=0, overrides=overrides, beta=beta)
        game = self._env.game
        self.observation_space = observation_space(game, ROBOT)
        self.action_space = spaces.Discrete(game.num_robot_actions)

    @property
    def task_info(self):
        """What R may know of the current episode (agents.protocol.TaskInfo, without θ)."""
        return self._env.robot_info

    def reset(self, *, seed: int | None = None, options=None):
        super().reset(seed=seed)
        if seed is not None:
            self._env.reseed(seed)
        return self._observation(self._env.reset()), {}

    def step(self, action):
        ts = self._env.step(int(action))
        return self._observation(ts), float(ts.reward), ts.last(), False, {}

    @staticmethod
    def _observation(ts) -> dict:
        return dict(ts.observation)


def gym_id(spec_name: str) -> str:
    """office-supplies-v1 -> cirl_mujoco/OfficeSupplies-v1."""
    base, _, version = spec_name.rpartition("-v")
    return f"{NAMESPACE}/{''.join(part.capitalize() for part in base.split('-'))}-v{version}"


def register_all() -> None:
    """Register every task spec."""
    from cirl_mujoco.domains.registry import describe_all

    rows, _ = describe_all()
    for row in rows:
        if gym_id(row["name"]) not in gymnasium.registry:
            gymnasium.register(id=gym_id(row["name"]), entry_point=CIRLGymEnv, kwargs={"task": row["name"]})

