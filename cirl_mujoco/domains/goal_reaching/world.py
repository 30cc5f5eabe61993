"""One goal-reaching episode as an episode.World: the navigation game's phases, played by an arm.

`start()` puts the arm at the middle cell. Each learning step (t < L) executes H's move (the arm
teleoperated to the next cell) and ignores R's; what R is shown of H is the move the cells read back
before and after make (None when the change matches no move). After the last learning step the
arm is put at the episode's deployment start, so the observation R gets at t = L holds that cell
and H's last move. Each deployment step executes R's move. Learning steps pay 0; a deployment step
pays θᵀφ(x) of where the move left the pinch site, x in grid coordinates. A move off the grid keeps
the cell (the arm is sent to the cell it is in), as grid_mdp's next-state table has it.

The arm is `CellArm`, the abstraction (the arm is wherever it was sent, x is the cell's centre), or
`goal_reaching.arm.ReachArm`, the Jaco in the reach scene, where x is the physical pinch site and the cell
is the one under it (the nearest, flagged inexact, when a failed move left it off the grid). A
physical failure is a status in the Execution records; after an unstable one the episode stops.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cirl_mujoco.domains.goal_reaching.view import NavigationView
from cirl_mujoco.episode import Execution, StepOutcome

DEMONSTRATION, DEPLOYMENT = "demonstration", "deployment"


@dataclass(frozen=True)
class Move:
    """One plan as the world ran it: its phase, who ran it, the move (None: the arm put at the
    phase's start cell), the cell it was sent to, the cell read back after it, the pinch site's
    grid position then (x = col, y = row), whether that position lies over the grid, and the
    execution record."""

    phase: str
    actor: str
    action: int | None
    target: int
    cell: int
    position: np.ndarray
    exact: bool
    execution: Execution


class CellArm:
    """The abstraction's arm: at once exactly where it was sent."""

    broken = None

    def __init__(self, view: NavigationView):
        self.view = view
        self.cell: int | None = None

    def place(self, actor: str, cell: int) -> Execution:
        self.cell = cell
        return Execution(actor, None, "ok", 0.0, 0)

    def move(self, actor: str, action: int, cell: int) -> Execution:
        self.cell = cell
        return Execution(actor, action, "ok", 0.0, 0)

    def read(self) -> tuple[int, np.ndarray, bool]:
        return self.cell, self.view.navigation.positions[self.cell].copy(), True


class GoalReachingWorld:
    """The world of one episode with θ (the human's, [k]) and R's deployment start cell; `moves`
    lists every plan it ran, in order."""

    def __init__(self, view: NavigationView, theta, deploy_start: int, arm):
        self.view, self.arm = view, arm
        self.theta = np.asarray(theta, dtype=np.float64)
        self.deploy_start = int(deploy_start)
        self.moves: list[Move] = []
        self.t = 0
        self._pending: list[Execution] = []  # the start placement, reported with the first step

    def start(self) -> int:
        placed = self._run(DEMONSTRATION, "human", None, self.view.start)
        self._pending = [placed.execution]
        return placed.cell

    def step(self, human_action: int, robot_action: int) -> StepOutcome:
        view, t = self.view, self.t
        if not 0 <= t < view.horizon:
            raise RuntimeError(f"step {t} is outside the episode's horizon {view.horizon}")
        learning = t < view.learning_steps
        before = self.moves[-1].cell
        actor, action = ("human", human_action) if learning else ("robot", robot_action)
        move = self._run(DEMONSTRATION if learning else DEPLOYMENT, actor, action, view.next_cell(before, action))
        executions, self._pending = [*self._pending, move.execution], []
        observed = view.move_between(before, move.cell) if learning else None
        reward = 0.0 if learning else view.reward_at(self.theta, move.position)
        self.t += 1
        last = move
        if self.t == view.learning_steps and self.arm.broken is None:
            last = self._run(DEPLOYMENT, "robot", None, self.deploy_start)
            executions.append(last.execution)
        return StepOutcome(last.cell, observed, reward, executions, stop=self.arm.broken, exact=last.exact)

    def cells(self, phase: str) -> list[int]:
        """The cells read back in `phase`: after its start placement, then after each move."""
        return [m.cell for m in self.moves if m.phase == phase]

    def _run(self, phase: str, actor: str, action: int | None, target: int) -> Move:
        execution = self.arm.place(actor, target) if action is None else self.arm.move(actor, action, target)
        cell, position, exact = self.arm.read()
        move = Move(phase, actor, action, target, int(cell), np.asarray(position, dtype=np.float64), bool(exact),
                    execution)
        self.moves.append(move)
        return move
