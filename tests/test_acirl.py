"""ACIRL tools against independent brute force: the office-supply game and random small games."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cirl_mujoco.core import CIRLGame, GameSpecError, acirl
from cirl_mujoco.domains.office.game import (
    EXPERT_TIE_PREFERENCE,
    HUMAN_ACTIONS,
    ROBOT_ACTIONS,
    START,
    after_human,
    office_supply_game,
)


def _office_reward(theta, action):
    p, q = action
    return theta * p + (1 - theta) * q


def brute_force_robot_reply(theta, prior, rule_choice):
    """Best map observed-H-action -> R-action by enumerating all 27 maps (office game)."""
    best, best_map = -np.inf, None
    for mapping in itertools.product(range(3), repeat=3):
        value = 0.0
        for k, th in enumerate(theta):
            a_h = rule_choice[k]
            r_h = _office_reward(th, HUMAN_ACTIONS[a_h])
            value += prior[k] * (r_h + _office_reward(th, ROBOT_ACTIONS[mapping[a_h]]))
        if value > best + 1e-12:
            best, best_map = value, mapping
    return best, best_map


@pytest.mark.parametrize("resolution", [5, 11, 21])
def test_office_best_responses_match_brute_force(resolution):
    game = office_supply_game(resolution)
    theta = game.theta_values
    expert = acirl.expert_rule(game, EXPERT_TIE_PREFERENCE)
    choice = expert[START].argmax(-1)
    # π_E by hand: (0,2) below 1/2, (1,1) at 1/2, (2,0) above.
    np.testing.assert_array_equal(choice, np.where(theta < 0.5, 0, np.where(theta > 0.5, 2, 1)))
    robot = acirl.robot_best_response(game, expert)
    best, mapping = brute_force_robot_reply(theta, game.prior, choice)
    assert acirl.pair_value(game, expert, robot) == pytest.approx(best, abs=1e-9)
    for a_h in set(choice.tolist()):
        assert robot.action(START, a_h, 1, after_human(a_h)) == mapping[a_h]
    # H's best response, by hand, per θ: try each action against R's reply.
    human = acirl.human_best_response(game, robot, EXPERT_TIE_PREFERENCE)
    for k, th in enumerate(theta):
        returns = [
            _office_reward(th, HUMAN_ACTIONS[a])
            + _office_reward(th, ROBOT_ACTIONS[robot.action(START, a, 1, after_human(a))])
            for a in range(3)
        ]
        assert returns[human[START, k].argmax()] == pytest.approx(max(returns), abs=1e-12)


def test_office_switching_points_are_exact():
    game = office_supply_game(1001)
    expert = acirl.expert_rule(game, EXPERT_TIE_PREFERENCE)
    robot = acirl.robot_best_response(game, expert)
    human = acirl.human_best_response(game, robot, EXPERT_TIE_PREFERENCE)
    intervals = acirl.rule_intervals(game, human, START, acirl.human_action_values(game, robot)[START])
    assert [iv.action for iv in intervals] == [0, 1, 2]
    # The crossings of 92(1-θ), 51 and 92θ, derived by hand from the reward: 41/92 and 51/92.
    assert intervals[0].theta_to == pytest.approx(41 / 92, abs=1e-12)
    assert intervals[1].theta_to == pytest.approx(51 / 92, abs=1e-12)
    assert intervals[0].theta_from == 0.0 and intervals[-1].theta_to == 1.0


def test_non_affine_values_give_grid_midpoints():
    game = office_supply_game(11)
    rule = np.zeros((game.num_states, game.num_theta, 3))
    rule[:, :, 0] = 1
    rule[START, 6:, 0], rule[START, 6:, 2] = 0, 1
    values = np.stack([np.cos(game.theta_values), np.zeros(11), np.sin(game.theta_values)], axis=1)
    intervals = acirl.rule_intervals(game, rule, START, values)
    assert intervals[0].theta_to == pytest.approx(0.55)


def test_rule_shape_is_checked():
    game = office_supply_game(5)
    with pytest.raises(GameSpecError, match="decision rule"):
        acirl.robot_best_response(game, np.ones((5, 4, 3)) / 3)


def test_game_where_robot_acts_in_round_zero_is_rejected():
    game = office_supply_game(5)
    R = game.reward.copy()
    R[START, :, 2, :] += 1.0
    bad = CIRLGame(game.transition, R, game.initial, 1.0, 2)
    with pytest.raises(GameSpecError, match="depends on a_R"):
        acirl.robot_best_response(bad, acirl.expert_rule(bad))


@st.composite
def apprenticeship_games(draw):
    """Random 2-round games: one start state, H acts, then R acts for one step."""
    n_h, n_r, k, n_mid = draw(st.integers(2, 3)), draw(st.integers(2, 3)), draw(st.integers(1, 4)), 2
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    n_s = 1 + n_mid + 1
    T = np.zeros((n_s, n_h, n_r, n_s))
    T[0, :, :, 1 : 1 + n_mid] = rng.dirichlet(np.ones(n_mid), size=n_h)[:, None, :]
    T[1:, :, :, -1] = 1.0
    R = np.zeros((n_s, n_h, n_r, k))
    R[0] = rng.normal(size=(n_h, 1, k))
    R[1 : 1 + n_mid] = rng.normal(size=(n_mid, 1, n_r, k))
    P0 = np.zeros((n_s, k))
    P0[0] = rng.dirichlet(np.ones(k))
    return CIRLGame(T, R, P0, discount=float(draw(st.sampled_from([0.5, 1.0]))), horizon=2)


@settings(max_examples=60, deadline=None)
@given(apprenticeship_games(), st.integers(0, 10**6))
def test_robot_best_response_beats_every_deterministic_reply(game, seed):
    rng = np.random.default_rng(seed)
    rule = rng.dirichlet(np.ones(game.num_human_actions), size=(game.num_states, game.num_theta))
    robot = acirl.robot_best_response(game, rule)
    value = acirl.pair_value(game, rule, robot)
    n_mid = game.num_states - 2
    best = -np.inf
    # Brute force: every map (a_H, s1) -> a_R, valued by explicit sums.
    for flat in itertools.product(range(game.num_robot_actions), repeat=game.num_human_actions * n_mid):
        reply = np.array(flat).reshape(game.num_human_actions, n_mid)
        total = 0.0
        for th in range(game.num_theta):
            for a_h in range(game.num_human_actions):
                p = game.initial[0, th] * rule[0, th, a_h]
                r1 = sum(
                    game.transition[0, a_h, 0, 1 + m] * game.reward[1 + m, 0, reply[a_h, m], th] for m in range(n_mid)
                )
                total += p * (game.reward[0, a_h, 0, th] + game.discount * r1)
        best = max(best, total)
    assert value == pytest.approx(best, abs=1e-9)


@settings(max_examples=40, deadline=None)
@given(apprenticeship_games())
def test_human_best_response_is_no_worse_than_expert_against_same_robot(game):
    expert = acirl.expert_rule(game)
    robot = acirl.robot_best_response(game, expert)
    human = acirl.human_best_response(game, robot)
    assert acirl.pair_value(game, human, robot) >= acirl.pair_value(game, expert, robot) - 1e-9


@settings(max_examples=60, deadline=None)
@given(apprenticeship_games(), st.integers(0, 10**6), st.integers(1, 6))
def test_beliefs_from_random_games_stay_normalised_and_finite(game, seed, rounds):
    """Repeated observations of random states under a random human rule: b stays a distribution."""
    rng = np.random.default_rng(seed)
    rule = rng.dirichlet(np.full(game.num_human_actions, 0.3), size=(game.num_states, game.num_theta))
    belief = acirl.Belief.from_probs(game.initial[0])
    theta = rng.choice(game.num_theta, p=belief.probs)
    for _ in range(rounds):
        a_h = rng.choice(game.num_human_actions, p=rule[0, theta])
        s1 = rng.choice(game.num_states, p=game.transition[0, a_h, 0])
        belief = belief.update_with_probs(acirl.state_likelihood(game, rule, 0, s1))
        assert np.all(np.isfinite(belief.log_probs[belief.log_probs > -np.inf]))
        assert belief.probs.sum() == pytest.approx(1.0, abs=1e-12)
        assert belief.log_probs[theta] > -np.inf  # the θ that generated the data is never ruled out
