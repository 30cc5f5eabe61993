"""ChefWorld with both agents moving at every step (Malik et al.'s setting), and the specs where not
knowing the recipe costs the robot: rules, solver agreement, values against the full-information bound."""

import pytest
from solver_brute_force import brute_force_value, policy_return

from cirl_mujoco.core import Belief, solve
from cirl_mujoco.core.solvers.bounds import full_information_bound
from cirl_mujoco.domains import registry
from cirl_mujoco.domains.kitchen.game import WAIT, chef_world
from cirl_mujoco.errors import SpecError

MALIK = [[1, 2, 1, 0], [1, 0, 2, 1], [1, 1, 1, 0], [1, 0, 2, 0]]


def test_both_move_and_the_pot_gains_both_units():
    world = chef_world(MALIK, 3, first="both")
    T, R = world.game.transition, world.game.reward
    add = [1 + i for i in range(4)]
    empty = world.state((0, 0, 0, 0), "both")
    assert world.game.initial[empty].tolist() == [0.25] * 4
    assert T[empty, add[1], add[0], world.state((1, 1, 0, 0), "both")] == 1.0
    assert T[empty, add[2], add[2], world.state((0, 0, 2, 0), "both")] == 1.0
    assert T[empty, WAIT, WAIT, empty] == 1.0  # waiting together changes nothing and earns nothing
    assert T[empty, add[3], add[3], world.ruined] == 1.0  # no recipe has two of ingredient 3
    s = world.state((1, 1, 1, 0), "both")
    assert R[s, WAIT, WAIT].sum() == 0.0  # the pot already holds recipe 2: no second reward
    assert R[world.state((1, 1, 0, 0), "both"), add[2], WAIT].tolist() == [0.0, 0.0, 1.0, 0.0]
    assert R[world.state((1, 1, 0, 0), "both"), add[2], add[1]].tolist() == [1.0, 0.0, 0.0, 0.0]
    assert world.turn(s) == "both" and world.pot(s) == (1, 1, 1, 0) and world.pot(world.ruined) is None
    # the pots below some recipe, plus the sink: Malik et al.'s 0..6 count cap never binds
    assert world.game.num_states == len(world.pots) + 1 == 21
    with pytest.raises(SpecError, match="turn: must be one of both, got 'human'"):
        world.state((0, 0, 0, 0), "human")


def test_bad_first_mover_is_a_clear_error():
    with pytest.raises(SpecError, match="first: must be one of human, robot, both, got 'chef'"):
        chef_world(MALIK, 3, first="chef")
    with pytest.raises(SpecError, match="'game.first' must be one of human, robot, both"):
        registry.load("chef-world-malik", overrides={"game": {"first": "either"}})


@pytest.mark.parametrize("recipes", [[[1, 0], [0, 1]], [[1, 1], [2, 0]]])
def test_simultaneous_solvers_agree_with_brute_force(recipes):
    game = chef_world(recipes, 2, first="both").game
    expected = brute_force_value(game)
    for method in ("naive", "generalized"):
        result = solve(game, method)
        assert result.value == pytest.approx(expected, abs=1e-12)
        assert policy_return(result, game) == pytest.approx(result.value, abs=1e-12)


def test_in_malik_setting_the_first_move_reveals_enough():
    """Five actions for four recipes: H's first unit tells R all it needs, and the optimum is the
    full-information bound (one step to cook with two adders). A Boltzmann human does cost."""
    task = registry.load("chef-world-malik")
    game = task.game
    result = solve(game, "generalized")
    assert result.value == pytest.approx(full_information_bound(game), abs=1e-12) == pytest.approx(0.95)
    start = task.world.state((0, 0, 0, 0), "both")
    prior = Belief.from_probs(game.initial[start])
    assert task.world.recipes[:, 0].tolist() == [1, 1, 1, 1]
    assert result.policy.robot_action(0, start, prior) == 1  # R adds the ingredient every recipe has
    noisy = solve(game, "point-based", "boltzmann", 5.0, horizon=3)
    assert noisy.stats["gap"] > 0.01 and noisy.value < result.value
    assert policy_return(noisy, noisy.policy.game) == pytest.approx(noisy.value, abs=1e-9)


def test_shared_ingredients_make_uncertainty_cost():
    """All six two-ingredient recipes over four ingredients, H first: H's first unit leaves three
    candidates, so for some recipes R must wait for a second signal; the optimum is below the bound,
    and point-based at the default points finds it."""
    game = registry.load("chef-world-shared").game
    exact = solve(game, "generalized")
    assert exact.value < full_information_bound(game) - 0.01
    assert policy_return(exact, game) == pytest.approx(exact.value, abs=1e-12)
    assert solve(game, "point-based").value == pytest.approx(exact.value, abs=1e-12)  # its own subset DP

