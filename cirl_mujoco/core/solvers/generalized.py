"""The generalized Bellman update of Malik et al. 2018 for a rational human (docs/theory.md §3), exact.

The human observes θ, so its action need not be part of the coordinator's choice: for a robot action
a_R and an assignment of next-step vectors to the observations o = (a_H, s'),

    Q(s, a_H, θ) = R(s, a_H, a_R; θ) + γ Σ_s' T(s' | s, a_H, a_R) · α_{(a_H, s')}(s', θ)

is the human's action value under that joint plan, and the new vector is α(θ) = max_{a_H} Q(s, a_H, θ):
the backup enumerates |A_R| robot actions instead of |A_R|·|A_H|^|Θ| coordinator actions.

Two exact ways to keep the sets small, chosen by `solve` (beliefs="reachable" or "all"):

`SupportBackup` keeps, at every (t, s), the best plan at every belief play can reach: P0(s0, ·)
restricted to a subset U of its support (supports.py). At the restriction w_U the best assignment
splits U into the sets S_a of θ that take each a_H, and for a fixed split each observation's best
continuation is simply the best vector at w_{S_a} at the successor, already tabled there; so

    best(U) = max over splits (S_a) of U of Σ_a h_a(S_a),
    h_a(S) = w_S·R(s, a, a_R) + γ Σ_s' T(s' | s, a, a_R) · best_{s'}(S),

a max-plus convolution over subsets, O(3^m) per human action, with no LP and no tolerance. A human
action no θ can prefer (its best Q below another action's worst, per θ) is left out of the split.

`envelope_backup` keeps every vector strictly best somewhere on the simplex (LP pruning), which is
exact at every belief; it is for games with too many reachable beliefs to list (the office game's
|Θ| = 101). b·max(x, y) is monotone and convex in x, so pruning there is exact at every stage: the
successor cross-sums per a_H, then the running per-θ maximum over a_H, then the union over a_R.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits

from cirl_mujoco.core.game import CIRLGame
from cirl_mujoco.core.solvers.alpha import AlphaSet, Observations, cross_sum, distinct
from cirl_mujoco.core.solvers.supports import SupportPoints, convolve, unpack


class SupportBackup:
    """Γ_t(s) as the best plan at every support point, by convolution over subsets of Θ.

    Its BLAS products are matrix-vector products over the subsets (2^m × |Θ| by |Θ|), too small for
    threads to help and slowed by them when the cores are busy: one 2^15 × 15 product took 18.6 ms on
    two threads with both cores loaded against 1.6 ms on one (1.7 ms against 0.6 ms idle). So a solve
    runs inside `one_blas_thread()`.
    """

    def __init__(self, game: CIRLGame, points: SupportPoints):
        self.game, self.points = game, points
        self.obs = Observations(game.transition)

    def __call__(self, s: int, after: dict[int, AlphaSet]) -> AlphaSet:
        game = self.game
        width = self.obs.width(s)
        robot, follow, plans = [], [], {}
        for r, weights in enumerate(self.points.weights):
            splits = [self._split(s, a_r, after, r, weights) for a_r in range(game.num_robot_actions)]
            winner = np.argmax([table for table, _ in splits], axis=0)  # first robot action on ties
            columns = np.full((winner.size, width), -1, dtype=np.int64)
            for a_r, (_, plan) in enumerate(splits):
                us = np.flatnonzero(winner[1:] == a_r) + 1  # U = ∅ (row 0) holds no belief
                if us.size:
                    columns[us, : plan.width] = self._continuations(s, a_r, after, r, plan, us)
                    plans.setdefault(a_r, plan)  # its fixed Q and stages do not depend on the root
            robot.append(winner[1:])
            follow.append(columns[1:])
        robot, follow = np.concatenate(robot), np.concatenate(follow)
        # A plan's vector is a function of its robot action and continuations, and the subsets share
        # few plans (at |Θ| = 16 a state's 65,535 subsets hold 128 distinct plans on average, 8,473 at
        # most): build each distinct plan once, then merge the plans whose vectors coincide.
        plan_rows, plan_of = distinct(np.column_stack([robot, follow]), inverse=True)
        vectors, actions = self._vectors(s, after, plans, robot[plan_rows], follow[plan_rows])
        pick, position = distinct(vectors, inverse=True)
        keep = plan_rows[pick]
        best_at = np.zeros(self.points.offsets[-1], dtype=np.int64)
        at = position[plan_of]
        for r in range(len(self.points.weights)):
            lo, hi = self.points.offsets[r], self.points.offsets[r + 1]
            best_at[lo + 1 : hi] = at[lo - r : hi - r - 1]
        return AlphaSet(vectors[pick], robot[keep], np.eye(game.num_human_actions)[actions[pick]], follow[keep],
                        best_at)

    def _split(self, s, a_r, after, r, weights) -> tuple[np.ndarray, _Split]:
        """For robot action a_R and root r: the best split's value at every subset U, and how to rebuild it."""
        game = self.game
        T, R, gamma = game.transition, game.reward, game.discount
        succ, offsets = self.obs.successors(s, a_r)
        size = weights.shape[0]
        stages, lo, hi, fixed = [], [], [], {}
        for a_h in range(game.num_human_actions):
            nexts = [(T[s, a_h, a_r, n], after[int(n)]) for n in succ[a_h]]
            if all(len(a) == 1 for _, a in nexts):  # no continuation to choose: additive over θ
                fixed[a_h] = R[s, a_h, a_r] + gamma * sum(p * a.vectors[0] for p, a in nexts)
                continue
            stages.append(a_h)
            lo.append(R[s, a_h, a_r] + gamma * sum(p * a.vectors.min(axis=0) for p, a in nexts))
            hi.append(R[s, a_h, a_r] + gamma * sum(p * a.vectors.max(axis=0) for p, a in nexts))
        tables = []
        for a_h in stages:
            gain = weights @ R[s, a_h, a_r]
            for n in succ[a_h]:
                gain = gain + gamma * T[s, a_h, a_r, n] * _values(after[int(n)], self.points, r, weights)
            tables.append(gain)
        if fixed:
            forced = np.max(list(fixed.values()), axis=0)
            lo.append(forced)
            hi.append(forced)
            tables.append(weights @ forced)
        allowed = _undominated(np.array(lo), np.array(hi))
        masks = [self.points.bits(r, allowed[j]) for j in range(len(tables))]
        table = np.where((np.arange(size) & ~masks[0]) == 0, tables[0], -np.inf)
        splits = []
        for gain, mask in zip(tables[1:], masks[1:], strict=True):
            table, split = convolve(gain, table, mask)
            splits.append(split)
        return table, _Split(stages, fixed, splits, int(offsets[-1]))

    def _continuations(self, s, a_r, after, r, plan: _Split, us: np.ndarray) -> np.ndarray:
        """The continuation columns of the best split's plan at each subset of `us` [len(us), width].

        After a_H the plan continues with the best vector at the successor for the set S_a of θ in U
        the split gave a_H; an action no θ of U takes continues with the best vector at U. The fixed
        actions' successors hold one vector, index 0.
        """
        succ, offsets = self.obs.successors(s, a_r)
        parts = unpack(plan.splits, us)
        follow = np.zeros((us.size, plan.width), dtype=np.int64)
        size = self.points.weights[r].shape[0]
        for j, a_h in enumerate(plan.stages):
            where = np.where(parts[j] == 0, us, parts[j])
            for i, n in enumerate(succ[a_h]):
                follow[:, offsets[a_h] + i] = _best(after[int(n)], self.points, r, size)[where]
        return follow

    def _vectors(self, s, after, plans: dict[int, _Split], robot: np.ndarray, follow: np.ndarray):
        """The vectors and per-θ human actions of the plans (robot[i], follow[i]).

        The human of type θ plays its best action under the plan's continuations (first on ties).
        """
        game = self.game
        T, R, gamma = game.transition, game.reward, game.discount
        vectors = np.empty((robot.size, game.num_theta))
        actions = np.empty((robot.size, game.num_theta), dtype=np.int64)
        for a_r, plan in plans.items():
            rows = np.flatnonzero(robot == a_r)
            succ, offsets = self.obs.successors(s, a_r)
            q = np.empty((game.num_human_actions, rows.size, game.num_theta))
            for a_h in range(game.num_human_actions):
                if a_h in plan.fixed:
                    q[a_h] = plan.fixed[a_h]
                    continue
                q[a_h] = R[s, a_h, a_r]
                for i, n in enumerate(succ[a_h]):
                    q[a_h] += gamma * T[s, a_h, a_r, n] * after[int(n)].vectors[follow[rows, offsets[a_h] + i]]
            best, chosen = q[0], np.zeros((rows.size, game.num_theta), dtype=np.int64)
            for a_h in range(1, game.num_human_actions):  # per-θ max and first argmax (numpy's argmax over
                better = q[a_h] > best  # a leading axis is several times slower than this)
                best[better], chosen[better] = q[a_h][better], a_h
            vectors[rows], actions[rows] = best, chosen
        return vectors, actions


def one_blas_thread():
    """A context that runs BLAS on one thread and restores the caller's thread counts on exit."""
    return threadpool_limits(limits=1, user_api="blas")


@dataclass(frozen=True)
class _Split:
    """What rebuilds a robot action's best plans: the chooser actions (one DP stage each, in order),
    the fixed actions' Q (one last stage together), the stages' splits, and the continuation columns."""

    stages: list[int]
    fixed: dict[int, np.ndarray]
    splits: list[np.ndarray]
    width: int


def _best(alphas: AlphaSet, points: SupportPoints, r: int, size: int) -> np.ndarray:
    """The index of the best vector at every subset of root r (all 0 for a single vector)."""
    if alphas.best is None:
        return np.zeros(size, dtype=np.int64)
    return alphas.best[points.offsets[r] : points.offsets[r + 1]]


def _values(alphas: AlphaSet, points: SupportPoints, r: int, weights: np.ndarray) -> np.ndarray:
    """best_s'(U) = w_U · (the best vector at U), for every subset U of root r."""
    return np.einsum("uk,uk->u", weights, alphas.vectors[_best(alphas, points, r, weights.shape[0])])


def _undominated(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """allowed[j, θ]: stage j may hold θ. It may not when another allowed stage's worst Q for θ is at
    least stage j's best (moving θ there never lowers the split's value); of two stages that are the
    same constant for θ, the first keeps it. At least one stage stays allowed for every θ."""
    allowed = np.ones(lo.shape, dtype=bool)
    for j in range(lo.shape[0]):
        for b in range(lo.shape[0]):
            if b != j:
                tie = (lo[j] >= hi[b]) & (j < b)
                allowed[j] &= ~(allowed[b] & (lo[b] >= hi[j]) & ~tie)
    return allowed


def envelope_backup(game: CIRLGame, s: int, after: dict[int, AlphaSet], pruner, obs: Observations) -> AlphaSet:
    """Γ_t(s) for a rational human: per-θ max over a_H, pruned to the upper envelope incrementally."""
    n_h, k = game.num_human_actions, game.num_theta
    T, R, gamma = game.transition, game.reward, game.discount
    width = obs.width(s)
    parts = []
    for a_r in range(game.num_robot_actions):
        succ, offsets = obs.successors(s, a_r)
        vectors = follow = actions = None
        for a_h in range(n_h):
            g, f = _successor_sum(R[s, a_h, a_r], T[s, a_h, a_r], gamma, after, succ[a_h], offsets[a_h], width,
                                  pruner)
            if vectors is None:
                vectors, follow, actions = g, f, np.full(g.shape, a_h)
                continue
            n, m = vectors.shape[0], g.shape[0]
            pruner.admit(n * m, k)
            actions = np.where(g[None, :, :] > vectors[:, None, :], a_h, actions[:, None, :]).reshape(-1, k)
            vectors = np.maximum(vectors[:, None, :], g[None, :, :]).reshape(-1, k)
            follow = np.maximum(follow[:, None, :], f[None, :, :]).reshape(n * m, width)
            keep = pruner.prune(vectors)
            vectors, follow, actions = vectors[keep], follow[keep], actions[keep]
        parts.append(AlphaSet(vectors, np.full(vectors.shape[0], a_r), np.eye(n_h)[actions], follow))
    union = AlphaSet.concat(parts)
    return union.take(pruner.prune(union.vectors))


def _successor_sum(reward, row, gamma, after, successors, first_column, width, pruner):
    """{r + γ Σ_s' T(s') α_s' : α_s' ∈ Γ(s')} with each vector's continuation per s'. The first
    successor needs no pruning: a positive scaling plus a constant keeps an envelope."""
    follow = np.full((1, width), -1, dtype=np.int64)
    if successors.size == 0:
        return reward[None, :], follow
    n0 = int(successors[0])
    base = reward[None, :] + gamma * row[n0] * after[n0].vectors
    follow = np.repeat(follow, base.shape[0], axis=0)
    follow[:, first_column] = np.arange(base.shape[0])
    terms = [(first_column + i, gamma * row[int(n)] * after[int(n)].vectors) for i, n in enumerate(successors)]
    return cross_sum(base, follow, terms[1:], pruner.prune, lambda rows: pruner.admit(rows, reward.size))
