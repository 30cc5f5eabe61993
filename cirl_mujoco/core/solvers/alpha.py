"""α-vector sets over Θ and their exact pruning.

In a CIRL game the world state is observed by both players, so the coordinator's belief is a
distribution over Θ alone, held per state. A value function at one (t, s) is then the upper envelope
of a finite set of vectors α ∈ R^|Θ|: V_t(s, b) = max_α b·α. Each vector is the per-θ return of one
joint plan, and carries what the policy needs to act on it: the robot's first action and the human's
first-action distribution for every θ.

Pruning keeps exactly the vectors that are strictly best (by more than `tol`) at some belief: exact
duplicates and pointwise-dominated vectors go first (cheap, exact comparisons), then Lark's filter
decides the rest. It starts from the vectors that are the clear winner at the simplex corners and at
a fixed sample of interior beliefs (no LP needed to keep those), drops a candidate that a mixture of
two kept vectors covers (closed form), and only then asks one small LP for a witness belief. The LPs
dominate the cost (scipy's HiGHS wrapper takes about a millisecond per call), hence the filters.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cirl_mujoco.errors import UserError

DEFAULT_TOL = 1e-10
_LP_OPTIONS = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}
_DOMINANCE_BUDGET = 4_000_000  # booleans per block of the pairwise comparison


@dataclass(frozen=True)
class AlphaSet:
    """The α-vectors kept at one (t, s), with each vector's first joint action.

    vectors  [N, K]       α(θ): return of the vector's plan when the human's parameter is θ
    robot    [N]          the plan's robot action now
    human    [N, K, A_H]  the plan's human action distribution now, per θ (one-hot when rational)
    """

    vectors: np.ndarray
    robot: np.ndarray
    human: np.ndarray

    def __len__(self) -> int:
        return self.vectors.shape[0]

    def take(self, index: np.ndarray) -> AlphaSet:
        return AlphaSet(self.vectors[index], self.robot[index], self.human[index])

    @staticmethod
    def concat(sets: list[AlphaSet]) -> AlphaSet:
        return AlphaSet(
            np.concatenate([a.vectors for a in sets]),
            np.concatenate([a.robot for a in sets]),
            np.concatenate([a.human for a in sets]),
        )

    @staticmethod
    def terminal(num_theta: int, num_human_actions: int) -> AlphaSet:
        """After the last step nothing more is earned: the single zero vector."""
        return AlphaSet(
            np.zeros((1, num_theta)),
            np.zeros(1, dtype=np.int64),
            np.full((1, num_theta, num_human_actions), 1.0 / num_human_actions),
        )


def _seed_beliefs(k: int) -> np.ndarray:
    """Corners, centre and a fixed Dirichlet sample: cheap witnesses for the common survivors."""
    rng = np.random.default_rng(0)
    return np.vstack([np.eye(k), np.full((1, k), 1.0 / k), rng.dirichlet(np.ones(k), size=64 * k)])


class Pruner:
    """Removes α-vectors that are nowhere strictly best; counts the LPs it had to solve."""

    def __init__(self, tol: float = DEFAULT_TOL):
        if not tol >= 0:
            raise UserError(f"tol: the pruning tolerance must be ≥ 0, got {tol}")
        self.tol = float(tol)
        self.lp_calls = 0
        self._seeds: dict[int, np.ndarray] = {}

    def prune(self, vectors: np.ndarray) -> np.ndarray:
        """Indices (ascending) of the vectors that make up the upper envelope of `vectors`."""
        n, k = vectors.shape
        if n <= 1:
            return np.arange(n)
        _, first = np.unique(vectors, axis=0, return_index=True)
        index = np.sort(first)
        index = index[~_pointwise_dominated(vectors[index])]
        if index.size <= 1:
            return index
        if k == 1:
            return index[[int(np.argmax(vectors[index, 0]))]]
        return np.sort(self._lark(vectors, index))

    def _lark(self, vectors: np.ndarray, index: np.ndarray) -> np.ndarray:
        candidates = vectors[index]
        k = candidates.shape[1]
        if k not in self._seeds:
            self._seeds[k] = _seed_beliefs(k)
        values = self._seeds[k] @ candidates.T
        rows = np.arange(values.shape[0])
        best = values.argmax(axis=1)
        top = values[rows, best]
        values[rows, best] = -np.inf
        clear = top - values.max(axis=1) > self.tol
        kept = set(best[clear].tolist()) or {int(best[0])}
        open_ = [i for i in range(len(index)) if i not in kept]
        while open_:
            c = open_.pop()
            basis = candidates[sorted(kept)]
            if _mixture_dominated(candidates[c] - self.tol, basis):
                continue
            gap, belief = self._witness(candidates[c], basis)
            if gap <= self.tol:
                continue
            true_gap = belief @ candidates[c] - np.max(basis @ belief)
            if true_gap > self.tol:
                pool = open_ + [c]
                best = pool[int(np.argmax(candidates[pool] @ belief))]
                kept.add(best)
                if best != c:
                    open_.remove(best)
                    open_.append(c)
            else:
                kept.add(c)
        return index[sorted(kept)]

    def _witness(self, c: np.ndarray, basis: np.ndarray) -> tuple[float, np.ndarray]:
        """max over beliefs b of min_k b·(c − k): how far c rises above `basis`, and where."""
        from scipy.optimize import linprog  # on first use: it costs most of `import cirl_mujoco.core`

        self.lp_calls += 1
        k = c.size
        a_ub = np.hstack([basis - c, np.ones((basis.shape[0], 1))])
        res = linprog(
            np.r_[np.zeros(k), -1.0],
            A_ub=a_ub,
            b_ub=np.zeros(basis.shape[0]),
            A_eq=np.r_[np.ones(k), 0.0][None, :],
            b_eq=[1.0],
            bounds=[(0.0, 1.0)] * k + [(None, None)],
            method="highs-ds",
            options=_LP_OPTIONS,
        )
        if res.status != 0:
            raise RuntimeError(f"α-vector pruning LP failed: {res.message}")
        belief = np.clip(res.x[:k], 0.0, None)
        return -float(res.fun), belief / belief.sum()


def _mixture_dominated(c: np.ndarray, basis: np.ndarray) -> bool:
    """Whether λ·u + (1 − λ)·v ≥ c for some pair u, v of `basis` and λ in [0, 1].

    A closed-form LP-free test (per pair, each component bounds λ from one side) that settles most
    dominated candidates before the LP, which would find the same mixture.
    """
    diff = basis[:, None, :] - basis[None, :, :]  # u − v, [n, n, K]
    need = c[None, None, :] - basis[None, :, :]  # λ·(u − v) ≥ c − v
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = need / diff
    low = np.where(diff > 0, ratio, -np.inf).max(axis=2, initial=0.0)
    high = np.where(diff < 0, ratio, np.inf).min(axis=2, initial=1.0)
    flat_ok = np.all((diff != 0) | (need <= 0), axis=2)
    return bool(np.any(flat_ok & (low <= high)))


def _pointwise_dominated(vectors: np.ndarray) -> np.ndarray:
    """dominated[i]: some other (distinct) row is ≥ row i in every component."""
    n, k = vectors.shape
    rows = max(1, _DOMINANCE_BUDGET // (n * k))
    dominated = np.zeros(n, dtype=bool)
    for start in range(0, n, rows):
        block = vectors[start : start + rows]
        geq = np.all(vectors[None, :, :] >= block[:, None, :], axis=2)
        geq[np.arange(block.shape[0]), np.arange(start, start + block.shape[0])] = False
        dominated[start : start + block.shape[0]] = geq.any(axis=1)
    return dominated
