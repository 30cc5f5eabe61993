"""The chef-world task kind: the ChefWorld CIRL game built from a spec (tasks/chef-world-*.toml),
played in the physical kitchen (`kitchen.scene`, seen through `kitchen.world.KitchenWorld`).

The spec's `game` table defines the abstract game (`kitchen.game.chef_world`); its `episode`
table says which recipe H wants, which robot and human model play, and R's execution noise ε; its
`scene` table is the kitchen's config (`kitchen.scene.default_kitchen_config`).
"""

from __future__ import annotations

import functools
from functools import cached_property

import numpy as np

from cirl_mujoco.domains.finite_task import FiniteGameTask, check_epsilon
from cirl_mujoco.domains.kitchen.game import DISCOUNT, FIRST, ChefWorld, check_recipes, chef_world
from cirl_mujoco.domains.spec import EPISODE_SHARED, TaskSpec, check_episode_shared, require
from cirl_mujoco.errors import SpecError

KIND = "chef-world"


def default_config() -> dict:
    from cirl_mujoco.domains.kitchen.scene import default_kitchen_config

    return {
        "game": {
            "recipes": [[1, 1, 1, 0], [0, 1, 1, 1], [2, 0, 0, 1], [0, 2, 1, 0]],
            "horizon": 6,
            "discount": DISCOUNT,
            "first": "human",
        },
        "episode": {"recipe": 0, "robot": "cirl-exact", "human": "rational", "beta": 5.0, "epsilon": 0.005,
                    **EPISODE_SHARED},
        "scene": default_kitchen_config(),
    }


def validate(config: dict, where: str) -> None:
    from cirl_mujoco.domains.kitchen.scene import OBJECT_SETS
    from cirl_mujoco.domains.scene_checks import check_scene

    game, episode = config["game"], config["episode"]
    try:
        recipes = check_recipes(game["recipes"])
    except SpecError as err:
        raise SpecError(f"{where}: game.{err}") from None
    require(1 <= game["horizon"] <= 100, where, "game.horizon", f"must be in [1, 100], got {game['horizon']}")
    require(0.0 <= game["discount"] <= 1.0, where, "game.discount", f"must lie in [0, 1], got {game['discount']}")
    require(game["first"] in FIRST, where, "game.first", f"must be one of {', '.join(FIRST)}, got '{game['first']}'")
    check_recipe_index(episode["recipe"], len(recipes), where, "episode.recipe")
    require(episode["beta"] >= 0 and np.isfinite(episode["beta"]), where, "episode.beta",
            f"(Boltzmann β) must be ≥ 0 and finite, got {episode['beta']}")
    check_episode_shared(config["episode"], where)
    check_epsilon(episode["epsilon"], where)
    scene = config["scene"]
    # Before check_scene, whose message names the office's sets too: the kitchen has no tall units.
    require(scene["objects"] in OBJECT_SETS, where, "scene.objects",
            f"must be one of {', '.join(OBJECT_SETS)} in the kitchen, got '{scene['objects']}'")
    check_scene(scene, where)
    units, most = scene["layout"]["units_per_bin"], int(recipes.max())
    require(units >= most, where, "scene.layout.units_per_bin",
            f"must be ≥ {most} (the most units of one ingredient a recipe needs), got {units}")


def check_recipe_index(recipe: int, count: int, where: str, key: str = "recipe") -> None:
    """A recipe index names a θ: it must be one of the spec's recipes."""
    require(0 <= recipe < count, where, key, f"must index one of the {count} recipes (0..{count - 1}), got {recipe}")


def build(spec: TaskSpec, seed: int) -> ChefWorldTask:
    return ChefWorldTask(spec, seed)


@functools.lru_cache(maxsize=16)
def _world(recipes: tuple, horizon: int, discount: float, first: str) -> ChefWorld:
    """One ChefWorld per game config and process: every episode's task shares its game object, so
    what agents derive from a game (keyed by the object) is computed once, not once an episode."""
    return chef_world([list(r) for r in recipes], horizon, discount, first)


class ChefWorldTask(FiniteGameTask):
    """`cirl_mujoco.load("chef-world")`: the abstract ChefWorld game, the kitchen, episode runs."""

    theta_option = "recipe"
    plot_belief_mean = False
    outcome_keys = ("pot", "ruined")

    @cached_property
    def world(self) -> ChefWorld:
        game = self.config["game"]
        return _world(tuple(map(tuple, game["recipes"])), game["horizon"], game["discount"], game["first"])

    @property
    def game(self):
        return self.world.game

    def theta_index(self, value) -> int:
        recipe = self.config["episode"]["recipe"] if value is None else value
        if isinstance(recipe, bool) or not isinstance(recipe, (int, np.integer)):
            raise SpecError(f"{self.name}: 'recipe' must be an integer, got {recipe!r}")
        check_recipe_index(int(recipe), self.game.num_theta, self.name)
        return int(recipe)

    def theta_label(self, index: int) -> int:
        return int(index)

    def build_scene(self, seed: int = 0):
        from cirl_mujoco.domains.kitchen.scene import build_kitchen_scene

        return build_kitchen_scene(self.config["scene"], self.world.ingredients, seed)

    def make_world(self, scene, theta_index: int, seed: int, recorder, observer):
        from cirl_mujoco.domains.kitchen.world import KitchenWorld

        return KitchenWorld(self.world, scene, theta_index, seed, recorder, self.config["game"]["first"], observer)

    def blueprint(self):
        from cirl_mujoco.viz.rerun import chef_world_blueprint

        return chef_world_blueprint()

    def intended_effect(self, actor: str, action: int) -> dict:
        from cirl_mujoco.domains.kitchen.game import WAIT
        from cirl_mujoco.domains.kitchen.scene import INGREDIENTS

        return {} if action == WAIT else {INGREDIENTS[action - 1][0]: 1}

    def outcome(self, world, trace, theta_index: int) -> dict:
        """The pot's contents (read back, or the abstract state's pot), and whether the dish is
        H's recipe, unruined."""
        from cirl_mujoco.domains.kitchen.scene import INGREDIENTS
        from cirl_mujoco.domains.kitchen.world import KitchenWorld

        names = [name for name, _ in INGREDIENTS[: self.world.ingredients]]
        if isinstance(world, KitchenWorld):
            contents, ruined = world.contents(), world.ruined
        else:
            pot = self.world.pot(world.state)
            ruined = pot is None
            contents = np.zeros(self.world.ingredients, dtype=np.int64) if ruined else np.asarray(pot)
        recipe = self.world.recipes[theta_index]
        return {
            "recipe_counts": recipe.tolist(),
            "pot": {name: int(c) for name, c in zip(names, contents, strict=True)},
            "ruined": bool(ruined),
            "dish_complete": bool(not ruined and np.array_equal(contents, recipe)),
        }

    @staticmethod
    def format_result(result: dict) -> str:
        ok = sum(s["status"] == "ok" for s in result["statuses"])
        lines = [f"recipe {result['recipe']} {result['recipe_counts']}, "
                 f"{result['human']} human, {result['robot']} robot"]
        lines += [f"  t={s['t']} {s['state']}: H {s['human']} (R saw {s['observed_human']}), R {s['robot']}"
                  for s in result["steps"]]
        lines += [
            f"pot: {result['pot']}  dish complete: {result['dish_complete']}  return {result['return']:.4f}",
            f"statuses: {ok}/{len(result['statuses'])} ok",
        ]
        if result["beliefs"]:
            belief = [round(p, 3) for p in result["beliefs"][-1]]
            lines.append(f"R's belief over recipes at its last decision: {belief}")
        if result.get("physics"):
            lines.append(f"sim {result['sim_seconds']:.2f} s in {result['wall_seconds']:.2f} s wall, "
                         f"randomization {result['randomization']['level']}")
        if result["stopped_early"]:
            lines.append(f"stopped early: {result['stopped_early']}")
        return "\n".join(lines)
