"""Point-based value iteration (PBVI-style) with the generalized update (docs/theory.md §3).

Instead of the best plan at every reachable belief, each (t, s) keeps one α-vector per belief point:
the best plan at that belief. Every kept vector is the exact return of a real joint plan, which the
policy follows, so the value under P0 is a lower bound on the exact value, and equals it once the
points include the best plan's belief at every step (for a rational human, every restriction of the
start beliefs does: the support solver's points). A Boltzmann human's point backup is boltzmann.py's.

The point backup is exact. For a robot action and a fixed split of Θ into the sets S_a of θ that
take human action a, the best continuation for each observation (a, s') is chosen independently, by
the belief restricted to S_a. So with h_a(S) = max over continuations of Σ_{θ∈S} b(θ) Q(s, a, θ),
the backup is the best partition of Θ into (S_a)_a, found by dynamic programming over subsets in
O(|A_H|·4^|Θ|) per point rather than by enumerating |A_H|^|Θ| decision rules.
"""

from __future__ import annotations

import numpy as np

from cirl_mujoco.core.game import CIRLGame
from cirl_mujoco.core.solvers.alpha import AlphaSet, Observations, distinct
from cirl_mujoco.errors import UserError

DEFAULT_POINTS = 64
MAX_THETA = 10


def belief_points(game: CIRLGame, points: int | np.ndarray, seed: int) -> np.ndarray:
    """The belief set: corners, centre and every P0(θ | s0), then seeded Dirichlet(1) samples up to
    `points` in all (never fewer than those fixed ones); or `points` itself, given as [P, |Θ|]."""
    k = game.num_theta
    if not isinstance(points, (int, np.integer)):
        given = np.asarray(points, dtype=np.float64)
        if given.ndim != 2 or given.shape[1] != k or np.any(given < 0) or not np.all(np.isfinite(given)):
            raise UserError(f"points: expected an array of beliefs of shape [P, {k}] with entries ≥ 0")
        if np.any(np.abs(given.sum(axis=1) - 1.0) > 1e-8):
            raise UserError("points: every belief must sum to 1")
        fixed = given
    else:
        if points < 1:
            raise UserError(f"points: need at least 1 belief point, got {points}")
        starts = game.initial[game.initial.sum(axis=1) > 0]
        starts = starts / starts.sum(axis=1, keepdims=True)
        fixed = np.vstack([np.eye(k), np.full((1, k), 1.0 / k), starts])
        fixed = fixed[distinct(fixed)]
        extra = max(0, int(points) - fixed.shape[0])
        fixed = np.vstack([fixed, np.random.default_rng(seed).dirichlet(np.ones(k), size=extra)])
    return fixed[distinct(fixed)]


class PointBackup:
    """The exact backup at each belief point, by dynamic programming over subsets of Θ."""

    def __init__(self, game: CIRLGame, beliefs: np.ndarray):
        k = game.num_theta
        if k > MAX_THETA:
            raise UserError(f"point-based: |Θ| = {k} is over {MAX_THETA} (the subset DP grows as 4^|Θ|)")
        self.game = game
        self.beliefs = beliefs
        subsets = np.arange(2**k)
        self.masks = ((subsets[:, None] >> np.arange(k)) & 1).astype(np.float64)  # [M, K]
        self.weighted = beliefs[:, None, :] * self.masks[None, :, :]  # [P, M, K]
        self.inside = (subsets[None, :] & ~subsets[:, None]) == 0  # inside[U, S]: S ⊆ U
        self.rest = subsets[:, None] ^ subsets[None, :]  # U \ S where S ⊆ U
        self.full = 2**k - 1
        self.obs = Observations(game.transition)

    def __call__(self, s: int, after: dict[int, AlphaSet]) -> AlphaSet:
        game = self.game
        n_h, n_r = game.num_human_actions, game.num_robot_actions
        n_p = self.beliefs.shape[0]
        best_value = np.full(n_p, -np.inf)
        best_robot = np.zeros(n_p, dtype=np.int64)
        plans = []
        for a_r in range(n_r):
            value, plan = self._robot_action(s, a_r, after)
            better = value > best_value
            best_value[better], best_robot[better] = value[better], a_r
            plans.append(plan)
        vectors = np.zeros((n_p, game.num_theta))
        actions = np.zeros((n_p, game.num_theta), dtype=np.int64)
        follow = np.full((n_p, self.obs.width(s)), -1, dtype=np.int64)
        for a_r in range(n_r):
            chosen = np.flatnonzero(best_robot == a_r)
            if chosen.size:
                vectors[chosen], actions[chosen], columns = self._plan_vectors(s, a_r, after, plans[a_r], chosen)
                follow[chosen, : columns.shape[1]] = columns
        keep = distinct(vectors)
        return AlphaSet(vectors[keep], best_robot[keep], np.eye(n_h)[actions[keep]], follow[keep])

    def _robot_action(self, s: int, a_r: int, after: dict[int, AlphaSet]):
        """Best partition value at every point, and what is needed to rebuild the plan.

        A human action whose successors each keep a single vector has no continuation to choose,
        so its h_a is additive over θ; all such actions form one DP stage with the per-θ best of
        their Q. In turn-based games that covers every move that ends the game or comes last.
        """
        game = self.game
        T, R, gamma = game.transition, game.reward, game.discount
        gains, chooser, choices, forced = [], [], {}, None
        succ, _ = self.obs.successors(s, a_r)
        for a_h in range(game.num_human_actions):
            successors = succ[a_h]
            if all(len(after[int(n)]) == 1 for n in successors):
                q = R[s, a_h, a_r] + gamma * sum(
                    T[s, a_h, a_r, n] * after[int(n)].vectors[0] for n in successors
                )
                forced = q if forced is None else np.maximum(forced, q)
                continue
            gain = self.weighted @ R[s, a_h, a_r]  # [P, M]
            for s_next in successors:
                scores = self.weighted @ after[int(s_next)].vectors.T  # [P, M, N]
                pick = np.argmax(scores, axis=2)
                top = np.take_along_axis(scores, pick[..., None], 2)[..., 0]
                gain = gain + gamma * T[s, a_h, a_r, s_next] * top
                choices[(a_h, int(s_next))] = pick
            gains.append(gain)
            chooser.append(a_h)
        if forced is not None:
            gains.append(self.weighted @ forced)
        table, splits = gains[0], []
        for gain in gains[1:]:
            total = np.where(self.inside[None], gain[:, None, :] + table[:, self.rest], -np.inf)  # [P, U, S]
            split = np.argmax(total, axis=2)
            table = np.take_along_axis(total, split[..., None], 2)[..., 0]
            splits.append(split)
        return table[:, self.full], (splits, chooser, choices)

    def _plan_vectors(self, s, a_r, after, plan, chosen):
        """The per-θ return of the best plan at each chosen point (human takes its best a_H per θ),
        its actions and its continuations (the first vector where a successor keeps only one)."""
        game = self.game
        T, R, gamma = game.transition, game.reward, game.discount
        succ, offsets = self.obs.successors(s, a_r)
        splits, chooser, choices = plan
        remaining = np.full(chosen.size, self.full)
        subsets = [None] * (len(splits) + 1)
        for stage in range(len(splits), 0, -1):
            subsets[stage] = splits[stage - 1][chosen, remaining]
            remaining = remaining ^ subsets[stage]
        subsets[0] = remaining
        weight_by = {a_h: np.where(subsets[j] == 0, self.full, subsets[j]) for j, a_h in enumerate(chooser)}
        q = np.empty((chosen.size, game.num_human_actions, game.num_theta))
        follow = np.zeros((chosen.size, offsets[-1]), dtype=np.int64)
        for a_h in range(game.num_human_actions):
            q[:, a_h] = R[s, a_h, a_r]
            for i, s_next in enumerate(succ[a_h]):
                pick = choices[(a_h, int(s_next))][chosen, weight_by[a_h]] if a_h in weight_by else 0
                q[:, a_h] += gamma * T[s, a_h, a_r, s_next] * after[int(s_next)].vectors[pick]
                follow[:, offsets[a_h] + i] = pick
        return q.max(axis=1), q.argmax(axis=1), follow
