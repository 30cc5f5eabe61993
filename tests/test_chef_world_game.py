"""ChefWorld as a CIRL game: its states and rules, what optimal play looks like, and its task specs."""

import numpy as np
import pytest

from cirl_mujoco.core import Belief, solve
from cirl_mujoco.core.solvers.bounds import full_information_bound
from cirl_mujoco.domains import registry
from cirl_mujoco.domains.kitchen.game import WAIT, chef_world, random_recipes
from cirl_mujoco.errors import SpecError

RECIPES = [[1, 1, 0], [0, 1, 1], [2, 0, 0]]


def play(world, result, recipe):
    """One episode of the rational optimal policy for `recipe`; the (mover, action, pot) trace and return."""
    game = world.game
    s = int(np.flatnonzero(game.initial.sum(axis=1))[0])
    belief = Belief.from_probs(game.initial[s])
    trace, total = [], 0.0
    for t in range(game.horizon):
        a_r = result.policy.robot_action(t, s, belief)
        a_h = int(np.argmax(result.policy.human_distribution(t, s, belief, recipe)))
        total += game.discount**t * game.reward[s, a_h, a_r, recipe]
        trace.append((world.turn(s), a_h, a_r))
        belief = result.policy.update_belief(t, s, belief, a_h)
        s = int(np.argmax(game.transition[s, a_h, a_r]))
    return trace, total, world.pot(s)


def test_states_are_the_pots_on_the_way_to_some_recipe():
    world = chef_world(RECIPES, 4)
    expected = {(0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0), (0, 0, 1), (0, 1, 1), (2, 0, 0)}
    assert set(world.pots) == expected
    assert world.game.num_states == 2 * len(expected) + 1
    assert world.game.num_human_actions == world.game.num_robot_actions == 4
    assert world.state((0, 1, 0), "robot") == 2 * world.pots.index((0, 1, 0)) + 1
    assert world.state((0, 2, 0), "human") == world.ruined
    assert world.pot(world.ruined) is None and world.turn(world.ruined) is None
    start = np.flatnonzero(world.game.initial.sum(axis=1))
    assert start.tolist() == [world.state((0, 0, 0), "human")]
    np.testing.assert_allclose(world.game.prior, np.full(3, 1 / 3))


def test_moves_follow_the_turns_and_pay_on_completion():
    world = chef_world(RECIPES, 4)
    T, R = world.game.transition, world.game.reward
    s = world.state((1, 0, 0), "human")
    add = [1 + i for i in range(3)]
    # H adds ingredient 1 on its turn: the pot gains it, R moves next, recipe 0 is complete.
    assert T[s, add[1], WAIT, world.state((1, 1, 0), "robot")] == 1.0
    assert R[s, add[1], WAIT].tolist() == [1.0, 0.0, 0.0]
    assert R[s, add[0], WAIT].tolist() == [0.0, 0.0, 1.0]
    # waiting passes the turn; acting out of turn ruins the dish; overfilling ruins it.
    assert T[s, WAIT, WAIT, world.state((1, 0, 0), "robot")] == 1.0
    assert T[s, add[0], add[2], world.ruined] == 1.0
    assert T[s, add[2], WAIT, world.ruined] == 1.0  # (1, 0, 1) fits no recipe
    assert T[world.state((2, 0, 0), "human"), add[0], WAIT, world.ruined] == 1.0
    assert R[s, WAIT].sum() == 0.0
    assert np.all(T[world.ruined, :, :, world.ruined] == 1.0)
    assert R[world.ruined].sum() == 0.0


@pytest.mark.parametrize("recipe", range(3))
def test_optimal_play_cooks_the_humans_recipe(recipe):
    world = chef_world(RECIPES, 4)
    result = solve(world.game, "generalized")
    trace, total, pot = play(world, result, recipe)
    assert tuple(pot) == tuple(RECIPES[recipe])
    assert total == pytest.approx(world.game.discount**1)  # two units: H adds one, R adds the other
    for turn, a_h, a_r in trace:
        assert (a_r if turn == "human" else a_h) == WAIT  # nobody ever acts out of turn


def test_robot_first_must_wait_for_the_human():
    world = chef_world([[1, 0], [0, 1]], 2, first="robot")
    assert solve(world.game, "naive").value == pytest.approx(0.95)
    assert solve(world.game, "generalized").value == pytest.approx(0.95)
    assert full_information_bound(world.game) == pytest.approx(1.0)  # knowing θ, R would cook at once
    assert solve(world.game, "generalized", horizon=1).value == pytest.approx(0.5)  # R can only guess


def test_solvers_agree_on_chef_world():
    game = chef_world(random_recipes(3, 3, 3, seed=2), 5).game
    naive = solve(game, "naive")
    assert solve(game, "generalized").value == pytest.approx(naive.value, abs=1e-9)
    assert solve(game, "point-based").value <= naive.value + 1e-9


def test_random_recipes_are_distinct_and_sized():
    recipes = random_recipes(4, 6, 3, seed=1)
    assert recipes.shape == (6, 4)
    assert np.all(recipes.sum(axis=1) == 3)
    assert len({tuple(r) for r in recipes.tolist()}) == 6
    np.testing.assert_array_equal(recipes, random_recipes(4, 6, 3, seed=1))
    with pytest.raises(SpecError, match="only 3 distinct recipes"):
        random_recipes(2, 4, 2, seed=0)


@pytest.mark.parametrize(
    "recipes, message",
    [
        ([[1, 1, 0], [1, 1]], "one count per ingredient"),
        ([[1], [2]], "1 ingredients, must be 2 to 7"),
        ([[1] * 8], "8 ingredients"),
        ([[1, 0], [1, 0]], "identical"),
        ([[1, -1]], "≥ 0"),
        ([[0, 0], [1, 0]], "recipe 0 is empty"),
        ([[1.5, 0]], "integers"),
        ([], "non-empty"),
    ],
)
def test_bad_recipes_are_clear_errors(recipes, message):
    with pytest.raises(SpecError, match=message):
        chef_world(recipes, 3)


def test_bad_turn_is_a_clear_error():
    with pytest.raises(SpecError, match="first: must be one of human, robot"):
        chef_world(RECIPES, 3, first="chef")


@pytest.mark.parametrize("name", ["chef-world", "chef-world-small", "chef-world-large"])
def test_specs_load_deterministically(name):
    a, b = registry.load(name, seed=5), registry.load(name, seed=5)
    assert a.name == f"{name}-v1" and a.seed == 5 and a.spec.kind == "chef-world"
    np.testing.assert_array_equal(a.game.transition, b.game.transition)
    np.testing.assert_array_equal(a.game.reward, b.game.reward)
    assert a.theta_index(None) == 0
    assert a.game.num_theta == len(a.spec.config["game"]["recipes"])
    assert a.game.discount == 0.95


def test_spec_errors_name_the_key():
    with pytest.raises(SpecError, match=r"'episode.recipe' must index one of the 4 recipes \(0..3\), got 4"):
        registry.load("chef-world", overrides={"episode": {"recipe": 4}})
    with pytest.raises(SpecError, match="'episode.recipe'.*got -1"):
        registry.load("chef-world", overrides={"episode": {"recipe": -1}})
    with pytest.raises(SpecError, match=r"'game.horizon' must be in \[1, 100\], got 0"):
        registry.load("chef-world", overrides={"game": {"horizon": 0}})
    with pytest.raises(SpecError, match="'game.discount' must lie in"):
        registry.load("chef-world", overrides={"game": {"discount": 1.5}})
    with pytest.raises(SpecError, match="chef-world-v1: game.recipes: two recipes are identical"):
        registry.load("chef-world", overrides={"game": {"recipes": [[1, 0], [1, 0]]}})
    with pytest.raises(SpecError, match="unknown key 'game.ingredients'"):
        registry.load("chef-world", overrides={"game": {"ingredients": 3}})
