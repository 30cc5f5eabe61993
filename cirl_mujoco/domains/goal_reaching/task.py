"""The goal-reaching task kind: the paper's navigation game with RBF rewards (tasks/goal-reaching-*.toml).

The spec fixes the abstract game (grid, horizon split, σ, R's rationality λ), the instructive human's
search and η cross-validation grid, the IRL fit's tolerance and the episode's default robot and
human model. An episode's trial (RBF centres, θ_GT, R's deployment start) is drawn from its seed.
The task plays the same protocol as the finite-game tasks (issue 8): `info(seed)` is what R knows
(a NavigationView of the episode, goal_reaching/view.py), `sample_theta(seed)` the episode's θ,
`new_world` its world (goal_reaching/world.py; physically, the Jaco over the reach scene), `agents`
the robot and human model by registry name (game family "navigation"), and `run_episode` plays it
through episode.Session and reports issue 3's figures (goal_reaching/episode.py). The batched
navigation experiments join physics through `PHYSICS_EXECUTOR` instead, the factory of a
`goal_reaching.navigation.PathExecutor`.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from cirl_mujoco.agents.learned import check_task
from cirl_mujoco.agents.protocol import HumanInfo, TaskInfo
from cirl_mujoco.agents.registry import is_privileged, make_human, make_robot
from cirl_mujoco.domains.episode_io import abandoned_on_failure, finish, reject_unknown_options, start_recording
from cirl_mujoco.domains.goal_reaching.navigation import NavigationGame, Trial
from cirl_mujoco.domains.goal_reaching.view import NavigationView
from cirl_mujoco.domains.spec import (
    EPISODE_SHARED,
    TaskSpec,
    agent_limits,
    check_episode_shared,
    human_options,
    merge_config,
    require,
)
from cirl_mujoco.episode import run_episode
from cirl_mujoco.errors import SpecError
from cirl_mujoco.splits import agent_seed

KIND = "goal-reaching"
SEARCHES = ("exact", "beam")
# The exact instructive search's candidate set grows about 4× per learning step (102,973 at 8 steps,
# 1.6 million at 10, built in ~7 s per process); beyond 10 steps the beam search is the way.
EXACT_MAX_LEARNING_STEPS = 10
MAX_IRL_BOUND = 1000.0  # irl.bound: a ceiling far past the prior's support, so a typo such as 1e300 is refused

# "module:function" of the physics executor factory, called in each worker process as
# factory(config: dict, seed: int) -> PathExecutor; without that module, --physics says it is not available.
PHYSICS_EXECUTOR = "cirl_mujoco.domains.goal_reaching.executor:make_executor"


def default_config() -> dict:
    return {
        "grid": {"width": 10, "height": 10},
        "horizon": 16,
        "learning_steps": 8,
        "num_features": 3,
        "sigma": 1.0,
        "rationality": 1.0,
        "instructive": {
            "search": "exact",
            "beam_width": 1000,
            "eta_grid": [0.0, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0],
            "validation_samples": 100,
        },
        # bound: θ̂ lies in [−bound, bound]^k; 1 is the prior's support, the paper's U([−1, 1]^k).
        "irl": {"tol": 1e-7, "max_iters": 100, "bound": 1.0},
        "episode": {"human": "expert", "robot": "irl", **EPISODE_SHARED},
        "scene": scene_defaults(),
    }


def scene_defaults() -> dict:
    """The reach scene's tunables a spec may set (goal_reaching.scene.default_reach_config), less what the game
    fixes: the grid's rows and columns and the RBF markers' centres and θ come from the trial."""
    from cirl_mujoco.domains.goal_reaching.scene import default_reach_config

    scene = default_reach_config()
    for key in ("rows", "cols"):
        del scene["grid"][key]
    for key in ("centres", "theta"):
        del scene["rbf"][key]
    return scene


def validate(config: dict, where: str) -> None:
    from cirl_mujoco.domains.scene_checks import check_scene

    check_scene(config["scene"], where)
    grid = config["grid"]
    for key in ("width", "height"):
        require(grid[key] >= 2, where, f"grid.{key}", f"must be ≥ 2, got {grid[key]}")
    cells = grid["width"] * grid["height"]
    require(config["horizon"] >= 2, where, "horizon", f"must be ≥ 2, got {config['horizon']}")
    require(
        1 <= config["learning_steps"] < config["horizon"],
        where,
        "learning_steps",
        f"must be in [1, horizon) = [1, {config['horizon']}), got {config['learning_steps']}",
    )
    check_num_features(config["num_features"], cells, where)
    require(config["sigma"] > 0, where, "sigma", f"(RBF width σ) must be > 0, got {config['sigma']}")
    require(config["rationality"] > 0, where, "rationality", f"(λ) must be > 0, got {config['rationality']}")
    inst = config["instructive"]
    require(
        inst["search"] in SEARCHES,
        where,
        "instructive.search",
        f"must be one of {', '.join(SEARCHES)}, got '{inst['search']}'",
    )
    require(
        inst["search"] != "exact" or config["learning_steps"] <= EXACT_MAX_LEARNING_STEPS,
        where,
        "instructive.search",
        f"= 'exact' supports learning_steps ≤ {EXACT_MAX_LEARNING_STEPS}, got {config['learning_steps']}; "
        "use 'beam' for longer demonstrations",
    )
    require(
        inst["beam_width"] >= 1, where, "instructive.beam_width", f"must be ≥ 1, got {inst['beam_width']}"
    )
    grid_eta = inst["eta_grid"]
    require(
        len(grid_eta) >= 1 and all(isinstance(e, (int, float)) and not isinstance(e, bool) for e in grid_eta),
        where,
        "instructive.eta_grid",
        f"must be a non-empty list of numbers, got {grid_eta}",
    )
    finite = all(0 <= e < float("inf") for e in grid_eta)
    require(finite, where, "instructive.eta_grid", f"η must be ≥ 0 and finite, got {grid_eta}")
    require(
        inst["validation_samples"] >= 2,
        where,
        "instructive.validation_samples",
        f"must be ≥ 2, got {inst['validation_samples']}",
    )
    check_episode_shared(config["episode"], where)
    require(config["irl"]["tol"] > 0, where, "irl.tol", f"must be > 0, got {config['irl']['tol']}")
    bound = config["irl"]["bound"]
    require(0 < bound <= MAX_IRL_BOUND, where, "irl.bound", f"must be in (0, {MAX_IRL_BOUND:g}], got {bound}")
    require(
        config["irl"]["max_iters"] >= 1,
        where,
        "irl.max_iters",
        f"must be ≥ 1, got {config['irl']['max_iters']}",
    )


def check_num_features(k: int, cells: int, where: str) -> None:
    """RBF centres are distinct cells, so 1 ≤ k ≤ number of cells."""
    require(1 <= k <= cells, where, "num_features", f"must be in [1, {cells}] (one centre per cell), got {k}")


def build(spec: TaskSpec, seed: int) -> GoalReachingTask:
    return GoalReachingTask(spec, seed)


@dataclass
class GoalReachingTask:
    """`cirl_mujoco.load("goal-reaching", seed=S)`: the abstract navigation game and the seed's trial,
    and one-episode runs with any robot and human model (see the module docstring)."""

    spec: TaskSpec
    seed: int

    family = "navigation"  # the agent registry's game family (agents/registry.py)
    theta_option = "theta"  # how results name θ (the trial's θ vector; no option sets it)

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def config(self) -> dict:
        return self.spec.config

    @cached_property
    def game(self) -> NavigationGame:
        return NavigationGame.from_config(self.config)

    def trial_of(self, seed: int) -> Trial:
        """Episode `seed`'s centres, θ_GT and R's deployment start, with the spec's number of features."""
        return self.game.sample_trial(self.config["num_features"], "run", 0, seed)

    @cached_property
    def trial(self) -> Trial:
        return self.trial_of(self.seed)

    def view(self, seed: int) -> NavigationView:
        return NavigationView(self.game, self.trial_of(seed).centres, self.config)

    def sample_theta(self, seed: int) -> np.ndarray:
        """Episode `seed`'s θ_GT, drawn with its trial from the seed (θ ~ U([−1, 1]^k))."""
        return self.trial_of(seed).theta

    def episode_options(self, seed: int) -> dict:
        """The run_episode options of the benchmark's episode `seed`: none, the seed draws the trial."""
        del seed
        return {}

    def info(self, seed: int) -> TaskInfo:
        """What R knows of episode `seed`: its view (ε = 0: R models H's noise by λ; agents/protocol)
        and a seed of R's own (splits.agent_seed), from which θ cannot be computed."""
        return TaskInfo(task=self.name, game=self.view(seed), epsilon=0.0, seed=agent_seed(seed, "robot"))

    def human_info(self, seed: int, theta) -> HumanInfo:
        """What H knows of episode `seed`: what R knows, θ, and a seed of H's own (not R's)."""
        fields = {**vars(self.info(seed)), "seed": agent_seed(seed, "human")}
        return HumanInfo(**fields, theta=tuple(float(t) for t in theta))

    @staticmethod
    def beta_for(human: str, beta: float | None) -> float | None:
        """The β a human model is given: only ever the one asked for (no built-in here takes one)."""
        del human
        return beta

    def agents(self, robot: str, human: str, beta: float | None = None, eta: float | None = None,
               robot_args: dict | None = None, human_args: dict | None = None, user: str | None = None):
        """Fresh robot and human objects by registry name (see agents/registry.py); outside ones in
        sandboxes with the spec's limits, their factories given `robot_args` / `human_args`, run as
        the OS user `user` if given."""
        check_task(robot, self)  # a learned robot on a game it was not trained on, in one line
        limits = agent_limits(self.config)
        return (make_robot(robot, family=self.family, args=robot_args, limits=limits, user=user),
                make_human(human, family=self.family, args=human_args, limits=limits, user=user, eta=eta,
                           **human_options(self.config, human, beta)))

    def new_world(self, seed: int, theta, physics: bool = True, record: bool = False, observer=None):
        """A fresh world for episode `seed` with θ: the reach scene (markers showing the trial's
        centres and θ, frames recorded when `record`) with the Jaco as its arm, or the abstraction."""
        from cirl_mujoco.domains.goal_reaching.world import CellArm, GoalReachingWorld

        view, trial = self.view(seed), self.trial_of(seed)
        if not physics:
            return GoalReachingWorld(view, theta, trial.deploy_start, CellArm(view))
        from cirl_mujoco.domains.goal_reaching.arm import ReachArm
        from cirl_mujoco.domains.goal_reaching.executor import reach_config_for
        from cirl_mujoco.domains.goal_reaching.scene import build_reach_scene, set_rbf
        from cirl_mujoco.sim.recorder import FrameRecorder

        try:
            scene = build_reach_scene(reach_config_for(self.config, view.num_features))
        except ValueError as err:  # the spec's grid or scene table does not make a buildable scene
            raise SpecError(f"goal-reaching scene: {err}") from None
        set_rbf(scene, trial.centres, theta)
        recorder = FrameRecorder(scene, every=None if record else 0)
        if recorder.enabled:
            recorder.record()
        return GoalReachingWorld(view, theta, trial.deploy_start, ReachArm(scene, seed, recorder, observer))

    def with_features(self, features: int) -> GoalReachingTask:
        """This task with `features` RBF features (the --features option)."""
        config = merge_config(self.config, {"num_features": int(features)}, f"{self.name} (--features)")
        check_num_features(config["num_features"], config["grid"]["width"] * config["grid"]["height"], self.name)
        return GoalReachingTask(dataclasses.replace(self.spec, config=config), self.seed)

    def run_episode(self, rrd=None, json_path=None, robot=None, human=None, features=None, eta=None, beta=None,
                    physics: bool = True, record=None, observer=None, agents=None, play=None,
                    **other) -> dict:
        """One episode with this task's seed; returns the results dict (and writes the .rrd / JSON).

        robot / human are registry names (default: the spec's), or `agents` gives ready objects
        (robot, human) to reuse across episodes; `features` sets k, `eta` the instructive human's η
        (default: cross-validated); `physics=False` plays the abstraction; `record` forces frame
        recording on or off (default: on when an .rrd is asked for); `observer(executor)` is called
        after every control update (tests); `play(task, game, trace, result)` is called once the
        episode is over (play/record.PlayCapture)."""
        reject_unknown_options(self.name, other)
        if features is not None:
            return self.with_features(features).run_episode(
                rrd, json_path, robot, human, None, eta, beta, physics, record, observer, agents, play)
        from cirl_mujoco.domains.goal_reaching import episode as goal_reaching_episode

        ep = self.config["episode"]
        robot_name, human_name = robot or ep["robot"], human or ep["human"]
        robot_agent, human_agent = agents if agents is not None else self.agents(robot_name, human_name, beta, eta)
        info, trial = self.info(self.seed), self.trial
        human_info = self.human_info(self.seed, trial.theta)
        wall0 = time.perf_counter()
        robot_agent.reset(human_info if is_privileged(robot_name) else info)
        human_agent.reset(human_info)
        as_run = {**self.config, "episode": dict(self.config["episode"])}  # only the episode's table changes
        as_run["episode"].update({"robot": robot_name, "human": human_name})
        eta_info = getattr(human_agent, "eta_info", None)
        if eta_info and eta_info["eta"] is not None:
            as_run["episode"]["eta"] = float(eta_info["eta"])
        if beta is not None:
            as_run["episode"]["beta"] = float(beta)

        record = bool(rrd) if record is None else record
        world = self.new_world(self.seed, trial.theta, physics, record, observer)
        recording = None
        if physics and rrd:
            from cirl_mujoco.viz.rerun import goal_reaching_blueprint

            recording = start_recording(rrd, world.arm.scene.model, self, goal_reaching_blueprint(), as_run)
        with abandoned_on_failure(recording):
            log = None
            if recording:
                from cirl_mujoco.viz.rerun import DecisionLog

                log = DecisionLog(recording)
            trace = run_episode(info.game, world, robot_agent, human_agent, trial.theta, log)
            result = {
                "task": self.name, "seed": self.seed, "robot": robot_name, "human": human_name,
                **goal_reaching_episode.episode_result(info.game, trial, world, trace, robot_agent, human_agent,
                                                       physics),
            }
            if physics:
                from cirl_mujoco.domains.physical_world import physics_figures

                result.update(physics_figures(trace.executions, world.arm.results, world.arm.scene))
            if recording:
                goal_reaching_episode.log_episode(recording, info.game, trial, world, result, robot_agent)
                recording.close()
        result["wall_seconds"] = time.perf_counter() - wall0
        result["logging_seconds"] = recording.seconds if recording else 0.0
        if play is not None:
            play(self, info.game, trace, result)
        return finish(result, as_run, json_path)

    @staticmethod
    def format_result(result: dict) -> str:
        from cirl_mujoco.domains.goal_reaching.episode import format_result

        return format_result(result)
