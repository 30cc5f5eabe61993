"""The beliefs a rational human's play can reach, and max-plus convolution over their supports.

A rational human's action is a deterministic function of θ (and of what both players have seen), and
transitions do not depend on θ, so after any history the robot's posterior is the start belief
P0(s0, ·) restricted to the θ consistent with it, renormalised (docs/theory.md §2). Per start state
there are at most 2^m such beliefs, m = |supp P0(s0, ·)|: one per subset U of the support. Working
with the unnormalised restriction w_U (w_U(θ) = P0(s0, θ) for θ ∈ U, else 0) keeps every value
additive over a partition of U, which is what the generalized backup's split of Θ by the human's
action needs (generalized.py).

A "root" is one distinct start belief; subset U of a root is the bitmask over the root's support.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from cirl_mujoco.core.game import CIRLGame

MAX_POINTS = 2**16  # support points in all; above this `generalized` prunes to the envelope instead
_LOW_BITS = 11  # subset bits handled per vectorised chunk: 3^11 (U, S) pairs


class SupportPoints:
    """Every start belief's restrictions: for root r, weights[r][U] = w_U (row 0 is the empty set)."""

    def __init__(self, game: CIRLGame):
        starts = game.initial[game.initial.sum(axis=1) > 0]
        starts = starts / starts.sum(axis=1, keepdims=True)
        _, first = np.unique(starts, axis=0, return_index=True)
        self.weights: list[np.ndarray] = []
        self.supports: list[np.ndarray] = []
        for w in starts[np.sort(first)]:
            support = np.flatnonzero(w > 0)
            masks = ((np.arange(2 ** support.size)[:, None] >> np.arange(support.size)) & 1).astype(bool)
            rows = np.zeros((masks.shape[0], game.num_theta))
            rows[:, support] = np.where(masks, w[support], 0.0)
            self.weights.append(rows)
            self.supports.append(support)
        self.offsets = np.cumsum([0] + [len(w) for w in self.weights])

    @staticmethod
    def count(game: CIRLGame) -> int:
        """How many support points (non-empty subsets, over all roots) `game` has, without building them."""
        starts = game.initial[game.initial.sum(axis=1) > 0]
        starts = np.unique(starts / starts.sum(axis=1, keepdims=True), axis=0)
        return int(sum(2 ** int(np.count_nonzero(w)) - 1 for w in starts))

    @property
    def size(self) -> int:
        """How many support points there are (non-empty subsets, over all roots)."""
        return int(self.offsets[-1]) - len(self.weights)

    def matrix(self) -> np.ndarray:
        """All non-empty points as rows [P, K] (for pruning vector sets at them)."""
        return np.vstack([w[1:] for w in self.weights])

    def bits(self, r: int, per_theta: np.ndarray) -> int:
        """The subset (bitmask over root r's support) of θ where `per_theta` [K] is true."""
        return int(np.sum(per_theta[self.supports[r]].astype(np.int64) << np.arange(self.supports[r].size)))


@cache
def _pairs(bits: int) -> tuple[np.ndarray, np.ndarray]:
    """Every (U, S) with S ⊆ U < 2^bits, sorted by U then S: 3^bits pairs."""
    u = np.zeros(1, dtype=np.int64)
    s = np.zeros(1, dtype=np.int64)
    for b in range(bits):
        bit = 1 << b
        u = np.concatenate([u, u | bit, u | bit])
        s = np.concatenate([s, s, s | bit])
    order = np.lexsort((s, u))
    return u[order], s[order]


def convolve(h: np.ndarray, old: np.ndarray, allowed: int) -> tuple[np.ndarray, np.ndarray]:
    """new[U] = max over S ⊆ U ∩ allowed of h[S] + old[U \\ S], and that S (the first on ties).

    h and old are tables over the 2^m subsets (−inf where impossible). The 3^m (U, S) pairs are
    visited in chunks: all pairs of the low bits at once, one chunk per choice on the high bits.
    """
    m = int(np.log2(h.size))
    low = min(m, _LOW_BITS)
    u_low, s_low = _pairs(low)
    ok = (s_low & ~allowed) == 0
    u_low, s_low = u_low[ok], s_low[ok]
    starts = np.searchsorted(u_low, np.arange(2**low))
    counts = np.diff(np.r_[starts, u_low.size])
    position = np.arange(u_low.size)
    rest_low = u_low ^ s_low
    new = np.full(h.size, -np.inf)
    split = np.zeros(h.size, dtype=np.int64)
    for u_hi, s_hi in _high_choices(m - low, allowed >> low):
        vals = h[(s_hi << low) | s_low] + old[((u_hi ^ s_hi) << low) | rest_low]
        top = np.maximum.reduceat(vals, starts)
        first = np.minimum.reduceat(np.where(vals == np.repeat(top, counts), position, u_low.size), starts)
        block = (u_hi << low) + np.arange(2**low)
        better = top > new[block]
        new[block[better]] = top[better]
        split[block[better]] = (s_hi << low) | s_low[first[better]]
    return new, split


def _high_choices(bits: int, allowed: int):
    """Every (U_hi, S_hi) with S_hi ⊆ U_hi ∩ allowed over `bits` bits, S_hi = ∅ first for each U_hi."""
    choices = [(0, 0)]
    for b in range(bits):
        bit = 1 << b
        grown = [(u | bit, s) for u, s in choices]
        if allowed & bit:
            grown += [(u | bit, s | bit) for u, s in choices]
        choices += grown
    return sorted(choices)


def unpack(splits: list[np.ndarray], subsets: np.ndarray) -> list[np.ndarray]:
    """For each U of `subsets`, the subsets S_0..S_J the stage splits chose, S_0 what remained for stage 0."""
    remaining = subsets
    parts = [None] * (len(splits) + 1)
    for j in range(len(splits), 0, -1):
        parts[j] = splits[j - 1][remaining]
        remaining = remaining ^ parts[j]
    parts[0] = remaining
    return parts
