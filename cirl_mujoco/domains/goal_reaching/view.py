"""One goal-reaching episode seen as a game the episode loop and the environments step (issue 8).

The navigation game (goal_reaching.navigation.NavigationGame) is computed batched, as a demonstration, a fit
and a deployment. To play it step by step through episode.Session, with any robot and human model,
one episode is a two-player game of `horizon` = learning + deployment steps with discount 1: the
states are the grid's cells (row-major, as the MDP numbers them) and both players have the moves N,
S, E, W and stay. The view holds what is common knowledge: the grid and its phases, σ, R's
rationality λ and the episode's RBF centres. θ is not in it (a human model gets it in
HumanInfo.theta). What a step does is the world's (goal_reaching.world.GoalReachingWorld): while
t < learning_steps H's move is executed and R's ignored; then R is put at the episode's deployment
start and its moves are executed, each paid θᵀφ of where it left the arm.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import torch

from cirl_mujoco.core.features import rbf_features
from cirl_mujoco.core.solvers.mdp import DeterministicMDP
from cirl_mujoco.domains.goal_reaching.navigation import MOVES, NavigationGame

MOVE_NAMES = ("N", "S", "E", "W", "stay")  # the order of goal_reaching.navigation.MOVES
STAY = MOVE_NAMES.index("stay")


@dataclass(frozen=True, eq=False)
class NavigationView:
    """`navigation`: the abstract game (grid MDP, phases, σ, λ, the demonstration searches);
    `centres`: the episode's RBF centres [k, 2] in grid coordinates (x = col, y = row); `config`:
    the task's resolved config, which the instructive human's η cross-validation depends on."""

    navigation: NavigationGame
    centres: np.ndarray
    config: dict

    discount = 1.0
    num_human_actions = num_robot_actions = len(MOVES)
    human_action_names = robot_action_names = MOVE_NAMES

    @property
    def learning_steps(self) -> int:
        return self.navigation.learning_steps

    @property
    def deployment_steps(self) -> int:
        return self.navigation.deployment_steps

    @property
    def horizon(self) -> int:
        return self.learning_steps + self.deployment_steps

    @property
    def num_states(self) -> int:
        return self.navigation.num_cells

    @property
    def num_features(self) -> int:
        return len(self.centres)

    @property
    def rationality(self) -> float:
        return self.navigation.rationality

    @property
    def mdp(self) -> DeterministicMDP:
        return self.navigation.mdp

    @property
    def start(self) -> int:
        """The cell every demonstration starts from (the middle of the grid)."""
        return self.navigation.start

    @cached_property
    def state_names(self) -> tuple[str, ...]:
        width = self.navigation.width
        return tuple(f"({cell // width},{cell % width})" for cell in range(self.num_states))

    @cached_property
    def features(self) -> torch.Tensor:
        """φ on every cell, [1, S, k] (a batch of one, as the batched solvers take it)."""
        return self.navigation.features(self.centres)[None]

    def rewards(self, theta: torch.Tensor) -> torch.Tensor:
        """φ(s)ᵀθ on every cell, [B, S], for θ [B, k]."""
        return torch.einsum("bsk,bk->bs", self.features, theta.to(self.features))

    def reward_at(self, theta, position) -> float:
        """θᵀφ(x) of a position x (grid coordinates, continuous: a cell's centre or where physics
        left the pinch site)."""
        return float(rbf_features(np.asarray(position, dtype=float), self.centres, self.navigation.sigma) @ theta)

    def next_cell(self, cell: int, move: int) -> int:
        """Where `move` leads from `cell` (a move off the grid keeps the cell, as grid_mdp's table)."""
        return int(self.mdp.next_state[cell, move])

    def move_between(self, before: int, after: int) -> int | None:
        """The available move that leads from `before` to `after`, None when no move does."""
        for move in range(self.num_human_actions):
            if self.mdp.valid[before, move] and self.next_cell(before, move) == after:
                return move
        return None

    def move_towards(self, cell: int, target: int) -> int:
        """The available move from `cell` whose next cell is nearest `target` (grid steps; ties to
        the lowest move): the move itself when `target` is one move away."""
        width = self.navigation.width

        def distance(move: int) -> int:
            row, col = divmod(self.next_cell(cell, move), width)
            return abs(row - target // width) + abs(col - target % width)

        return min((m for m in range(self.num_human_actions) if self.mdp.valid[cell, m]), key=distance)

    def path_of(self, start: int, moves) -> list[int]:
        """The cells `moves` make on the grid from `start`, start included."""
        path = [int(start)]
        for move in moves:
            path.append(self.next_cell(path[-1], move))
        return path
