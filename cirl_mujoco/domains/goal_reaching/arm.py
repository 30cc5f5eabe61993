"""The Jaco over the reach scene's grid as the arm of a goal-reaching world (goal_reaching.world).

A placement puts the pinch site over a cell at once (goal_reaching.scene.start_plan: IK from home, no
simulated time); a move sends it to a cell through the arm controller (goal_reaching.scene.move_plan), H
teleoperating or R driving: the same motion. What the world reads back is the physical pinch site:
its grid position and the cell under it, or the nearest cell, flagged inexact, when a failed move
left it off the grid. Plans run through physical_world.PlanRunner, so a failure is a status in the
Execution record and an unstable one stops the episode; the runner's count log holds the cell (row,
col) read back after every plan.
"""

from __future__ import annotations

import numpy as np

from cirl_mujoco.domains.goal_reaching.scene import (
    cell_index,
    cell_of,
    grid_coords,
    index_cell,
    move_plan,
    nearest_cell,
    start_plan,
)
from cirl_mujoco.domains.physical_world import PlanRunner
from cirl_mujoco.episode import Execution


class ReachArm:
    """`scene`: a reach scene showing the episode's RBF markers; `recorder`: its FrameRecorder (off
    when not recording); `observer(executor)` is called after every control update (tests).
    `placements` holds the recorder's frame count at each placement, where a phase's path starts."""

    def __init__(self, scene, seed: int, recorder, observer=None):
        self.scene = scene
        self.runner = PlanRunner(scene, seed, recorder, self._counts, observer)
        self.placements: list[int] = []

    @property
    def broken(self) -> str | None:
        return self.runner.broken

    @property
    def results(self):
        return self.runner.results

    def _counts(self) -> dict[str, int]:
        row, col = nearest_cell(self.scene, self.scene.ee_pos())
        return {"row": row, "col": col}

    def place(self, actor: str, cell: int) -> Execution:
        execution = self.runner.run(actor, None, lambda: start_plan(self.scene, index_cell(self.scene, cell), actor))
        recorder = self.runner.recorder
        self.placements.append(recorder.count)
        if recorder.enabled:
            recorder.record()  # a placement takes no physics steps: this frame shows the arm placed
        return execution

    def move(self, actor: str, action: int, cell: int) -> Execution:
        return self.runner.run(actor, action, lambda: move_plan(self.scene, index_cell(self.scene, cell), actor))

    def read(self) -> tuple[int, np.ndarray, bool]:
        position = self.scene.ee_pos()
        cell = cell_index(self.scene, nearest_cell(self.scene, position))
        return cell, grid_coords(self.scene, position), cell_of(self.scene, position) is not None
