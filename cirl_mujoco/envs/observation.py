"""What each agent observes of a task, as fixed-shape arrays, and the spaces they lie in.

An Observation (agents/protocol.py) holds Nones where physics showed nothing; environments need
fixed types, so None becomes -1: state -1 (no abstract state matched), human_action -1 (none
recognisable, or t = 0), robot_action -1 (t = 0). Goal reaching's observations also carry the
episode's RBF centres (common knowledge, [k, 2] in grid coordinates), and on every task the human's
carry θ: an index into a finite game's Θ, or goal reaching's θ vector in [−1, 1]^k. The spaces are
Gymnasium's; `dm_spec` gives dm_env's spec of the same space.
"""

from __future__ import annotations

import numpy as np
from dm_env import specs
from gymnasium import spaces

from cirl_mujoco.agents.protocol import Observation

HUMAN, ROBOT = "human", "robot"


def _is_navigation(game) -> bool:
    """Whether `game` is goal reaching's NavigationView (told by its centres: importing the class
    here would load torch with every `import cirl_mujoco`)."""
    return hasattr(game, "centres")


def bounds(game) -> dict[str, tuple[int, int]]:
    """(minimum, maximum) of every integer field, inclusive."""
    return {
        "t": (0, game.horizon),
        "state": (-1, game.num_states - 1),
        "human_action": (-1, game.num_human_actions - 1),
        "robot_action": (-1, game.num_robot_actions - 1),
    }


def observation_space(game, agent: str) -> spaces.Dict:
    """The space of what `agent` ("human" or "robot") observes of an episode of `game` (a CIRLGame or
    a NavigationView; every episode of a task has the same space)."""
    fields = {name: spaces.Discrete(hi - lo + 1, start=lo) for name, (lo, hi) in bounds(game).items()}
    if _is_navigation(game):
        top = np.broadcast_to([game.navigation.width - 1, game.navigation.height - 1], game.centres.shape)
        fields["centres"] = spaces.Box(0.0, top.astype(np.float64), dtype=np.float64)
        if agent == HUMAN:
            fields["theta"] = spaces.Box(-1.0, 1.0, (game.num_features,), dtype=np.float64)
    elif agent == HUMAN:
        fields["theta"] = spaces.Discrete(game.num_theta)
    return spaces.Dict(fields)


def encode(observation: Observation, game, theta=None) -> dict:
    """The observation as observation_space(game, ...)'s arrays: the robot's, or with θ the human's."""

    def value(x):
        return np.int64(-1 if x is None else x)

    out = {
        "t": np.int64(observation.t),
        "state": value(observation.state),
        "human_action": value(observation.human_action),
        "robot_action": value(observation.robot_action),
    }
    navigation = _is_navigation(game)
    if navigation:
        out["centres"] = np.array(game.centres, dtype=np.float64)
    if theta is not None:
        out["theta"] = np.array(theta, dtype=np.float64) if navigation else np.int64(theta)
    return out


def dm_spec(space, name: str):
    """dm_env's spec of a Discrete or Box space."""
    if isinstance(space, spaces.Discrete):
        return specs.BoundedArray((), np.int64, int(space.start), int(space.start + space.n - 1), name)
    return specs.BoundedArray(space.shape, space.dtype, space.low, space.high, name)
