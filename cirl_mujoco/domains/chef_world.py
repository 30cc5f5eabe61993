"""The chef-world task kind: the ChefWorld CIRL game built from a spec (tasks/chef-world-*.toml).

The spec's `game` table defines the abstract game (`chef_world_game.chef_world`); its `episode`
table says which recipe the human wants in an episode. The task object carries the game and the
world's state map; the physical kitchen joins it as a `scene` built from a further spec table.
"""

from __future__ import annotations

from functools import cached_property

from cirl_mujoco.domains.chef_world_game import DISCOUNT, FIRST, ChefWorld, check_recipes, chef_world
from cirl_mujoco.domains.episode_io import abandoned_on_failure, finish, reject_unknown_options, start_recording
from cirl_mujoco.domains.spec import TaskSpec, require
from cirl_mujoco.errors import SpecError

KIND = "chef-world"


def default_config() -> dict:
    return {
        "game": {
            "recipes": [[1, 1, 1, 0], [0, 1, 1, 1], [2, 0, 0, 1], [0, 2, 1, 0]],
            "horizon": 6,
            "discount": DISCOUNT,
            "first": "human",
        },
        "episode": {"recipe": 0, "solver": "generalized", "human": "rational", "beta": 5.0},
        # The physical kitchen (sim.kitchen): units stocked per ingredient bin (≥ horizon, so no bin
        # can run out before the episode ends).
        "scene": {"units_per_bin": 8},
    }


def validate(config: dict, where: str) -> None:
    game, episode = config["game"], config["episode"]
    try:
        recipes = check_recipes(game["recipes"])
    except SpecError as err:
        raise SpecError(f"{where}: game.{err}") from None
    require(game["horizon"] >= 1, where, "game.horizon", f"must be ≥ 1, got {game['horizon']}")
    require(
        0.0 <= game["discount"] <= 1.0, where, "game.discount", f"must lie in [0, 1], got {game['discount']}"
    )
    require(
        game["first"] in FIRST,
        where,
        "game.first",
        f"must be one of {', '.join(FIRST)}, got '{game['first']}'",
    )
    check_recipe_index(episode["recipe"], len(recipes), where)
    _check_episode(where, episode["solver"], episode["human"], episode["beta"])
    units = config["scene"]["units_per_bin"]
    require(units >= game["horizon"], where, "scene.units_per_bin", f"must be ≥ game.horizon, got {units}")


def _check_episode(where: str, solver: str, human: str, beta: float) -> None:
    from cirl_mujoco.core.solvers.pomdp import HUMANS, METHODS

    require(solver in METHODS, where, "solver", f"must be one of {', '.join(METHODS)}, got '{solver}'")
    require(human in HUMANS, where, "human", f"must be one of {', '.join(HUMANS)}, got '{human}'")
    require(beta >= 0, where, "beta", f"(Boltzmann β) must be ≥ 0, got {beta}")


def check_recipe_index(recipe: int, count: int, where: str) -> None:
    """A recipe index names a θ: it must be one of the spec's recipes."""
    message = f"must index one of the {count} recipes (0..{count - 1}), got {recipe}"
    require(0 <= recipe < count, where, "episode.recipe", message)


def build(spec: TaskSpec, seed: int) -> ChefWorldTask:
    return ChefWorldTask(spec, seed)


class ChefWorldTask:
    """`cirl_mujoco.load("chef-world")`: the abstract ChefWorld game and the episode's recipe."""

    def __init__(self, spec: TaskSpec, seed: int):
        self.spec, self.seed, self.name = spec, seed, spec.name
        self.config = spec.config

    @cached_property
    def world(self) -> ChefWorld:
        game = self.config["game"]
        return chef_world(game["recipes"], game["horizon"], game["discount"], game["first"])

    @property
    def game(self):
        return self.world.game

    @property
    def recipe(self) -> int:
        """The θ index of the human's recipe in an episode."""
        return self.config["episode"]["recipe"]

    def run_episode(self, rrd=None, json_path=None, recipe=None, solver=None, human=None, beta=None, **other):
        """One physical episode: solve the game, then play the policy in the kitchen (see
        chef_world_episode); returns the results dict and writes the .rrd / JSON if asked."""
        import time

        import numpy as np

        from cirl_mujoco.core.solvers import solve
        from cirl_mujoco.domains.chef_world_episode import KitchenWorld
        from cirl_mujoco.episode import run_cirl_episode
        from cirl_mujoco.sim.executor import FrameRecorder
        from cirl_mujoco.sim.kitchen import build_kitchen_scene, default_kitchen_config

        reject_unknown_options(self.name, other)
        ep = self.config["episode"]
        recipe = ep["recipe"] if recipe is None else recipe
        solver, human = solver or ep["solver"], human or ep["human"]
        beta = (ep["beta"] if beta is None else beta) if human == "boltzmann" else beta
        check_recipe_index(recipe, self.game.num_theta, self.name)
        _check_episode(self.name, solver, human, 0.0 if beta is None else beta)
        wall0 = time.perf_counter()
        solved = solve(self.game, method=solver, human=human, beta=beta)
        scene_config = default_kitchen_config(self.world.ingredients, self.config["scene"]["units_per_bin"])
        scene = build_kitchen_scene(scene_config)
        recorder = FrameRecorder(scene, every=None if rrd else 0)
        if recorder.enabled:
            recorder.record()
        world = KitchenWorld(self.world, scene, recorder, self.config["game"]["first"])
        log = None
        if rrd:
            from cirl_mujoco.viz.rerun import GameBeliefLog, chef_world_blueprint

            recording = start_recording(rrd, scene.model, self, chef_world_blueprint())
            log = GameBeliefLog(recording, self.game, plot_mean=False)
        else:
            recording = None
        with abandoned_on_failure(recording):
            trace = run_cirl_episode(self.game, solved.policy, recipe, world, np.random.default_rng(self.seed), log)
            if recording:
                from cirl_mujoco.viz.rerun import log_physics

                log_physics(recording, scene, recorder.arrays(), world.results)
                recording.close()
        contents = world.contents()
        names = self.game.human_action_names
        result = {
            "task": self.name,
            "seed": self.seed,
            "recipe": recipe,
            "recipe_counts": self.world.recipes[recipe].tolist(),
            "solver": solver,
            "human": human,
            "beta": beta,
            "solver_value": solved.value,
            "solver_stats": solved.stats,
            "pot": {name: int(c) for name, c in zip(scene.extra.ingredient_names, contents, strict=True)},
            "dish_complete": bool(np.array_equal(contents, self.world.recipes[recipe])) and not world.ruined,
            "return": trace.discounted_return(self.game.discount),
            "rewards": trace.rewards,
            "steps": [
                {"t": t, "state": self.game.state_names[s], "human": names[h], "robot": names[r],
                 "observed_human": None if o is None else names[o]}
                for t, (s, h, r, o) in enumerate(zip(trace.states, trace.human_actions, trace.robot_actions,
                                                     trace.observed_human_actions, strict=False))
            ],
            "beliefs": [b.probs.tolist() for b in trace.beliefs],
            "statuses": [{"actor": e.actor, "action": names[e.action], "status": e.status}
                         for e in trace.executions],
            "stopped_early": trace.stopped_early,
            "sim_seconds": float(scene.data.time),
            "wall_seconds": time.perf_counter() - wall0,
            "logging_seconds": recording.seconds if recording else 0.0,
        }
        return finish(result, self.config, json_path)

    @staticmethod
    def format_result(result: dict) -> str:
        ok = sum(s["status"] == "ok" for s in result["statuses"])
        lines = [
            f"recipe {result['recipe']} {result['recipe_counts']}, {result['human']} human, "
            f"{result['solver']} solver (value {result['solver_value']:.4f})",
        ]
        lines += [f"  t={s['t']} {s['state']}: H {s['human']} (R saw {s['observed_human']}), R {s['robot']}"
                  for s in result["steps"]]
        lines += [
            f"pot: {result['pot']}  dish complete: {result['dish_complete']}  return {result['return']:.4f}",
            f"R's final belief over recipes: {[round(p, 3) for p in result['beliefs'][-1]]}",
            f"statuses: {ok}/{len(result['statuses'])} ok;  sim {result['sim_seconds']:.2f} s in "
            f"{result['wall_seconds']:.2f} s wall",
        ]
        if result["stopped_early"]:
            lines.append(f"stopped early: {result['stopped_early']}")
        return "\n".join(lines)
