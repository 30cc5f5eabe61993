"""The coordination-POMDP solvers for a rational human, against each other and against brute force."""

import dataclasses
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from solver_brute_force import brute_force_value, policy_return, random_game, small_games

from cirl_mujoco.core import Belief, CIRLGame, ImpossibleObservationError, solve
from cirl_mujoco.core.solvers import pruning
from cirl_mujoco.core.solvers.bounds import full_information_bound
from cirl_mujoco.core.solvers.pruning import EnvelopePruner, EnvelopeTooLarge, PointPruner
from cirl_mujoco.domains.kitchen.game import chef_world
from cirl_mujoco.errors import UnknownNameError, UserError

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
EXACT = [("naive", "reachable"), ("naive", "all"), ("generalized", "reachable"), ("generalized", "all")]


@SETTINGS
@given(small_games())
def test_exact_solvers_agree(game):
    """Decision rules enumerated or Θ split inside the backup; best plan at every reachable belief or
    the whole envelope: four independent ways to the same optimum."""
    values = [solve(game, method, beliefs=beliefs).value for method, beliefs in EXACT]
    assert values == pytest.approx([values[0]] * len(values), abs=1e-9)


@SETTINGS
@given(small_games())
def test_policy_earns_the_value(game):
    """`.value` is the exact return of what `.policy` plays, for every solver."""
    for method, beliefs in EXACT:
        result = solve(game, method, beliefs=beliefs)
        assert policy_return(result, game) == pytest.approx(result.value, abs=1e-9), (method, beliefs)
    points = solve(game, "point-based", points=4)
    assert policy_return(points, game) == pytest.approx(points.value, abs=1e-9)


@settings(max_examples=25, deadline=None)
@given(small_games(max_states=2, max_human=2, max_robot=2, max_theta=2, max_horizon=2))
def test_brute_force_over_joint_policies_agrees(game):
    expected = brute_force_value(game)
    for method, beliefs in EXACT:
        assert solve(game, method, beliefs=beliefs).value == pytest.approx(expected, abs=1e-9)


def test_brute_force_and_solver_see_the_value_of_teaching():
    """A game where H must signal θ with a costless move for R to act right: value 1, not 0.5."""
    T = np.zeros((2, 2, 2, 2))
    T[0, :, :, 1] = 1.0
    T[1, :, :, 1] = 1.0
    R = np.zeros((2, 2, 2, 2))
    R[1, :, 0, 0] = R[1, :, 1, 1] = 1.0  # in round 1, R is paid for matching θ
    P0 = np.array([[0.5, 0.5], [0.0, 0.0]])
    game = CIRLGame(T, R, P0, 1.0, 2)
    assert brute_force_value(game) == pytest.approx(1.0)
    assert solve(game, "naive").value == pytest.approx(1.0)
    assert solve(game, "generalized").value == pytest.approx(1.0)
    assert solve(game, "generalized", horizon=1).value == pytest.approx(0.0)


@pytest.mark.parametrize("seed", range(3))
def test_stochastic_game_that_was_pathologically_slow(seed):
    """3 states, |A_H| = 2, |A_R| = 3, |Θ| = 4, horizon 4, every transition stochastic: building the
    whole upper envelope takes minutes, yet the reachable beliefs are 15 per start state. Correctness
    only (the time is scripts/bench_solvers.py's): naive agrees, and so does point-based at exactly
    the reachable beliefs."""
    game = random_game(seed, n_s=3, n_h=2, n_r=3, k=4, horizon=4)
    exact = solve(game, "generalized")
    assert exact.stats["beliefs"] == "reachable"
    assert exact.value == pytest.approx(solve(game, "naive").value, abs=1e-12)
    supports = np.vstack([_restrictions(game.initial[s]) for s in range(game.num_states)])
    assert solve(game, "point-based", points=supports).value == pytest.approx(exact.value, abs=1e-12)
    assert solve(game, "point-based", points=8).value < exact.value - 1e-6  # the few points miss some


def test_the_envelope_refuses_the_pathological_game_quickly_with_what_solves_it():
    """The envelope path did not finish this game in 395 s; it now stops at the first step it cannot
    prune in about a minute, seconds into the solve, and says what solves the game instead."""
    game = random_game(0, n_s=3, n_h=2, n_r=3, k=4, horizon=4)
    start = time.perf_counter()
    with pytest.raises(UserError, match=r"^the LP envelope \(beliefs='all'\) cannot finish in about a minute: "
                                        r"one step leaves 2,246 candidate vectors .*; beliefs='reachable' solves "
                                        r"it exactly over its 45 reachable beliefs$"):
        solve(game, "generalized", beliefs="all")
    assert time.perf_counter() - start < 30  # 5.5 s at load 3 on 2 cores, 11.6 s at load 7


def test_the_envelope_still_solves_the_pathological_game_at_a_shorter_horizon():
    game = random_game(0, n_s=3, n_h=2, n_r=3, k=4, horizon=2)
    envelope = solve(game, "generalized", beliefs="all")
    assert envelope.stats["beliefs"] == "all" and envelope.stats["lp_calls"] > 0
    assert envelope.value == pytest.approx(solve(game, "generalized").value, abs=1e-12)


def test_the_envelope_refuses_a_step_too_big_to_prune_before_pruning_it():
    too_many = np.random.default_rng(0).random((pruning.MAX_DISTINCT + 1, 3))
    start = time.perf_counter()
    with pytest.raises(EnvelopeTooLarge, match=r"35,001 distinct candidate vectors to prune \(at most 35,000\)"):
        EnvelopePruner(1.0).prune(too_many)
    assert time.perf_counter() - start < 5  # the pairwise test alone would take about a minute
    with pytest.raises(EnvelopeTooLarge, match=r"would build 10,000,000 candidate vectors of 3 numbers"):
        EnvelopePruner(1.0).admit(10_000_000, 3)


def _restrictions(weights):
    masks = (np.arange(1, 2 ** weights.size)[:, None] >> np.arange(weights.size)) & 1
    rows = masks * weights
    return rows / rows.sum(axis=1, keepdims=True)


@pytest.mark.parametrize("method, beliefs", EXACT + [("point-based", None)])
def test_values_do_not_depend_on_the_unit_of_reward(method, beliefs):
    """The same game at reward scales 1e-12, 1 and 1e12 has the same value up to the scale: pruning
    compares relative to the game's own scale, or not at all."""
    base = random_game(5, k=3, horizon=3)
    options = {"points": 6} if beliefs is None else {"beliefs": beliefs}
    values = []
    for scale in (1e-12, 1.0, 1e12):
        scaled = dataclasses.replace(base, reward=base.reward * scale)
        values.append(solve(scaled, method, **options).value / scale)
    assert values == pytest.approx([values[1]] * 3, rel=1e-9)


def test_point_based_stays_below_exact_on_a_tiny_reward_scale():
    game = random_game(6, k=3, horizon=3)
    tiny = dataclasses.replace(game, reward=game.reward * 1e-10)
    exact = solve(tiny, "generalized", beliefs="all").value
    assert solve(tiny, "point-based", points=200).value <= exact * (1 + 1e-9)
    assert exact == pytest.approx(solve(game, "generalized").value * 1e-10, rel=1e-9)


@SETTINGS
@given(small_games())
def test_point_based_never_above_exact(game):
    exact = solve(game, "generalized").value
    points = solve(game, "point-based", points=8)
    assert points.value <= exact + 1e-9
    assert points.stats["upper_bound"] >= exact - 1e-9
    assert points.stats["gap"] == pytest.approx(points.stats["upper_bound"] - points.value)
    assert points.stats["exact"] is False


@pytest.mark.parametrize("seed", range(6))
def test_point_based_reaches_exact_with_enough_points(seed):
    rng = np.random.default_rng(seed)
    n_s, n_h, n_r, k = 3, 3, 2, 3
    T = rng.random((n_s, n_h, n_r, n_s))
    T /= T.sum(axis=-1, keepdims=True)
    R = rng.normal(size=(n_s, n_h, n_r, k))
    P0 = rng.random((n_s, k))
    game = CIRLGame(T, R, P0 / P0.sum(), 0.9, 3)
    exact = solve(game, "generalized").value
    few = solve(game, "point-based", points=4, seed=seed).value
    many = solve(game, "point-based", points=400, seed=seed).value
    assert few <= many + 1e-9
    assert many == pytest.approx(exact, abs=1e-9)


def test_point_based_exact_on_chef_world_with_default_points():
    game = chef_world([[1, 1, 0], [0, 1, 1], [2, 0, 0]], 5, first="robot").game
    result = solve(game, "point-based")
    assert result.value == pytest.approx(solve(game, "generalized").value, abs=1e-12)
    assert result.stats["belief_points"] == 64


def test_rational_policy_plays_one_hot_and_likelihood_matches():
    game = random_game(7)
    result = solve(game, "generalized")
    s = int(np.flatnonzero(game.initial.sum(axis=1))[0])
    belief = Belief.from_probs(game.initial[s])
    for k in range(game.num_theta):
        dist = result.policy.human_distribution(0, s, belief, k)
        assert sorted(dist.tolist()) == [0.0] * (game.num_human_actions - 1) + [1.0]
        a_h = int(np.argmax(dist))
        assert result.policy.human_likelihood(0, s, belief, a_h)[k] == 1.0
    assert result.policy.value(0, s, belief) == pytest.approx(
        np.max(result.policy.alpha_set(0, s).vectors @ belief.probs)
    )


def test_the_plan_continues_where_the_step_can_lead():
    """After a step the posterior carries the plan's next vector for each state the step can lead to;
    any other state, or a belief from another step, is refused."""
    world = chef_world([[1, 1], [2, 0]], 3)
    game = world.game
    result = solve(game, "generalized")
    start = world.state((0, 0), "human")
    prior = Belief.from_probs(game.initial[start])
    a_r = result.policy.robot_action(0, start, prior)
    a_h = int(np.argmax(result.policy.human_distribution(0, start, prior, 0)))
    posterior = result.policy.update_belief(0, start, prior, a_h)
    assert set(posterior.continuations) == set(np.flatnonzero(game.transition[start, a_h, a_r]).tolist())
    assert world.ruined not in posterior.continuations  # H on turn, R waits: nobody ruins the dish
    np.testing.assert_allclose(posterior.probs, prior.probs * result.policy.human_likelihood(0, start, prior, a_h)
                               / (prior.probs @ result.policy.human_likelihood(0, start, prior, a_h)))
    with pytest.raises(ImpossibleObservationError, match="probability zero after the last step"):
        result.policy.robot_action(1, world.ruined, posterior)
    with pytest.raises(UserError, match="from the plan's step 1 was used at step 2"):
        result.policy.robot_action(2, world.ruined, posterior)


def test_upper_bound_is_tight_when_theta_does_not_matter():
    rng = np.random.default_rng(1)
    T = rng.random((2, 2, 2, 2))
    T /= T.sum(axis=-1, keepdims=True)
    R = np.repeat(rng.random((2, 2, 2, 1)), 3, axis=3)  # the same reward for every θ
    game = CIRLGame(T, R, np.full((2, 3), 1 / 6), 0.9, 3)
    assert full_information_bound(game) == pytest.approx(solve(game, "generalized").value, abs=1e-12)


def test_envelope_pruner_keeps_exactly_the_envelope():
    vectors = np.array(
        [
            [1.0, 0.0],
            [0.0, 1.0],
            [0.4, 0.4],  # below the chord of the two corners
            [0.6, 0.6],  # above it
            [1.0, 0.0],  # duplicate
            [0.5, -1.0],  # pointwise dominated
            [0.5, 0.5],  # touches the envelope only where two others tie: not strictly best anywhere
        ]
    )
    for scale in (1e-12, 1.0, 1e12):
        pruner = EnvelopePruner(scale)
        assert pruner.prune(vectors * scale).tolist() == [0, 1, 3]
        assert pruner.prune(vectors[[2, 6]] * scale).tolist() == [1]


@pytest.mark.parametrize("k", [2, 3, 4])
def test_envelope_pruner_keeps_every_point_of_a_curved_envelope(k):
    """Unit vectors in the positive orthant are each the unique best at their own direction, most in
    regions too small for any seed belief: all must survive, and shrunken copies must all go."""
    rng = np.random.default_rng(k)
    sphere = rng.random((150, k)) + 0.05
    sphere /= np.linalg.norm(sphere, axis=1, keepdims=True)
    vectors = np.vstack([sphere, 0.99 * sphere[:50]])
    pruner = EnvelopePruner(1.0)
    assert pruner.prune(vectors).tolist() == list(range(150))
    assert pruner.lp_calls > 0


def test_point_pruner_keeps_the_best_at_each_point():
    vectors = np.array([[1.0, 0.0], [0.0, 1.0], [0.6, 0.6], [0.6, 0.6], [0.2, 0.9]])
    assert PointPruner(np.array([[1.0, 0.0], [0.5, 0.5]])).prune(vectors).tolist() == [0, 2]
    assert PointPruner(np.array([[0.0, 1.0], [0.3, 0.3]])).prune(vectors).tolist() == [1, 2]


def test_stats_report_what_was_kept():
    game = random_game(2)
    result = solve(game, "naive")
    stats = result.stats
    assert stats["coordinator_actions"] == 2 * 3**3
    assert stats["alpha_vectors"] == sum(len(a) for layer in result.policy.sets for a in layer.values())
    assert stats["state_steps"] == 9
    assert stats["seconds"] > 0
    assert stats["exact"] is True and stats["beliefs"] == "reachable"
    assert stats["belief_points"] == 3 * 7  # three start states, 7 non-empty subsets of Θ each
    assert {"max_alpha_per_state", "method", "human", "beta"} <= set(stats)
    assert solve(game, "generalized").stats["belief_points"] == stats["belief_points"]
    assert solve(game, "generalized", beliefs="all").stats["lp_calls"] > 0


def test_bad_input_is_a_clear_error():
    game = random_game(0)
    with pytest.raises(UserError, match=r"2·3\^3 = 54 coordinator actions, over max_actions=50"):
        solve(game, "naive", max_actions=50)
    with pytest.raises(UserError, match="beta must be a finite number ≥ 0"):
        solve(game, "generalized", "boltzmann", -0.5)
    with pytest.raises(UserError, match="beta must be a finite number ≥ 0"):
        solve(game, "generalized", "boltzmann", float("nan"))
    with pytest.raises(UserError, match="beta applies to human='boltzmann' only"):
        solve(game, "generalized", "rational", 2.0)
    with pytest.raises(UserError, match="horizon must be an integer ≥ 1, got 0"):
        solve(game, "generalized", horizon=0)
    with pytest.raises(UnknownNameError, match="unknown solver 'exact'"):
        solve(game, "exact")
    with pytest.raises(UnknownNameError, match="unknown human model 'noisy'"):
        solve(game, "generalized", "noisy")
    with pytest.raises(UserError, match="unknown option.*'generalized' with a rational human: points"):
        solve(game, "generalized", points=3)
    with pytest.raises(UserError, match="unknown option.*'generalized' with a boltzmann human: beliefs"):
        solve(game, "generalized", "boltzmann", beliefs="all")
    with pytest.raises(UserError, match="supports human='rational' only"):
        solve(game, "naive", "boltzmann")
    with pytest.raises(UserError, match="beliefs must be one of auto, reachable, all, got 'some'"):
        solve(game, "generalized", beliefs="some")
    with pytest.raises(UserError, match="max_plans must be an integer ≥ 1, got 0"):
        solve(game, "generalized", "boltzmann", max_plans=0)
    with pytest.raises(UserError, match="at least 1 belief point"):
        solve(game, "point-based", points=0)
    with pytest.raises(UserError, match="needs .* plans"):
        solve(chef_world([[1, 1, 1], [2, 1, 0]], 6).game, "generalized", "boltzmann", max_plans=10)


def test_policy_rejects_what_the_game_does_not_have():
    game = random_game(0)
    policy = solve(game, "generalized").policy
    belief = Belief.uniform(game.num_theta)
    with pytest.raises(UserError, match="outside the horizon"):
        policy.robot_action(game.horizon, 0, belief)
    with pytest.raises(UserError, match="θ index 5"):
        policy.human_distribution(0, 0, belief, 5)
    with pytest.raises(UserError, match="belief has shape"):
        policy.robot_action(0, 0, np.ones(2) / 2)
    with pytest.raises(UserError, match="human action 7 is outside"):
        policy.update_belief(0, 0, belief, 7)
    chef = chef_world([[1, 1], [2, 0]], 2)
    chef_policy = solve(chef.game, "generalized").policy
    with pytest.raises(UserError, match="not reachable at step 0"):
        chef_policy.robot_action(0, chef.ruined, Belief.uniform(2))
