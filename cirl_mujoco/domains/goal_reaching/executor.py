"""The goal-reaching task's physics hook: `make_executor(config, seed)` -> a goal_reaching.navigation.PathExecutor.

The factory for domains/goal_reaching/task.py's PHYSICS_EXECUTOR ("cirl_mujoco.domains.goal_reaching.executor:
make_executor"); the benchmark runner calls it once per worker process. The executor runs each
abstract path in the reach scene (goal_reaching/scene.py): the arm is placed at the path's first cell
(executor.PlaceArm, no simulated time), then every further cell is one `move_plan` through the arm
controller, whoever "drives" (phase "demonstration": H teleoperates, Plan.actor "human";
"deployment": R, actor "robot"). After each move the physical end-effector is read back and
discretised with goal_reaching.scene.nearest_cell; those cells, not the commanded ones, are returned (an
end-effector off the grid, only possible after a failed move, is reported as the nearest cell).

Every call starts from a reset scene, so a path's outcome depends on the path and the trial only,
never on which paths ran before in this process: results do not change with how trials are chunked
across workers. Nothing here is random; `seed` is accepted for the factory signature and unused.
The markers show the trial's centres and θ (goal_reaching.scene.set_rbf); one scene is built per feature count.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from cirl_mujoco.domains.goal_reaching.scene import (
    build_reach_scene,
    cell_centre,
    cell_index,
    default_reach_config,
    grid_coords,
    index_cell,
    move_plan,
    nearest_cell,
    set_rbf,
    start_plan,
)
from cirl_mujoco.sim.executor import Executor

PHASE_ACTOR = {"demonstration": "human", "deployment": "robot"}


def _merge(base: dict, override: dict) -> dict:
    """`override` deep-merged over a copy of `base` (the task spec validated the keys already)."""
    out = copy.deepcopy(base)
    for key, value in override.items():
        out[key] = _merge(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def reach_config_for(task_config: dict, num_features: int = 0) -> dict:
    """The reach scene config of a goal-reaching task config: its grid (width = cols, height = rows),
    `num_features` placeholder markers, and the task's optional "scene" table merged over the
    defaults (e.g. scene.grid.cell_size, scene.arm.min_move_time)."""
    grid = task_config.get("grid", {})
    config = default_reach_config(
        rows=int(grid.get("height", 10)),
        cols=int(grid.get("width", 10)),
        centres=np.zeros((num_features, 2)),
        theta=np.zeros(num_features),
    )
    return _merge(config, task_config.get("scene", {}))


@dataclass
class PathRun:
    """One executed path: phase, the commanded cells, the realized cells, the executor status of
    the start placement and of each move, and the end-effector position after each (world [T+1, 3]
    and grid coordinates x = col, y = row [T+1, 2], e.g. for RBF rewards of physical positions)."""

    phase: str
    trial: tuple[str, int]
    planned: np.ndarray
    realized: np.ndarray
    statuses: list[str]
    ee: np.ndarray
    grid_xy: np.ndarray
    wall_seconds: float = 0.0
    sim_seconds: float = 0.0
    details: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return all(s == "ok" for s in self.statuses)


class ReachPathExecutor:
    """Runs abstract cell paths in the reach scene (see the module docstring). `last` is the latest
    PathRun; `status_counts` tallies every status seen; `keep_history` keeps every PathRun in
    `history` (off by default: the benchmark runs thousands). `recorder`, when set, is handed to
    every plan run (a FrameRecorder of the scene `executor_for` returns, for Rerun logs)."""

    def __init__(self, task_config: dict, keep_history: bool = False):
        self.task_config = copy.deepcopy(task_config)
        self.keep_history = keep_history
        self.history: list[PathRun] = []
        self.last: PathRun | None = None
        self.status_counts: dict[str, int] = {}
        self._executors: dict[int, Executor] = {}
        self.recorder = None

    def executor_for(self, num_features: int) -> Executor:
        """The (cached) executor of the scene built with `num_features` markers."""
        if num_features not in self._executors:
            scene = build_reach_scene(reach_config_for(self.task_config, num_features))
            self._executors[num_features] = Executor(scene)
        return self._executors[num_features]

    @property
    def last_statuses(self) -> list[str]:
        """Executor status of each cell of the latest path (goal_reaching.navigation.PathExecutor)."""
        return list(self.last.statuses) if self.last else []

    def __call__(self, trial, phase: str, path) -> np.ndarray:
        if phase not in PHASE_ACTOR:
            raise ValueError(f"phase must be one of {tuple(PHASE_ACTOR)}, got {phase!r}")
        path = np.asarray(path, dtype=np.int64).ravel()
        ex = self.executor_for(len(trial.theta))
        scene = ex.scene
        ex.reset()
        set_rbf(scene, trial.centres, trial.theta)
        actor = PHASE_ACTOR[phase]
        statuses, details, ee, realized = [], [], [], []
        wall = sim = 0.0
        for i, index in enumerate(path):
            cell = index_cell(scene, index)
            plan = start_plan(scene, cell, actor) if i == 0 else move_plan(scene, cell, actor)
            result = ex.run(plan, self.recorder)
            statuses.append(result.status)
            details.append(result.detail)
            wall += result.wall_seconds
            sim += result.sim_seconds
            position = scene.ee_pos()
            ee.append(position)
            realized.append(cell_index(scene, nearest_cell(scene, position)))
        ee_array = np.array(ee)
        run = PathRun(
            phase=phase,
            trial=(getattr(trial, "stream", ""), int(getattr(trial, "index", -1))),
            planned=path.copy(),
            realized=np.array(realized, dtype=np.int64),
            statuses=statuses,
            ee=ee_array,
            grid_xy=grid_coords(scene, ee_array),
            wall_seconds=wall,
            sim_seconds=sim,
            details=details,
        )
        for status in statuses:
            self.status_counts[status] = self.status_counts.get(status, 0) + 1
        self.last = run
        if self.keep_history:
            self.history.append(run)
        return run.realized.copy()

    def target(self, num_features: int, index: int) -> np.ndarray:
        """World position the end-effector is sent to for a row-major cell index."""
        scene = self.executor_for(num_features).scene
        return cell_centre(scene, index_cell(scene, index))


def make_executor(config: dict, seed: int) -> ReachPathExecutor:
    """The PathExecutor factory for domains.goal_reaching.PHYSICS_EXECUTOR (seed unused: the
    physics is deterministic and takes no random choices)."""
    del seed
    return ReachPathExecutor(config)
