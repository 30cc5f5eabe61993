"""α-vector sets over Θ, each vector the return of one committed joint plan (docs/theory.md §3).

In a CIRL game the world state is observed by both players, so the coordinator's belief is a
distribution over Θ alone, held per state. A value function at one (t, s) is then the upper envelope
of a finite set of vectors α ∈ R^|Θ|: V_t(s, b) = max_α b·α. Each vector is the per-θ return of one
joint plan, and carries the plan itself one step deep: the robot's first action, the human's
first-action distribution for every θ, and, for every observation o = (a_H, s') the plan allows, the
index of the vector at (t + 1, s') it continues with (`follow`). A policy that follows those indices
earns exactly the vector, whatever the human model; that is what makes `.value` the return of
`.policy` (the policy is in result.py).

The continuation columns of a plan whose robot action is a_R at state s are the pairs (a_H, s') with
T(s' | s, a_H, a_R) > 0, a_H-major, s' ascending (`Observations`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np


@dataclass(frozen=True)
class AlphaSet:
    """The α-vectors kept at one (t, s), with each vector's first joint action and continuations.

    vectors  [N, K]       α(θ): return of the vector's plan when the human's parameter is θ
    robot    [N]          the plan's robot action now
    human    [N, K, A_H]  the plan's human action distribution now, per θ (one-hot when rational)
    follow   [N, M]       continuation index per observation column (see Observations); -1 unused
    best     [P] or None  the support solver's index of the best vector at each of its belief points
    """

    vectors: np.ndarray
    robot: np.ndarray
    human: np.ndarray
    follow: np.ndarray
    best: np.ndarray | None = None

    def __len__(self) -> int:
        return self.vectors.shape[0]

    def take(self, index: np.ndarray) -> AlphaSet:
        return AlphaSet(self.vectors[index], self.robot[index], self.human[index], self.follow[index])

    @staticmethod
    def concat(sets: list[AlphaSet]) -> AlphaSet:
        width = max(a.follow.shape[1] for a in sets)
        return AlphaSet(
            np.concatenate([a.vectors for a in sets]),
            np.concatenate([a.robot for a in sets]),
            np.concatenate([a.human for a in sets]),
            np.concatenate([_pad(a.follow, width) for a in sets]),
        )

    @staticmethod
    def terminal(num_theta: int, num_human_actions: int) -> AlphaSet:
        """After the last step nothing more is earned: the single zero vector."""
        return AlphaSet(
            np.zeros((1, num_theta)),
            np.zeros(1, dtype=np.int64),
            np.full((1, num_theta, num_human_actions), 1.0 / num_human_actions),
            np.zeros((1, 0), dtype=np.int64),
        )


def _pad(follow: np.ndarray, width: int) -> np.ndarray:
    return np.pad(follow, ((0, 0), (0, width - follow.shape[1])), constant_values=-1)


class Observations:
    """The continuation columns of a plan: for (s, a_R), each a_H's successors and its first column."""

    def __init__(self, transition: np.ndarray):
        self.transition = transition
        self._cache: dict[tuple[int, int], tuple[list[np.ndarray], np.ndarray]] = {}

    def successors(self, s: int, a_r: int) -> tuple[list[np.ndarray], np.ndarray]:
        """(successors[a_H], offsets[a_H]): the states T allows after (s, a_H, a_R), and where the
        columns of a_H start (offsets has one more entry: the column count)."""
        key = (s, a_r)
        if key not in self._cache:
            succ = [np.flatnonzero(self.transition[s, a_h, a_r]) for a_h in range(self.transition.shape[1])]
            offsets = np.cumsum([0] + [len(x) for x in succ])
            self._cache[key] = (succ, offsets)
        return self._cache[key]

    def width(self, s: int) -> int:
        """The most continuation columns any robot action needs at s."""
        return max(int(self.successors(s, a_r)[1][-1]) for a_r in range(self.transition.shape[2]))


def cross_sum(
    base: np.ndarray, follow: np.ndarray, terms: list[tuple[int, np.ndarray]], prune, admit=None
) -> tuple[np.ndarray, np.ndarray]:
    """Every sum base_i + Σ_j term_j[c_j] with its continuation choices: follow[:, column_j] = c_j.

    base [n, K] with follow [n, M]; terms: (column, vectors [n_j, K]) to add one after another.
    `prune(vectors) -> kept indices` runs after each addition (exact de-duplication when None);
    `admit(rows)`, when given, runs before each addition builds its rows (it may refuse them).
    """
    for column, term in terms:
        n, m = base.shape[0], term.shape[0]
        if admit is not None:
            admit(n * m)
        base = (base[:, None, :] + term[None, :, :]).reshape(n * m, -1)
        follow = np.repeat(follow, m, axis=0)
        follow[:, column] = np.tile(np.arange(m), n)
        keep = distinct(base) if prune is None else prune(base)
        base, follow = base[keep], follow[keep]
    return base, follow


def distinct(vectors: np.ndarray, inverse: bool = False):
    """Indices (ascending) of the first occurrence of each distinct row of a float64 or int64 array:
    exact, no tolerance; with `inverse`, also each row's position among them.

    Rows are grouped by an exact integer hash of their bits, then compared in full, which is several
    times faster than np.unique(axis=0) on large sets. Two rows that collide in the hash may leave a
    copy of a third unmerged; a surplus copy of a vector changes no value, so that is harmless.
    """
    n = vectors.shape[0]
    if vectors.dtype.kind == "f":
        vectors = vectors + 0.0  # turns -0.0 into 0.0
    bits = np.ascontiguousarray(vectors).view(np.uint64)
    key = (bits * _multipliers(bits.shape[1])).sum(axis=1)  # wraps around modulo 2^64, exactly
    order = np.argsort(key, kind="stable")
    rows, keys = vectors[order], key[order]
    new = np.ones(n, dtype=bool)
    new[1:] = (keys[1:] != keys[:-1]) | np.any(rows[1:] != rows[:-1], axis=1)
    first = order[new]
    if not inverse:
        return np.sort(first)
    rank = np.empty(first.size, dtype=np.int64)
    rank[np.argsort(first)] = np.arange(first.size)
    position = np.empty(n, dtype=np.int64)
    position[order] = rank[np.cumsum(new) - 1]
    return np.sort(first), position


@cache
def _multipliers(k: int) -> np.ndarray:
    """Fixed odd 64-bit multipliers, one per column, for the row hash."""
    return np.random.default_rng(k).integers(1, 2**63, size=k, dtype=np.uint64) | np.uint64(1)
