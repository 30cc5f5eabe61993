"""The coordination POMDP of Theorem 1 (docs/theory.md §2), solved by exact incremental pruning.

The coordinator's action is a pair (δ_H, a_R) with δ_H : Θ → A_H a decision rule, so there are
|A_R|·|A_H|^|Θ| of them; it observes o = (a_H, s'). For one (δ_H, a_R) the backup is the ordinary
POMDP one: the new vector is R(s, δ_H(θ), a_R; θ) plus the cross-sum over observations of the
projected next-step sets, where observation (a_H, s') only carries weight for the θ with
δ_H(θ) = a_H. This is the reference the generalized update is checked against, and the baseline it is
timed against: it enumerates decision rules and builds every vector by cross-sums, where the
generalized update splits Θ inside the backup. It refuses games whose action count exceeds
`max_actions`.
"""

from __future__ import annotations

import itertools

import numpy as np

from cirl_mujoco.core.game import CIRLGame
from cirl_mujoco.core.solvers.alpha import AlphaSet, Observations, cross_sum
from cirl_mujoco.errors import UserError

DEFAULT_MAX_ACTIONS = 100_000


def coordinator_actions(game: CIRLGame) -> int:
    """|A_R|·|A_H|^|Θ|: the size of the coordination POMDP's action set."""
    return game.num_robot_actions * game.num_human_actions**game.num_theta


def check_size(game: CIRLGame, max_actions: int) -> None:
    count = coordinator_actions(game)
    if count > max_actions:
        raise UserError(
            f"naive reduction needs |A_R|·|A_H|^|Θ| = {game.num_robot_actions}·"
            f"{game.num_human_actions}^{game.num_theta} = {count} coordinator actions, over "
            f"max_actions={max_actions}; use method='generalized' or raise max_actions"
        )


def naive_backup(game: CIRLGame, s: int, after: dict[int, AlphaSet], pruner, obs: Observations) -> AlphaSet:
    """Γ_t(s) of the coordination POMDP, enumerating every decision rule δ_H.

    An action no θ takes under δ_H still needs a continuation for the plan to be complete; it earns
    nothing, so the first vector serves.
    """
    n_h, k = game.num_human_actions, game.num_theta
    T, R, gamma = game.transition, game.reward, game.discount
    thetas = np.arange(k)
    width = obs.width(s)
    parts = []
    for a_r in range(game.num_robot_actions):
        succ, offsets = obs.successors(s, a_r)
        rule_sets = []
        for rule in itertools.product(range(n_h), repeat=k):
            rule = np.array(rule)
            follow = np.full((1, width), -1, dtype=np.int64)
            terms = []
            for a_h in range(n_h):
                mask = (rule == a_h).astype(np.float64)
                columns = offsets[a_h] + np.arange(succ[a_h].size)
                if not mask.any():
                    follow[:, columns] = 0
                    continue
                terms += [(c, gamma * T[s, a_h, a_r, n] * after[int(n)].vectors * mask)
                          for c, n in zip(columns, succ[a_h], strict=True)]
            vectors, follow = cross_sum(R[s, rule, a_r, thetas][None, :], follow, terms, pruner.prune)
            human = np.broadcast_to(np.eye(n_h)[rule], (vectors.shape[0], k, n_h))
            rule_sets.append(AlphaSet(vectors, np.full(vectors.shape[0], a_r), human, follow))
        union = AlphaSet.concat(rule_sets)
        parts.append(union.take(pruner.prune(union.vectors)))
    union = AlphaSet.concat(parts)
    return union.take(pruner.prune(union.vectors))
