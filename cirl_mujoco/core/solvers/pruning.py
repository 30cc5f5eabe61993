"""Which α-vectors to keep: the best at given beliefs, or the whole upper envelope.

`PointPruner` keeps, for each belief of a fixed set, the vector best there (first on ties). It needs
no tolerance and no LP. It is exact for the game when the set holds every belief play can reach
(the support points of a rational human, docs/theory.md §2), and a lower bound otherwise.

`EnvelopePruner` keeps every vector that is strictly best somewhere on the simplex (Lark's filter):
exact at every belief, for games whose reachable beliefs are too many to list (|Θ| = 101 in the office
game) but whose envelope is small. "Strictly" means by more than `tol` times the game's value scale
(the largest |reward| times Σ_t γ^t), and its LPs see vectors divided by that scale, so a game solves
alike in any unit of reward. Exact duplicates and pointwise-dominated vectors go first (exact
comparisons); then the clear winners at the simplex corners and a fixed sample of interior beliefs
are kept without an LP; a candidate that a mixture of two kept vectors covers is dropped in closed
form; only the rest costs a small LP (scipy's HiGHS, about a millisecond a call).

Its cost grows with the candidates of one step faster than with anything else, so it refuses, with
`EnvelopeTooLarge`, a step with more than it can prune in about a minute, each size checked before
the work it measures: the rows to de-duplicate (sorting 6.25 million of |Θ| = 4 took 77 s), the
distinct rows for the pairwise dominance test (20,000 of |Θ| = 4 took 17.6 s, so 35,000 take about a
minute), and the candidates the corners and the sample leave open, which are settled one at a time by
a mixture test over the kept vectors and mostly an LP (the largest such step of a game that finishes,
ChefWorld with |Θ| = 12, had 390 and took 34 s; the pathological stochastic game of
scripts/bench_solvers.py has 2,246 in a step that took 52 s, in a solve that did not finish in 395 s).
"""

from __future__ import annotations

import numpy as np

from cirl_mujoco.core.game import CIRLGame
from cirl_mujoco.errors import UserError

DEFAULT_TOL = 1e-10  # relative to the game's value scale
MAX_DISTINCT = 35_000  # distinct candidates one prune takes (about a minute of pairwise dominance)
MAX_OPEN = 2_000  # candidates one prune settles one at a time (2,246 took 52 s)
MAX_ELEMENTS = 20_000_000  # candidate rows × |Θ| one step may build (5 million rows of 4: about a minute to sort)
_LP_OPTIONS = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}
_DOMINANCE_BUDGET = 4_000_000  # booleans per block of the pairwise comparison
_POINT_BLOCK = 4096  # belief points per block of the argmax


def value_scale(game: CIRLGame) -> float:
    """max |R| · Σ_{t < horizon} γ^t: a bound on any return, in the game's unit (1 for a zero game)."""
    steps = game.horizon if game.discount == 1.0 else (1 - game.discount**game.horizon) / (1 - game.discount)
    scale = float(np.abs(game.reward).max()) * steps
    return scale if scale > 0 else 1.0


class PointPruner:
    """Keeps the vectors that are best at one of `points` [P, K] (weights ≥ 0, need not sum to 1)."""

    def __init__(self, points: np.ndarray):
        self.points = points

    def prune(self, vectors: np.ndarray) -> np.ndarray:
        """Indices (ascending) of the vectors best at some point."""
        if vectors.shape[0] <= 1:
            return np.arange(vectors.shape[0])
        winners = [
            np.argmax(self.points[i : i + _POINT_BLOCK] @ vectors.T, axis=1)
            for i in range(0, self.points.shape[0], _POINT_BLOCK)
        ]
        return np.unique(np.concatenate(winners))

    def stats(self) -> dict:
        return {"belief_points": int(self.points.shape[0])}


def _seed_beliefs(k: int) -> np.ndarray:
    """Corners, centre and a fixed Dirichlet sample: cheap witnesses for the common survivors."""
    rng = np.random.default_rng(0)
    return np.vstack([np.eye(k), np.full((1, k), 1.0 / k), rng.dirichlet(np.ones(k), size=64 * k)])


class EnvelopeTooLarge(UserError):
    """One step of the envelope path has more candidate vectors than it can prune in about a minute."""


class EnvelopePruner:
    """Removes α-vectors that are nowhere strictly best; counts the LPs it had to solve."""

    def __init__(self, scale: float, tol: float = DEFAULT_TOL):
        self.scale = float(scale)
        self.tol = float(tol)
        self.lp_calls = 0
        self._seeds: dict[int, np.ndarray] = {}

    def admit(self, rows: int, k: int) -> None:
        """Refuses, before they are built, `rows` candidates of |Θ| = k that could not be pruned in time."""
        if rows * k > MAX_ELEMENTS:
            raise EnvelopeTooLarge(f"one step would build {rows:,} candidate vectors of {k} numbers "
                                   f"(at most {MAX_ELEMENTS:,} numbers)")

    def prune(self, vectors: np.ndarray) -> np.ndarray:
        """Indices (ascending) of the vectors that make up the upper envelope of `vectors`."""
        n, k = vectors.shape
        if n <= 1:
            return np.arange(n)
        self.admit(n, k)
        index = np.sort(np.unique(vectors, axis=0, return_index=True)[1])
        if index.size > MAX_DISTINCT:
            raise EnvelopeTooLarge(f"one step has {index.size:,} distinct candidate vectors to prune "
                                   f"(at most {MAX_DISTINCT:,})")
        index = index[~_pointwise_dominated(vectors[index])]
        if index.size <= 1:
            return index
        if k == 1:
            return index[[int(np.argmax(vectors[index, 0]))]]
        return np.sort(self._lark(vectors[index] / self.scale, index))

    def stats(self) -> dict:
        return {"lp_calls": self.lp_calls}

    def _lark(self, candidates: np.ndarray, index: np.ndarray) -> np.ndarray:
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
        if len(open_) > MAX_OPEN:
            raise EnvelopeTooLarge(f"one step leaves {len(open_):,} candidate vectors to settle one LP at a time "
                                   f"(at most {MAX_OPEN:,})")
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
