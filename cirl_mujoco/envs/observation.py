"""The robot's observation of a finite-game task as fixed-shape integers, and its bounds.

An Observation (agents/protocol.py) holds Nones where physics showed nothing; environments need
fixed types, so None becomes -1: state -1 (no abstract state matched), human_action -1 (none
recognisable, or t = 0), robot_action -1 (t = 0).
"""

from __future__ import annotations

import numpy as np

from cirl_mujoco.agents.protocol import Observation
from cirl_mujoco.core.game import CIRLGame

FIELDS = ("t", "state", "human_action", "robot_action")


def encode(observation: Observation) -> dict[str, np.int64]:
    def value(x):
        return np.int64(-1 if x is None else x)

    return {
        "t": np.int64(observation.t),
        "state": value(observation.state),
        "human_action": value(observation.human_action),
        "robot_action": value(observation.robot_action),
    }


def bounds(game: CIRLGame) -> dict[str, tuple[int, int]]:
    """(minimum, maximum) of every field, inclusive."""
    return {
        "t": (0, game.horizon),
        "state": (-1, game.num_states - 1),
        "human_action": (-1, game.num_human_actions - 1),
        "robot_action": (-1, game.num_robot_actions - 1),
    }
