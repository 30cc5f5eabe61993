"""Finite-horizon backward induction over the states reachable from P0.

Every solver here backs up α-vector sets from the last step to the first. Only the (t, s) pairs that
some joint action sequence can reach from the support of P0 matter for the value under P0 or for any
episode the game allows, so the sweep visits those alone: in turn-based games like ChefWorld most of
the state space is unreachable early in the horizon.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from cirl_mujoco.core.game import CIRLGame
from cirl_mujoco.core.solvers.alpha import AlphaSet

Backup = Callable[[int, dict[int, AlphaSet]], AlphaSet]


def reachable_states(game: CIRLGame) -> list[np.ndarray]:
    """For t = 0..horizon-1, the sorted indices of the states reachable at step t."""
    successors = (game.transition > 0).any(axis=(1, 2))
    frontier = game.initial.sum(axis=1) > 0
    layers = []
    for _ in range(game.horizon):
        layers.append(np.flatnonzero(frontier))
        frontier = successors[frontier].any(axis=0)
    return layers


def backward_induction(game: CIRLGame, backup: Backup) -> list[dict[int, AlphaSet]]:
    """sets[t][s] = backup(s, sets[t+1]) for reachable (t, s); sets at the horizon are the zero vector."""
    terminal = AlphaSet.terminal(game.num_theta, game.num_human_actions)
    layers = reachable_states(game)
    after = {s: terminal for s in range(game.num_states)}
    sets: list[dict[int, AlphaSet]] = [{} for _ in layers]
    for t in range(game.horizon - 1, -1, -1):
        sets[t] = {int(s): backup(int(s), after) for s in layers[t]}
        after = sets[t]
    return sets


def initial_value(game: CIRLGame, first: dict[int, AlphaSet]) -> float:
    """Σ_s0 max_α Σ_θ P0(s0, θ) α(θ): the optimal expected return under P0."""
    return float(
        sum(np.max(first[s].vectors @ game.initial[s]) for s in np.flatnonzero(game.initial.sum(axis=1) > 0))
    )
