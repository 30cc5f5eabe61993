"""What a CIRL solver returns: the value under P0, a policy the episode loop can run, and statistics.

The policy is the kept α-vectors per (t, s), each the return of a committed joint plan (alpha.py).
At a fresh belief (the start of an episode) both players pick the same vector, the one best for the
robot's belief b (first on ties, so they always agree), and play its first joint action: the robot its
a_R, the human of type θ its a_H for θ (drawn from its distribution when noisy). The robot then updates
b with `human_likelihood` of what it saw; the posterior it gets back is a `PlanBelief`, which also
remembers which vector the plan continues with at each possible next state, and the next step plays
that vector. Following the plan this way earns exactly the chosen vector's return, for every solver
and human model, so `.value` is the expected return of the policy (tests/test_solvers.py evaluates
it exactly). For a rational human choosing afresh at the posterior would earn the same (the Corollary
to Theorem 1, docs/theory.md §2); for a Boltzmann human it would not, since the best plan may rely on
a continuation that is not best at the posterior (boltzmann.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cirl_mujoco.core.belief import Belief, ImpossibleObservationError
from cirl_mujoco.core.game import CIRLGame
from cirl_mujoco.core.solvers.alpha import AlphaSet, Observations
from cirl_mujoco.errors import UserError


class PlanBelief(Belief):
    """R's belief after step t − 1 of a committed plan, with the plan's vector index at each (t, s')."""

    __slots__ = ("step", "continuations")

    def __init__(self, belief: Belief, step: int, continuations: dict[int, int]):
        super().__init__(belief.log_probs)
        self.step = step
        self.continuations = continuations


class AlphaPolicy:
    """π_R(t, s, b) and π_H(t, s, b, θ) read off the α-vector sets of a solved game."""

    def __init__(self, game: CIRLGame, sets: list[dict[int, AlphaSet]]):
        self.game = game
        self.sets = sets
        self._obs = Observations(game.transition)

    def alpha_set(self, t: int, s: int) -> AlphaSet:
        if not 0 <= t < len(self.sets):
            raise UserError(f"policy: step {t} is outside the horizon 0..{len(self.sets) - 1}")
        if s not in self.sets[t]:
            raise UserError(f"policy: state {s} is not reachable at step {t}")
        return self.sets[t][s]

    def _best(self, t: int, s: int, belief: Belief | np.ndarray) -> tuple[AlphaSet, int]:
        """The vector being played at (t, s): the plan's continuation after a PlanBelief, else the best
        vector at the belief."""
        probs = belief.probs if isinstance(belief, Belief) else np.asarray(belief, dtype=np.float64)
        if probs.shape != (self.game.num_theta,):
            raise UserError(f"policy: belief has shape {probs.shape}, expected ({self.game.num_theta},)")
        alphas = self.alpha_set(t, s)
        if not isinstance(belief, PlanBelief):
            return alphas, int(np.argmax(alphas.vectors @ probs))
        if belief.step != t:
            raise UserError(f"policy: a belief from the plan's step {belief.step} was used at step {t}")
        if s not in belief.continuations:
            raise ImpossibleObservationError(
                f"state {self.game.state_names[s]} at step {t} has probability zero after the last step"
            )
        return alphas, belief.continuations[s]

    def value(self, t: int, s: int, belief: Belief | np.ndarray) -> float:
        """Expected return from (t, s) under belief b of the plan being played there."""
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
        self._check_human_action(human_action)
        alphas, i = self._best(t, s, belief)
        return alphas.human[i, :, human_action].copy()

    def update_belief(self, t: int, s: int, belief: Belief, human_action: int) -> PlanBelief:
        """The robot's posterior after seeing `human_action` at (t, s) (raises if impossible), with the
        plan's continuation at every state the step can lead to."""
        self._check_human_action(human_action)
        alphas, i = self._best(t, s, belief)
        posterior = belief.update_with_probs(alphas.human[i, :, human_action])
        successors, offsets = self._obs.successors(s, int(alphas.robot[i]))
        columns = alphas.follow[i, offsets[human_action] : offsets[human_action + 1]]
        return PlanBelief(posterior, t + 1, dict(zip(successors[human_action].tolist(), columns.tolist(),
                                                     strict=True)))

    def _check_human_action(self, human_action: int) -> None:
        if not 0 <= human_action < self.game.num_human_actions:
            raise UserError(
                f"policy: human action {human_action} is outside 0..{self.game.num_human_actions - 1}"
            )


@dataclass(frozen=True)
class SolveResult:
    """value: expected return under P0 of `policy`, optimal for exact solvers; stats: JSON-ready."""

    value: float
    policy: AlphaPolicy
    stats: dict = field(default_factory=dict)
