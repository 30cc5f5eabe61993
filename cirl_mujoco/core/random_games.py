"""Random finite CIRL games with dense stochastic transitions, for tests and the solver benchmark.

Every (s, a_H, a_R) leads to every state with a uniformly drawn probability, rewards are uniform in
[0, 1), and P0 is uniform random over (s, θ): games with no structure for a solver to exploit, where
the upper envelope of the value function is large (the hard case of issue 9).
"""

from __future__ import annotations

import numpy as np

from cirl_mujoco.core.game import CIRLGame


def stochastic_game(
    seed: int,
    states: int = 3,
    human_actions: int = 3,
    robot_actions: int = 2,
    theta: int = 3,
    horizon: int = 3,
    discount: float = 0.9,
) -> CIRLGame:
    """The random game drawn by `seed` (the same seed gives the same game, bit for bit)."""
    rng = np.random.default_rng(seed)
    T = rng.random((states, human_actions, robot_actions, states))
    T /= T.sum(axis=-1, keepdims=True)
    R = rng.random((states, human_actions, robot_actions, theta))
    P0 = rng.random((states, theta))
    return CIRLGame(T, R, P0 / P0.sum(), discount, horizon)
