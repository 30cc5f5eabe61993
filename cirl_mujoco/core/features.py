"""Radial basis features of position, φ_i(x) = exp(−‖x − c_i‖ / σ) (docs/theory.md §7).

The navigation game's reward is linear in these features, R(x; θ) = φ(x)ᵀθ. The same function is
evaluated on the grid's cell centres (the abstract game) and on continuous positions read back from
physics (an end-effector over the table), so both worlds score a position identically. Positions and
centres share one coordinate frame: in the abstract game, cell (row r, column c) sits at (x, y) = (c, r)
and σ is in cell units.
"""

from __future__ import annotations

import numpy as np
import torch


def _check_sigma(sigma: float) -> None:
    if not sigma > 0:
        raise ValueError(f"RBF width σ must be > 0, got {sigma}")


def rbf_features(positions: np.ndarray, centres: np.ndarray, sigma: float) -> np.ndarray:
    """φ for each position: positions [..., d], centres [k, d] -> features [..., k] (float64)."""
    _check_sigma(sigma)
    positions = np.asarray(positions, dtype=np.float64)
    centres = np.asarray(centres, dtype=np.float64)
    distance = np.linalg.norm(positions[..., None, :] - centres, axis=-1)
    return np.exp(-distance / sigma)


def rbf_features_torch(positions: torch.Tensor, centres: torch.Tensor, sigma: float) -> torch.Tensor:
    """The torch twin of `rbf_features` (batched: centres may be [..., k, d] matching positions' batch).

    positions [..., n, d] and centres [..., k, d] give features [..., n, k]; the distance is computed
    as an explicit difference (not torch.cdist, whose matrix-product shortcut loses precision near
    the centres, exactly where the features matter most).
    """
    _check_sigma(sigma)
    difference = positions[..., :, None, :] - centres[..., None, :, :]
    return torch.exp(-torch.linalg.vector_norm(difference, dim=-1) / sigma)


def cell_centres(width: int, height: int) -> np.ndarray:
    """(x, y) = (column, row) of every cell of a width × height grid, in row-major cell order [S, 2]."""
    rows, cols = np.divmod(np.arange(width * height), width)
    return np.stack([cols, rows], axis=1).astype(np.float64)
