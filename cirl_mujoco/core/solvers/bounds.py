"""An upper bound on any CIRL solution: the value when the robot also knows θ.

With θ known to both players the game is an MDP per θ under joint control, solved by finite-horizon
value iteration batched over θ. No joint policy that has to learn θ does better, and a noisy human
does no better than a rational one, so Σ P0(s, θ) V_θ(s) bounds every solver's value from above.
"""

from __future__ import annotations

import numpy as np

from cirl_mujoco.core.game import CIRLGame


def full_information_values(game: CIRLGame) -> np.ndarray:
    """V[s, θ]: optimal return from step 0 when θ is known to both players."""
    values = np.zeros((game.num_states, game.num_theta))
    for _ in range(game.horizon):
        future = np.einsum("shrn,nk->shrk", game.transition, values)
        values = (game.reward + game.discount * future).max(axis=(1, 2))
    return values


def full_information_bound(game: CIRLGame) -> float:
    """Σ_{s, θ} P0(s, θ) V_θ(s) ≥ the optimal CIRL value under P0."""
    return float(np.sum(game.initial * full_information_values(game)))
