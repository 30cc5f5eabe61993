"""What a learning robot observes: everything R is entitled to so far, as fixed-size arrays.

R sees one Observation a step (agents/protocol.py); inferring θ needs all of them. `History` keeps
them and encodes the lot in one Gymnasium space that every Stable-Baselines3 policy and
`gymnasium.wrappers.FlattenObservation` accept (no negative Discrete starts):

  t               Discrete(horizon + 1): the step.
  state           Discrete(|S| + 1): 0 when physics matched no abstract state, else state + 1.
  human_actions   MultiDiscrete([|A_H| + 1] * horizon): entry j is H's action at step j as physics
                  showed it, + 1; 0 for steps not played yet, or whose change matched no H action.
  robot_actions   MultiDiscrete([|A_R| + 1] * horizon): R's own actions the same way.
  centres         (goal reaching only) Box [k, 2]: the episode's RBF centres, common knowledge.

θ is never in it. The Gymnasium environment (envs/gym_env.py) and a learned robot playing through
the plug-in protocol (agents/learned.py) build their observations with this one class, so a policy
sees the same arrays in training and when it is scored.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from cirl_mujoco.agents.protocol import Observation


def _is_navigation(game) -> bool:
    return hasattr(game, "centres")


class History:
    def __init__(self, game):
        self.game = game
        self.space = self._space(game)
        self.clear()

    @staticmethod
    def _space(game) -> spaces.Dict:
        horizon = game.horizon
        fields = {
            "t": spaces.Discrete(horizon + 1),
            "state": spaces.Discrete(game.num_states + 1),
            "human_actions": spaces.MultiDiscrete([game.num_human_actions + 1] * horizon),
            "robot_actions": spaces.MultiDiscrete([game.num_robot_actions + 1] * horizon),
        }
        if _is_navigation(game):
            top = np.broadcast_to([game.navigation.width - 1, game.navigation.height - 1], game.centres.shape)
            fields["centres"] = spaces.Box(0.0, top.astype(np.float64), dtype=np.float64)
        return spaces.Dict(fields)

    def begin(self, game, state: int | None) -> None:
        """A new episode of `game` (goal reaching's centres change with each) starting in `state`."""
        self.game = game
        self.clear()
        self.state = 0 if state is None else state + 1

    def clear(self) -> None:
        horizon = self.game.horizon
        self.t, self.state = 0, 0
        self.human = np.zeros(horizon, dtype=np.int64)
        self.robot = np.zeros(horizon, dtype=np.int64)
        self._centres = np.array(self.game.centres, dtype=np.float64) if _is_navigation(self.game) else None

    def observe(self, observation: Observation) -> dict:
        """Take the step's observation in (a new episode at t = 0) and return the arrays."""
        if observation.t == 0:
            self.begin(self.game, observation.state)
        else:
            self.record(observation.t, observation.state, observation.human_action, observation.robot_action)
        return self.arrays()

    def record(self, t: int, state: int | None, human_action: int | None, robot_action: int) -> None:
        """Step t's observation (t ≥ 1): the state reached and the moves of step t − 1."""
        self.human[t - 1] = 0 if human_action is None else human_action + 1
        self.robot[t - 1] = robot_action + 1
        self.t = t
        self.state = 0 if state is None else state + 1

    def arrays(self) -> dict:
        out = {"t": np.int64(self.t), "state": np.int64(self.state),
               "human_actions": self.human.copy(), "robot_actions": self.robot.copy()}
        if self._centres is not None:
            out["centres"] = self._centres.copy()
        return out

    @property
    def current_state(self) -> int | None:
        """The abstract state of the latest observation (None: physics matched none)."""
        return None if self.state == 0 else self.state - 1
