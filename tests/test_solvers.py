"""The coordination-POMDP solvers against each other and against independent brute force."""

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cirl_mujoco.core import Belief, CIRLGame, solve
from cirl_mujoco.core.solvers.alpha import Pruner
from cirl_mujoco.core.solvers.bounds import full_information_bound
from cirl_mujoco.domains.chef_world_game import chef_world
from cirl_mujoco.errors import UnknownNameError, UserError

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def small_games(draw, max_states=3, max_human=3, max_robot=2, max_theta=3, max_horizon=3):
    """Random finite CIRL games: sparse T, signed R, P0 with zeros, any γ in [0, 1]."""
    n_s = draw(st.integers(1, max_states))
    n_h = draw(st.integers(1, max_human))
    n_r = draw(st.integers(1, max_robot))
    k = draw(st.integers(1, max_theta))
    horizon = draw(st.integers(1, max_horizon))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    T = rng.random((n_s, n_h, n_r, n_s)) * (rng.random((n_s, n_h, n_r, n_s)) < 0.6)
    T[..., 0] += T.sum(axis=-1) == 0
    T /= T.sum(axis=-1, keepdims=True)
    R = rng.normal(size=(n_s, n_h, n_r, k)).round(draw(st.sampled_from([1, 3, 12])))
    P0 = rng.random((n_s, k)) * (rng.random((n_s, k)) < 0.7)
    P0[0, 0] += P0.sum() == 0
    P0 /= P0.sum()
    gamma = draw(st.sampled_from([0.0, 0.5, 0.9, 1.0]))
    return CIRLGame(T, R, P0, gamma, horizon)


def policy_return(result, game):
    """Exact expected return of the stateless policy: H and R act on (t, s, b), R updates b."""

    def go(t, s, belief, k):
        if t == game.horizon:
            return 0.0
        a_r = result.policy.robot_action(t, s, belief)
        total = 0.0
        for a_h, p in enumerate(result.policy.human_distribution(t, s, belief, k)):
            if p == 0:
                continue
            posterior = result.policy.update_belief(t, s, belief, a_h)
            future = sum(
                game.transition[s, a_h, a_r, s2] * go(t + 1, s2, posterior, k)
                for s2 in np.flatnonzero(game.transition[s, a_h, a_r])
            )
            total += p * (game.reward[s, a_h, a_r, k] + game.discount * future)
        return total

    value = 0.0
    for s in np.flatnonzero(game.initial.sum(axis=1) > 0):
        belief = Belief.from_probs(game.initial[s])
        value += sum(game.initial[s, k] * go(0, s, belief, k) for k in np.flatnonzero(game.initial[s]))
    return value


def brute_force_value(game):
    """max over every deterministic robot policy (a map from public histories to A_R) of the return
    when the human, knowing θ, best-responds to it; with identical payoffs this is the optimum over
    joint deterministic policies. No α-vectors and no beliefs involved."""
    nodes = []  # (history, t, s) reachable with positive probability

    def expand(history, t, s):
        if t == game.horizon:
            return
        nodes.append((history, t, s))
        for a_h, a_r in itertools.product(range(game.num_human_actions), range(game.num_robot_actions)):
            for s2 in np.flatnonzero(game.transition[s, a_h, a_r]):
                expand(history + ((a_h, a_r, int(s2)),), t + 1, int(s2))

    starts = np.flatnonzero(game.initial.sum(axis=1) > 0)
    for s in starts:
        expand((int(s),), 0, int(s))
    best = -np.inf
    for choice in itertools.product(range(game.num_robot_actions), repeat=len(nodes)):
        robot = {node[0]: a for node, a in zip(nodes, choice, strict=True)}

        def human_value(history, t, s, k, robot=robot):
            if t == game.horizon:
                return 0.0
            a_r = robot[history]
            return max(
                game.reward[s, a_h, a_r, k]
                + game.discount
                * sum(
                    game.transition[s, a_h, a_r, s2]
                    * human_value(history + ((a_h, a_r, int(s2)),), t + 1, s2, k)
                    for s2 in np.flatnonzero(game.transition[s, a_h, a_r])
                )
                for a_h in range(game.num_human_actions)
            )

        value = sum(
            game.initial[s, k] * human_value((int(s),), 0, int(s), k)
            for s in starts
            for k in range(game.num_theta)
        )
        best = max(best, value)
    return best


@SETTINGS
@given(small_games())
def test_naive_and_generalized_agree(game):
    naive = solve(game, "naive")
    general = solve(game, "generalized")
    assert general.value == pytest.approx(naive.value, abs=1e-9)


@SETTINGS
@given(small_games())
def test_policy_achieves_the_value(game):
    result = solve(game, "generalized")
    assert policy_return(result, game) == pytest.approx(result.value, abs=1e-9)


@settings(max_examples=25, deadline=None)
@given(small_games(max_states=2, max_human=2, max_robot=2, max_theta=2, max_horizon=2))
def test_brute_force_over_joint_policies_agrees(game):
    assert solve(game, "generalized").value == pytest.approx(brute_force_value(game), abs=1e-9)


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


@SETTINGS
@given(small_games())
def test_point_based_never_above_exact(game):
    exact = solve(game, "generalized").value
    points = solve(game, "point-based", points=8)
    assert points.value <= exact + 1e-9
    assert points.stats["upper_bound"] >= exact - 1e-9
    assert points.stats["gap"] == pytest.approx(points.stats["upper_bound"] - points.value)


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


def _random_game(seed, n_s=3, n_h=3, n_r=2, k=3, horizon=3):
    rng = np.random.default_rng(seed)
    T = rng.random((n_s, n_h, n_r, n_s))
    T /= T.sum(axis=-1, keepdims=True)
    R = rng.random((n_s, n_h, n_r, k))
    P0 = rng.random((n_s, k))
    return CIRLGame(T, R, P0 / P0.sum(), 0.9, horizon)


@pytest.mark.parametrize(
    "game",
    [
        _random_game(3, horizon=2),
        _random_game(4, n_s=2, k=2, horizon=2),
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


@pytest.mark.parametrize("beta", [1.0, 5.0, 50.0])
def test_boltzmann_policy_earns_at_least_the_value(beta):
    game = _random_game(3, horizon=2)
    result = solve(game, "generalized", "boltzmann", beta)
    assert policy_return(result, game) >= result.value - 1e-12
    chef = chef_world([[1, 1], [2, 0]], 4).game
    chef_result = solve(chef, "generalized", "boltzmann", beta)
    assert policy_return(chef_result, chef) == pytest.approx(chef_result.value, abs=1e-12)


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


def test_rational_policy_plays_one_hot_and_likelihood_matches():
    game = _random_game(7)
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


def test_upper_bound_is_tight_when_theta_does_not_matter():
    rng = np.random.default_rng(1)
    T = rng.random((2, 2, 2, 2))
    T /= T.sum(axis=-1, keepdims=True)
    R = np.repeat(rng.random((2, 2, 2, 1)), 3, axis=3)  # the same reward for every θ
    game = CIRLGame(T, R, np.full((2, 3), 1 / 6), 0.9, 3)
    assert full_information_bound(game) == pytest.approx(solve(game, "generalized").value, abs=1e-12)


def test_pruner_keeps_exactly_the_envelope():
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
    pruner = Pruner()
    assert pruner.prune(vectors).tolist() == [0, 1, 3]
    assert pruner.prune(vectors[[2, 6]]).tolist() == [1]


@pytest.mark.parametrize("k", [2, 3, 4])
def test_pruner_keeps_every_point_of_a_curved_envelope(k):
    """Unit vectors in the positive orthant are each the unique best at their own direction, most in
    regions too small for any seed belief: all must survive, and shrunken copies must all go."""
    rng = np.random.default_rng(k)
    sphere = rng.random((150, k)) + 0.05
    sphere /= np.linalg.norm(sphere, axis=1, keepdims=True)
    vectors = np.vstack([sphere, 0.99 * sphere[:50]])
    pruner = Pruner()
    assert pruner.prune(vectors).tolist() == list(range(150))
    assert pruner.lp_calls > 0


def test_stats_report_what_was_kept():
    game = _random_game(2)
    result = solve(game, "naive")
    stats = result.stats
    assert stats["coordinator_actions"] == 2 * 3**3
    assert stats["alpha_vectors"] == sum(len(a) for layer in result.policy.sets for a in layer.values())
    assert stats["state_steps"] == 9
    assert stats["seconds"] > 0
    assert {"lp_calls", "max_alpha_per_state", "method", "human", "beta"} <= set(stats)


def test_bad_input_is_a_clear_error():
    game = _random_game(0)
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
    with pytest.raises(UserError, match="unknown option.*'generalized': points"):
        solve(game, "generalized", points=3)
    with pytest.raises(UserError, match="supports human='rational' only"):
        solve(game, "naive", "boltzmann")
    with pytest.raises(UserError, match="pruning tolerance must be ≥ 0"):
        solve(game, "generalized", tol=-1.0)
    with pytest.raises(UserError, match="at least 1 belief point"):
        solve(game, "point-based", points=0)
    with pytest.raises(UserError, match="needs .* plans"):
        solve(chef_world([[1, 1, 1], [2, 1, 0]], 6).game, "generalized", "boltzmann", max_plans=10)


def test_policy_rejects_what_the_game_does_not_have():
    game = _random_game(0)
    policy = solve(game, "generalized").policy
    belief = Belief.uniform(game.num_theta)
    with pytest.raises(UserError, match="outside the horizon"):
        policy.robot_action(game.horizon, 0, belief)
    with pytest.raises(UserError, match="θ index 5"):
        policy.human_distribution(0, 0, belief, 5)
    with pytest.raises(UserError, match="belief has shape"):
        policy.robot_action(0, 0, np.ones(2) / 2)
    chef = chef_world([[1, 1], [2, 0]], 2)
    chef_policy = solve(chef.game, "generalized").policy
    with pytest.raises(UserError, match="not reachable at step 0"):
        chef_policy.robot_action(0, chef.ruined, Belief.uniform(2))
