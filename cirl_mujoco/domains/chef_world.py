"""The chef-world task kind: the ChefWorld CIRL game built from a spec (tasks/chef-world-*.toml).

The spec's `game` table defines the abstract game (`chef_world_game.chef_world`); its `episode`
table says which recipe the human wants in an episode. The task object carries the game and the
world's state map; the physical kitchen joins it as a `scene` built from a further spec table.
"""

from __future__ import annotations

from functools import cached_property

from cirl_mujoco.domains.chef_world_game import DISCOUNT, TURNS, ChefWorld, check_recipes, chef_world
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
        "episode": {"recipe": 0},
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
        game["first"] in TURNS,
        where,
        "game.first",
        f"must be one of {', '.join(TURNS)}, got '{game['first']}'",
    )
    check_recipe_index(episode["recipe"], len(recipes), where)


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
