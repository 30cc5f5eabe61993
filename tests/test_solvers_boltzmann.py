"""The Boltzmann human: exact against every conditional plan, point-based below it, value = return."""

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from solver_brute_force import brute_force_value, policy_return, random_game, small_games

from cirl_mujoco.core import Belief, CIRLGame, solve
from cirl_mujoco.core.solvers.pruning import EnvelopePruner
from cirl_mujoco.domains.kitchen.game import chef_world
from cirl_mujoco.errors import UserError

TINY = small_games(max_states=2, max_human=2, max_robot=2, max_theta=2, max_horizon=2)
SETTINGS = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(TINY, st.sampled_from([0.5, 2.0, 10.0]))
def test_exact_boltzmann_is_the_best_conditional_plan(game, beta):
    assert solve(game, "generalized", "boltzmann", beta).value == pytest.approx(
        brute_force_value(game, beta), abs=1e-9
    )


@pytest.mark.parametrize("seed", range(4))
def test_exact_boltzmann_over_three_steps(seed):
    game = random_game(seed, n_s=1, n_h=2, n_r=2, k=3, horizon=3)
    assert solve(game, "generalized", "boltzmann", 3.0).value == pytest.approx(
        brute_force_value(game, 3.0), abs=1e-9
    )


def test_the_best_plan_can_continue_with_a_vector_that_is_best_nowhere():
    """Why nothing is pruned for a Boltzmann human: on some games the optimal plan's first step
    continues with a next-step vector that is not on the upper envelope there."""
    off_envelope = 0
    for seed in range(12):
        game = random_game(seed, n_s=1, n_h=3, n_r=2, k=2, horizon=3)
        result = solve(game, "generalized", "boltzmann", 5.0)
        prior = Belief.from_probs(game.initial[0])
        envelope = EnvelopePruner(1.0).prune(result.policy.alpha_set(1, 0).vectors)
        for a_h in range(game.num_human_actions):
            after = result.policy.update_belief(0, 0, prior, a_h)
            off_envelope += after.continuations[0] not in envelope
    assert off_envelope > 0


@SETTINGS
@given(small_games(max_states=2, max_human=2, max_robot=2, max_theta=3, max_horizon=3),
       st.sampled_from([1.0, 5.0]))
def test_policy_earns_the_value(game, beta):
    """The policy follows the plan it committed to, so its exact return is `.value`, exact or not."""
    for method, options in (("generalized", {}), ("point-based", {"points": 6})):
        try:
            result = solve(game, method, "boltzmann", beta, **options)
        except UserError as err:  # the exact backup's documented limit: some 3-step games need > max_plans
            assert method == "generalized" and "max_plans" in str(err), err
            continue
        assert policy_return(result, game) == pytest.approx(result.value, abs=1e-9), method


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(TINY)
def test_point_based_is_a_bound_below_exact_and_above_by_full_information(game):
    exact = solve(game, "generalized", "boltzmann", 2.0)
    points = solve(game, "point-based", "boltzmann", 2.0, points=5)
    assert exact.stats["exact"] is True and points.stats["exact"] is False
    assert points.value <= exact.value + 1e-9
    assert exact.value <= solve(game, "generalized").value + 1e-9  # a noisy human does no better
    assert points.stats["upper_bound"] >= exact.value - 1e-9
    assert points.stats["gap"] == pytest.approx(points.stats["upper_bound"] - points.value)


def test_boltzmann_value_does_not_depend_on_the_unit_of_reward():
    """Rewards × c with β / c is the same human: the same value up to c."""
    base = random_game(3, n_s=2, n_h=2, n_r=2, k=2, horizon=2)
    for method, options in (("generalized", {}), ("point-based", {"points": 5})):
        values = [
            solve(dataclasses.replace(base, reward=base.reward * c), method, "boltzmann", 4.0 / c, **options).value / c
            for c in (1e-12, 1.0, 1e12)
        ]
        assert values == pytest.approx([values[1]] * 3, rel=1e-9), method


@pytest.mark.parametrize(
    "game",
    [
        random_game(3, horizon=2),
        random_game(4, n_s=2, k=2, horizon=2),
        chef_world([[1, 1], [2, 0]], 4).game,
    ],
    ids=["random-3x3x2x3-h2", "random-2x3x2x2-h2", "chef-small"],
)
def test_boltzmann_approaches_rational_as_beta_grows(game):
    rational = solve(game, "generalized").value
    gaps = [
        rational - solve(game, "generalized", "boltzmann", beta).value for beta in (1.0, 10.0, 100.0, 1e4)
    ]
    assert all(g >= -1e-9 for g in gaps)  # a softmax-weighted mean never beats the max
    assert gaps[0] > gaps[-1]
    assert gaps[-1] < 1e-3


@pytest.mark.parametrize("beta", [0.0, 1e-9])
def test_uninformative_boltzmann_human_never_moves_the_belief(beta):
    game = chef_world([[1, 1], [2, 0]], 4).game
    result = solve(game, "generalized", "boltzmann", beta)
    for t, layer in enumerate(result.policy.sets):
        for s, alphas in layer.items():
            spread = alphas.human.max(axis=1) - alphas.human.min(axis=1)  # over θ, per vector and a_H
            assert spread.max() < 1e-8, (t, s)
    start = int(np.flatnonzero(game.initial.sum(axis=1))[0])
    prior = Belief.from_probs(game.initial[start])
    for a_h in range(game.num_human_actions):
        posterior = result.policy.update_belief(0, start, prior, a_h)
        np.testing.assert_allclose(posterior.probs, prior.probs, atol=1e-8)


def test_boltzmann_human_is_informative_for_positive_beta():
    game = chef_world([[1, 1], [2, 0]], 4).game
    result = solve(game, "generalized", "boltzmann", 5.0)
    start = int(np.flatnonzero(game.initial.sum(axis=1))[0])
    prior = Belief.from_probs(game.initial[start])
    moved = [
        np.abs(result.policy.update_belief(0, start, prior, a_h).probs - prior.probs).max()
        for a_h in range(game.num_human_actions)
    ]
    assert max(moved) > 0.05


def test_exact_boltzmann_refuses_what_it_cannot_enumerate():
    game = CIRLGame(np.ones((1, 3, 3, 1)), np.random.default_rng(0).random((1, 3, 3, 2)), np.full((1, 2), 0.5), 0.9, 4)
    with pytest.raises(UserError, match=r"exact backup at state s0 needs \d+ plans \(max_plans=1000\)"):
        solve(game, "generalized", "boltzmann", max_plans=1000)
    assert solve(game, "point-based", "boltzmann").stats["exact"] is False
