"""What a CIRL solver returns: the value under P0, a policy the episode loop can run, and statistics.

The policy is the kept α-vectors per (t, s). By the Corollary to Theorem 1 (PAPERS.md §2) acting on
(t, s, b) suffices: both players pick the same vector, the one best for the robot's current belief b
(first on ties, so they always agree), and play its first joint action: the robot its a_R, the human
of type θ its a_H for θ. The robot then updates b with `human_likelihood` of what it saw.

For a rational human, playing this way from P0 earns exactly the solver's value. For a Boltzmann human
the chosen vector's plan assumed particular continuations; choosing afresh at the posterior is never
worse for the robot, so the return is at least the value (and equal whenever the plan's continuation
is itself the best at the posterior, as it is in ChefWorld).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cirl_mujoco.core.belief import Belief
from cirl_mujoco.core.game import CIRLGame
from cirl_mujoco.core.solvers.alpha import AlphaSet
from cirl_mujoco.errors import UserError


class AlphaPolicy:
    """π_R(t, s, b) and π_H(t, s, b, θ) read off the α-vector sets of a solved game."""

    def __init__(self, game: CIRLGame, sets: list[dict[int, AlphaSet]]):
        self.game = game
        self.sets = sets

    def alpha_set(self, t: int, s: int) -> AlphaSet:
        if not 0 <= t < len(self.sets):
            raise UserError(f"policy: step {t} is outside the horizon 0..{len(self.sets) - 1}")
        if s not in self.sets[t]:
            raise UserError(f"policy: state {s} is not reachable at step {t}")
        return self.sets[t][s]

    def _best(self, t: int, s: int, belief: Belief | np.ndarray) -> tuple[AlphaSet, int]:
        probs = belief.probs if isinstance(belief, Belief) else np.asarray(belief, dtype=np.float64)
        if probs.shape != (self.game.num_theta,):
            raise UserError(f"policy: belief has shape {probs.shape}, expected ({self.game.num_theta},)")
        alphas = self.alpha_set(t, s)
        return alphas, int(np.argmax(alphas.vectors @ probs))

    def value(self, t: int, s: int, belief: Belief | np.ndarray) -> float:
        """Expected return from (t, s) under belief b when both follow this policy's plan."""
        alphas, i = self._best(t, s, belief)
        probs = belief.probs if isinstance(belief, Belief) else np.asarray(belief, dtype=np.float64)
        return float(alphas.vectors[i] @ probs)

    def robot_action(self, t: int, s: int, belief: Belief | np.ndarray) -> int:
        alphas, i = self._best(t, s, belief)
        return int(alphas.robot[i])

    def human_distribution(self, t: int, s: int, belief: Belief | np.ndarray, theta: int) -> np.ndarray:
        """π_H(· | s, b, θ): the human's action probabilities (one-hot for a rational human)."""
        if not 0 <= theta < self.game.num_theta:
            raise UserError(f"policy: θ index {theta} is outside 0..{self.game.num_theta - 1}")
        alphas, i = self._best(t, s, belief)
        return alphas.human[i, theta].copy()

    def human_likelihood(self, t: int, s: int, belief: Belief | np.ndarray, human_action: int) -> np.ndarray:
        """P(a_H | s, b, θ) for every θ: what the robot multiplies its belief by after seeing a_H."""
        if not 0 <= human_action < self.game.num_human_actions:
            raise UserError(
                f"policy: human action {human_action} is outside 0..{self.game.num_human_actions - 1}"
            )
        alphas, i = self._best(t, s, belief)
        return alphas.human[i, :, human_action].copy()

    def update_belief(self, t: int, s: int, belief: Belief, human_action: int) -> Belief:
        """The robot's posterior after seeing `human_action` at (t, s) (raises if impossible)."""
        return belief.update_with_probs(self.human_likelihood(t, s, belief, human_action))


@dataclass(frozen=True)
class SolveResult:
    """value: optimal expected return under P0; policy: see AlphaPolicy; stats: JSON-ready figures."""

    value: float
    policy: AlphaPolicy
    stats: dict = field(default_factory=dict)
