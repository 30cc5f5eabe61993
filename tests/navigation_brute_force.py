"""Independent reference computations for the navigation tests: enumerate every path on a tiny grid.

Nothing here uses the solvers under test; paths are listed by recursion over the grid's moves, and
distributions, values and feature counts are computed from that list directly.
"""

from __future__ import annotations

import numpy as np

MOVES = ((0, 1), (0, -1), (1, 0), (-1, 0), (0, 0))


def neighbours(width: int, height: int, s: int) -> list[int]:
    """Cells reachable in one step (in action order N, S, E, W, no-op), off-grid moves left out."""
    y, x = divmod(s, width)
    out = []
    for dx, dy in MOVES:
        if 0 <= x + dx < width and 0 <= y + dy < height:
            out.append((y + dy) * width + x + dx)
    return out


def all_paths(width: int, height: int, start: int, horizon: int) -> list[tuple[int, ...]]:
    paths = [(start,)]
    for _ in range(horizon):
        paths = [p + (n,) for p in paths for n in neighbours(width, height, p[-1])]
    return paths


def counts(features: np.ndarray, paths) -> np.ndarray:
    """φ(τ) = Σ_{t ≥ 1} φ(s_t) for each path: [P, k]."""
    return np.array([features[list(p[1:])].sum(axis=0) for p in paths])


def path_distribution(reward: np.ndarray, paths, rationality: float) -> np.ndarray:
    """P(τ) ∝ exp(λ Σ_{t ≥ 1} r(s_t)) over the listed paths (all from one start)."""
    score = rationality * np.array([reward[list(p[1:])].sum() for p in paths])
    score -= score.max()
    weight = np.exp(score)
    return weight / weight.sum()


def log_partition(reward: np.ndarray, paths, rationality: float) -> float:
    score = rationality * np.array([reward[list(p[1:])].sum() for p in paths])
    top = score.max()
    return float(top + np.log(np.exp(score - top).sum()))
