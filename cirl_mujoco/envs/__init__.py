"""Every task as an environment, in the ecosystem's own forms, all thin adapters over episode.Session.

- `make(task, human=..., physics=True, seed=...)`: the robot's view as a `dm_env.Environment`, with
  the human model inside it: actions are R's abstract actions, observations what R may know (the
  step, the abstract state read back from physics, what H did as physics showed it, R's previous
  action; in goal reaching also the episode's RBF centres), rewards what physics paid
  (envs/robot_env.py);
- the same registered with Gymnasium as `cirl_mujoco/<Task>-v<N>` (envs/gym_env.py);
- the two-agent view as a PettingZoo `ParallelEnv`: agents "human" (sees θ) and "robot"
  (envs/two_agent.py).
"""

from cirl_mujoco.envs.gym_env import register_all
from cirl_mujoco.envs.robot_env import RobotEnvironment, make

register_all()

__all__ = ["RobotEnvironment", "make"]
