"""Which of R's actions are worth considering in each state: the action mask a learner is given.

In ChefWorld an agent that acts out of turn ruins the dish (domains/kitchen/game.py), and so does
an ingredient no recipe can take: the game goes to a sink from which nothing can be earned. A
learner that is not told so spends most of its samples discovering it. An action is masked at a
state when, whatever H does and whatever θ is, it pays nothing now and leads only to dead states
(states from which no reward is reachable under any actions and any θ), while some other action
does not. Where every action is like that, or the state is unknown (physics matched none), every
action is allowed. On the office game and on goal reaching no action is ruinous, so nothing is
masked. The mask follows from the game alone, never from θ.
"""

from __future__ import annotations

import functools

import numpy as np


def dead_states(game) -> np.ndarray:
    """[S] bool: no reward is reachable from the state, for any θ and any actions (the greatest
    fixed point: states with no reward anywhere, whose every successor is dead)."""
    pays = np.abs(game.reward).max(axis=(1, 2, 3)) > 0  # [S]
    reaches = game.transition.max(axis=(1, 2)) > 0  # [S, S']
    dead = ~pays
    while True:
        still = dead & ~(reaches & ~dead[None, :]).any(axis=1)
        if (still == dead).all():
            return dead
        dead = still


def _finite_mask(game) -> np.ndarray:
    dead = dead_states(game)
    pays = np.abs(game.reward).max(axis=(1, 3)) > 0  # [S, A_R]: pays now for some a_H, θ
    live_successor = (game.transition[:, :, :, ~dead] > 0).any(axis=(1, 3))  # [S, A_R]
    mask = pays | live_successor
    mask[~mask.any(axis=1)] = True
    return mask


def robot_action_mask(game, state: int | None) -> np.ndarray:
    """[A_R] bool, True where R's action is allowed at `state` (None: unknown, everything allowed)."""
    return mask_rows(game)[0 if state is None else state + 1].copy()


def mask_rows(game) -> np.ndarray:
    """[S + 1, A_R] bool: row 0 the mask of an unknown state (everything allowed), row s + 1 state s's,
    the rows indexed as History numbers states. Read-only: copy a row before handing it out."""
    if not hasattr(game, "transition"):
        return _open_rows(game.num_states, game.num_robot_actions)
    return _finite_rows(game)


@functools.lru_cache(maxsize=16)
def _finite_rows(game) -> np.ndarray:
    rows = np.vstack([np.ones((1, game.num_robot_actions), dtype=bool), _finite_mask(game)])
    rows.setflags(write=False)
    return rows


@functools.lru_cache(maxsize=16)
def _open_rows(states: int, actions: int) -> np.ndarray:
    rows = np.ones((states + 1, actions), dtype=bool)
    rows.setflags(write=False)
    return rows
