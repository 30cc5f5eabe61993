"""The generalized update for a Boltzmann human (docs/theory.md §3.3): exact, or best found at points.

Under a joint plan the human's action values are

    Q(s, a_H, θ) = R(s, a_H, a_R; θ) + γ Σ_s' T(s' | s, a_H, a_R) · α_{(a_H, s')}(s', θ),

it plays π_H(a_H | s, θ) ∝ exp(β · Q(s, a_H, θ)), and the plan's vector is α(θ) = Σ_a π_H(a | s, θ) Q(s, a, θ).
That mean is not monotone in Q: a plan can gain by making a poor human action look worse, so that the
human takes it less often, and the continuation that does so need not be best at any belief. So no
vector can be pruned for being beaten elsewhere, and there are two solvers:

- `exact_backup` keeps every distinct plan vector at every (t, s): the optimum over the robot's
  deterministic conditional plans, for games small enough (`max_plans` bounds the plans one state's
  backup may enumerate, with a clear error). Duplicate vectors are dropped: a plan enters its
  parent's backup only through its vector.
- `PointBackup` keeps one plan per belief point, found by coordinate ascent: every continuation
  starts as the next-step vector best at that belief, then each observation's continuation in turn
  is replaced by whichever next-step vector raises the plan's value at the belief most, until none
  does. Every kept vector is the exact return of the plan it stands for, which the policy follows,
  so the value is a lower bound on the exact optimum; no enumeration, so any game size.
"""

from __future__ import annotations

import numpy as np

from cirl_mujoco.core.game import CIRLGame
from cirl_mujoco.core.solvers.alpha import AlphaSet, Observations, cross_sum, distinct
from cirl_mujoco.errors import UserError

DEFAULT_MAX_PLANS = 250_000
_PLAN_CHUNK = 4096
_MAX_SWEEPS = 1000  # coordinate ascent strictly improves a finite problem; this only guards against a bug


def soft_mean(q: np.ndarray, beta: float) -> tuple[np.ndarray, np.ndarray]:
    """(α, π_H) from action values q [..., A_H, K]: α = Σ_a π_H(a) q_a, π_H = softmax(β q) over a."""
    logits = beta * q
    weights = np.exp(logits - logits.max(axis=-2, keepdims=True))
    policy = weights / weights.sum(axis=-2, keepdims=True)
    return (policy * q).sum(axis=-2), policy


def exact_backup(
    game: CIRLGame, s: int, after: dict[int, AlphaSet], beta: float, max_plans: int, obs: Observations
) -> AlphaSet:
    """Γ_t(s) for a Boltzmann human: every distinct plan's softmax-weighted Q."""
    n_h = game.num_human_actions
    T, R, gamma = game.transition, game.reward, game.discount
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
            raise UserError(
                f"Boltzmann exact backup at state {game.state_names[s]} needs {total} plans "
                f"(max_plans={max_plans}); try solver 'point-based' (a lower bound), a shorter horizon, "
                "a smaller game, or raise max_plans"
            )
        for start in range(0, total, _PLAN_CHUNK):
            choice = np.unravel_index(np.arange(start, min(total, start + _PLAN_CHUNK)), sizes)
            q = np.stack([per_action[a][0][choice[a]] for a in range(n_h)], axis=1)  # [n, A_H, K]
            follow = np.max([per_action[a][1][choice[a]] for a in range(n_h)], axis=0)
            vectors, policy = soft_mean(q, beta)
            kept = distinct(vectors)
            parts.append(AlphaSet(vectors[kept], np.full(kept.size, a_r), np.swapaxes(policy[kept], 1, 2),
                                  follow[kept]))
    union = AlphaSet.concat(parts)
    return union.take(distinct(union.vectors))


class PointBackup:
    """Γ_t(s) for a Boltzmann human as one plan per belief point, improved by coordinate ascent."""

    def __init__(self, game: CIRLGame, beliefs: np.ndarray, beta: float):
        self.game, self.beliefs, self.beta = game, beliefs, beta
        self.obs = Observations(game.transition)

    def __call__(self, s: int, after: dict[int, AlphaSet]) -> AlphaSet:
        width = self.obs.width(s)
        plans = [self._ascend(s, a_r, after, width) for a_r in range(self.game.num_robot_actions)]
        robot = np.argmax([value for value, _, _ in plans], axis=0)  # first robot action on ties
        rows = np.arange(robot.size)
        q = np.stack([plan[1] for plan in plans])[robot, rows]
        follow = np.stack([plan[2] for plan in plans])[robot, rows]
        vectors, policy = soft_mean(q, self.beta)
        keep = distinct(vectors)
        return AlphaSet(vectors[keep], robot[keep], np.swapaxes(policy[keep], 1, 2), follow[keep])

    def _ascend(self, s: int, a_r: int, after: dict[int, AlphaSet], width: int):
        """For robot action a_R, each point's plan: its value, Q [P, A_H, K] and continuations [P, width]."""
        game, b = self.game, self.beliefs
        T, gamma = game.transition, game.discount
        succ, _ = self.obs.successors(s, a_r)
        columns = [(a_h, int(n), gamma * T[s, a_h, a_r, n]) for a_h in range(game.num_human_actions) for n in succ[a_h]]
        choice = np.full((b.shape[0], width), -1, dtype=np.int64)
        for c, (_, n, _) in enumerate(columns):
            choice[:, c] = np.argmax(b @ after[n].vectors.T, axis=1)
        q = self._q(s, a_r, after, columns, choice)
        rows = np.arange(b.shape[0])
        for _ in range(_MAX_SWEEPS):
            changed = False
            for c, (a_h, n, weight) in enumerate(columns):
                vectors = after[n].vectors
                if len(vectors) == 1:
                    continue
                rest = q[:, a_h] - weight * vectors[choice[:, c]]
                trial = np.repeat(q[:, None], len(vectors), axis=1)  # [P, N, A_H, K]
                trial[:, :, a_h] = rest[:, None] + weight * vectors[None]
                scores = np.einsum("pnk,pk->pn", soft_mean(trial, self.beta)[0], b)
                pick = np.argmax(scores, axis=1)
                better = scores[rows, pick] > scores[rows, choice[:, c]]  # the same arithmetic on both sides
                if better.any():
                    changed = True
                    choice[better, c] = pick[better]
                    q[better] = self._q(s, a_r, after, columns, choice[better])
            if not changed:
                return np.einsum("pk,pk->p", soft_mean(q, self.beta)[0], b), q, choice
        raise RuntimeError(f"Boltzmann point backup at state {game.state_names[s]} did not settle")

    def _q(self, s, a_r, after, columns, choice) -> np.ndarray:
        """Q [n, A_H, K] of the plans with robot action a_R and continuation choices [n, columns]."""
        R = self.game.reward
        q = np.repeat(R[s, :, a_r][None], choice.shape[0], axis=0)
        for c, (a_h, n, weight) in enumerate(columns):
            q[:, a_h] += weight * after[n].vectors[choice[:, c]]
        return q
