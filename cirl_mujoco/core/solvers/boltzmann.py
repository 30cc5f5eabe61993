"""The generalized update for a Boltzmann human (docs/theory.md §3): exact, or best at belief points.

Under a joint plan the human's action values are

    Q(s, a_H, θ) = R(s, a_H, a_R; θ) + γ Σ_s' T(s' | s, a_H, a_R) · α_{(a_H, s')}(s', θ),

it plays π_H(a_H | s, θ) ∝ exp(β · Q(s, a_H, θ)), and the plan's vector is α(θ) = Σ_a π_H(a | s, θ) Q(s, a, θ).
That mean is not monotone in Q: a plan can gain by making a poor human action look worse, so that the
human takes it less often, and the continuation that does so need not be best anywhere. So no vector
can be pruned for being beaten elsewhere, and:

- exact (`points=None`): every distinct plan vector is kept at every (t, s); the optimum over the
  robot's deterministic conditional plans, for games small enough (`max_plans` bounds the plans one
  state's backup may enumerate, with a clear error);
- point-based (`points` given): only the vectors best at one of the belief points are kept, and
  plans are built from those; every kept vector is still the exact return of the plan it stands for,
  so the value is a lower bound on the exact one (and a policy that follows the plan earns it).
Duplicate vectors are dropped in both: a plan enters its parent's backup only through its vector.
"""

from __future__ import annotations

import numpy as np

from cirl_mujoco.core.game import CIRLGame
from cirl_mujoco.core.solvers.alpha import AlphaSet, Observations, cross_sum, distinct
from cirl_mujoco.errors import UserError

DEFAULT_MAX_PLANS = 250_000
_PLAN_CHUNK = 4096


def boltzmann_backup(
    game: CIRLGame,
    s: int,
    after: dict[int, AlphaSet],
    beta: float,
    max_plans: int,
    obs: Observations,
    pruner=None,
) -> AlphaSet:
    """Γ_t(s) for a Boltzmann human: every plan's softmax-weighted Q, all kept or pruned at points."""
    n_h = game.num_human_actions
    T, R, gamma = game.transition, game.reward, game.discount
    keep = distinct if pruner is None else pruner.prune
    width = obs.width(s)
    parts = []
    for a_r in range(game.num_robot_actions):
        succ, offsets = obs.successors(s, a_r)
        per_action = []
        for a_h in range(n_h):
            terms = [(offsets[a_h] + i, gamma * T[s, a_h, a_r, n] * after[int(n)].vectors)
                     for i, n in enumerate(succ[a_h])]
            per_action.append(cross_sum(R[s, a_h, a_r][None, :], np.full((1, width), -1), terms, None))
        sizes = [q.shape[0] for q, _ in per_action]
        total = int(np.prod(sizes, dtype=object))
        if total > max_plans:
            exact = "exact " if pruner is None else ""
            raise UserError(
                f"Boltzmann {exact}backup at state {game.state_names[s]} needs {total} plans "
                f"(max_plans={max_plans}); try solver 'point-based' (a lower bound), a shorter horizon, "
                "a smaller game, or raise max_plans"
            )
        for start in range(0, total, _PLAN_CHUNK):
            choice = np.unravel_index(np.arange(start, min(total, start + _PLAN_CHUNK)), sizes)
            q = np.stack([per_action[a][0][choice[a]] for a in range(n_h)], axis=1)  # [n, A_H, K]
            follow = np.max([per_action[a][1][choice[a]] for a in range(n_h)], axis=0)
            logits = beta * q
            weights = np.exp(logits - logits.max(axis=1, keepdims=True))
            policy = weights / weights.sum(axis=1, keepdims=True)
            vectors = (policy * q).sum(axis=1)
            kept = keep(vectors)
            human = np.transpose(policy[kept], (0, 2, 1))
            parts.append(AlphaSet(vectors[kept], np.full(kept.size, a_r), human, follow[kept]))
    union = AlphaSet.concat(parts)
    return union.take(keep(union.vectors))
