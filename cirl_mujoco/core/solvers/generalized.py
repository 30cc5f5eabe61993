"""The generalized Bellman update of Malik et al. 2018 (PAPERS.md §3), exact, in α-vector form.

The human observes θ, so its action need not be part of the coordinator's choice: for a robot action
a_R and an assignment of next-step vectors to the observations o = (a_H, s'),

    Q(s, a_H, θ) = R(s, a_H, a_R; θ) + γ Σ_s' T(s' | s, a_H, a_R) · α_{(a_H, s')}(s', θ)

is the human's action value under that joint plan, and the new vector combines the Q's per θ:
  rational   α(θ) = max_{a_H} Q(s, a_H, θ)
  Boltzmann  α(θ) = Σ_{a_H} π_H(a_H | s, θ) · Q(s, a_H, θ),  π_H(· | s, θ) ∝ exp(β · Q(s, ·, θ)),
so the backup enumerates |A_R| robot actions instead of |A_R|·|A_H|^|Θ| coordinator actions.

Rational: the assignment for one a_H only enters through the vector Q(s, a_H, ·), and
b·max(x, y) is monotone and convex in x, so pruning is exact at every stage: the successor cross-sums
per a_H, then the running per-θ maximum over a_H (incremental pruning), then the union over a_R.

Boltzmann: the softmax-weighted mean is not monotone in Q (a plan can gain by making a poor human
action look worse, so the human takes it less often), so no partial pruning is exact. The backup
enumerates every assignment of kept next-step vectors and prunes only the finished set; the value is
therefore the best plan whose continuations are each strictly best at some belief. The enumeration
grows as the product of the kept set sizes, and `max_plans` bounds it with a clear error.
"""

from __future__ import annotations

import numpy as np

from cirl_mujoco.core.game import CIRLGame
from cirl_mujoco.core.solvers.alpha import AlphaSet, Pruner
from cirl_mujoco.errors import UserError

DEFAULT_MAX_PLANS = 250_000
_PLAN_CHUNK = 4096


def successor_sum(
    reward: np.ndarray,
    transition_row: np.ndarray,
    discount: float,
    after: dict[int, AlphaSet],
    pruner: Pruner | None,
    mask: np.ndarray | None = None,
) -> np.ndarray:
    """{r + γ Σ_s' T(s') α_s' : α_s' ∈ Γ(s')}: the cross-sum over successors, pruned if `pruner`.

    `mask` (0/1 over θ) restricts the successor terms to some θ, as the naive reduction needs.
    A single successor needs no pruning: a positive scaling plus a constant keeps the envelope.
    """
    vectors = reward[None, :]
    if discount == 0.0:
        return vectors
    successors = np.flatnonzero(transition_row)
    for i, s_next in enumerate(successors):
        term = (discount * transition_row[s_next]) * after[int(s_next)].vectors
        if mask is not None:
            term = term * mask
            if pruner is not None:
                term = term[pruner.prune(term)]
        vectors = (vectors[:, None, :] + term[None, :, :]).reshape(-1, reward.size)
        if i > 0 and pruner is not None:
            vectors = vectors[pruner.prune(vectors)]
        elif pruner is None:
            vectors = np.unique(vectors, axis=0)
    return vectors


def rational_backup(game: CIRLGame, s: int, after: dict[int, AlphaSet], pruner: Pruner) -> AlphaSet:
    """Γ_t(s) for a rational human: per-θ max over a_H, pruned incrementally."""
    n_h, n_r, k = game.num_human_actions, game.num_robot_actions, game.num_theta
    T, R, gamma = game.transition, game.reward, game.discount
    parts = []
    for a_r in range(n_r):
        vectors = actions = None
        for a_h in range(n_h):
            g = successor_sum(R[s, a_h, a_r], T[s, a_h, a_r], gamma, after, pruner)
            if vectors is None:
                vectors, actions = g, np.full(g.shape, a_h)
                continue
            better = g[None, :, :] > vectors[:, None, :]
            actions = np.where(better, a_h, actions[:, None, :]).reshape(-1, k)
            vectors = np.maximum(vectors[:, None, :], g[None, :, :]).reshape(-1, k)
            keep = pruner.prune(vectors)
            vectors, actions = vectors[keep], actions[keep]
        human = np.eye(n_h)[actions]
        parts.append(AlphaSet(vectors, np.full(vectors.shape[0], a_r), human))
    union = AlphaSet.concat(parts)
    return union.take(pruner.prune(union.vectors))


def boltzmann_backup(
    game: CIRLGame, s: int, after: dict[int, AlphaSet], pruner: Pruner, beta: float, max_plans: int
) -> AlphaSet:
    """Γ_t(s) for a Boltzmann human: every plan's softmax-weighted Q, pruned once finished."""
    n_h, n_r = game.num_human_actions, game.num_robot_actions
    T, R, gamma = game.transition, game.reward, game.discount
    parts = []
    for a_r in range(n_r):
        per_action = [successor_sum(R[s, a_h, a_r], T[s, a_h, a_r], gamma, after, None) for a_h in range(n_h)]
        sizes = [g.shape[0] for g in per_action]
        total = int(np.prod(sizes, dtype=object))
        if total > max_plans:
            raise UserError(
                f"Boltzmann exact backup at state {game.state_names[s]} needs {total} plans "
                f"(max_plans={max_plans}); try a shorter horizon, a smaller game, or raise max_plans"
            )
        for start in range(0, total, _PLAN_CHUNK):
            choice = np.unravel_index(np.arange(start, min(total, start + _PLAN_CHUNK)), sizes)
            q = np.stack([per_action[a][choice[a]] for a in range(n_h)], axis=1)  # [n, A_H, K]
            logits = beta * q
            weights = np.exp(logits - logits.max(axis=1, keepdims=True))
            policy = weights / weights.sum(axis=1, keepdims=True)
            vectors = (policy * q).sum(axis=1)
            keep = pruner.prune(vectors)
            human = np.transpose(policy[keep], (0, 2, 1))
            parts.append(AlphaSet(vectors[keep], np.full(keep.size, a_r), human))
    union = AlphaSet.concat(parts)
    return union.take(pruner.prune(union.vectors))
