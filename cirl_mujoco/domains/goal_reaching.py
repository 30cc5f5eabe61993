"""The goal-reaching task kind: the paper's navigation game with RBF rewards (tasks/goal-reaching-*.toml).

The spec fixes the abstract game (grid, horizon split, σ, R's rationality λ), the instructive human's
search and η cross-validation grid, and the IRL fit's tolerance; experiments and episodes draw their
trials (centres and θ_GT) from a seed. The physical scene (the Jaco over a table divided into the
grid's cells) joins through `PHYSICS_EXECUTOR`, the factory of a `navigation_game.PathExecutor`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

from cirl_mujoco.domains.episode_io import finish, reject_unknown_options, start_recording
from cirl_mujoco.domains.navigation_game import HUMANS, NavigationGame, Trial
from cirl_mujoco.domains.spec import TaskSpec, merge_config, require

KIND = "goal-reaching"
SEARCHES = ("exact", "beam")
# The exact instructive search's candidate set grows about 4× per learning step (102,973 at 8 steps,
# 1.6 million at 10, built in ~7 s per process); beyond 10 steps the beam search is the way.
EXACT_MAX_LEARNING_STEPS = 10

# "module:function" of the physics executor factory, called in each worker process as
# factory(config: dict, seed: int) -> PathExecutor; without that module, --physics says it is not available.
PHYSICS_EXECUTOR = "cirl_mujoco.domains.reach_executor:make_executor"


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
        "irl": {"tol": 1e-7, "max_iters": 100},
        "episode": {"human": "expert"},
        "scene": scene_defaults(),
    }


def scene_defaults() -> dict:
    """The reach scene's tunables a spec may set (reach_scene.default_reach_config), less what the game
    fixes: the grid's rows and columns and the RBF markers' centres and θ come from the trial."""
    from cirl_mujoco.domains.reach_scene import default_reach_config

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
    human = config["episode"]["human"]
    require(human in HUMANS, where, "episode.human", f"must be one of {', '.join(HUMANS)}, got '{human}'")
    require(config["irl"]["tol"] > 0, where, "irl.tol", f"must be > 0, got {config['irl']['tol']}")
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
    """`cirl_mujoco.load("goal-reaching", seed=S)`: the abstract navigation game and the seed's trial."""

    spec: TaskSpec
    seed: int

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def config(self) -> dict:
        return self.spec.config

    @cached_property
    def game(self) -> NavigationGame:
        return NavigationGame.from_config(self.config)

    @cached_property
    def trial(self) -> Trial:
        """The episode's centres and θ_GT, drawn from the seed with the spec's number of features."""
        return self.game.sample_trial(self.config["num_features"], "run", 0, self.seed)

    def run_episode(self, rrd=None, json_path=None, human=None, features=None, eta=None, **other) -> dict:
        """One physical episode (see goal_reaching_episode); writes the .rrd and JSON if asked."""
        from cirl_mujoco.domains import goal_reaching_episode

        reject_unknown_options(self.name, other)
        config = self.config
        if features is not None:
            config = merge_config(config, {"num_features": int(features)}, f"{self.name} (--features)")
        where = self.name
        check_num_features(config["num_features"], config["grid"]["width"] * config["grid"]["height"], where)
        human = human or config["episode"]["human"]
        config = merge_config(config, {"episode": {"human": human}}, f"{self.name} (--human)")
        require(human in HUMANS, where, "human", f"must be one of {', '.join(HUMANS)}, got '{human}'")
        factory = None
        if rrd:
            from cirl_mujoco.viz.rerun import goal_reaching_blueprint

            def factory(model):
                return start_recording(rrd, model, self, goal_reaching_blueprint(), config)

        result = goal_reaching_episode.run_physical_episode(config, self.seed, human, eta, factory)
        return finish({"task": self.name, "seed": self.seed, **result}, config, json_path)

    @staticmethod
    def format_result(result: dict) -> str:
        from cirl_mujoco.domains.goal_reaching_episode import format_result

        return format_result(result)
