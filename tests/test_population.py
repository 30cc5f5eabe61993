"""The human population's members and the robots beside irl: each behaves as its definition says.

The fumbling human is checked in physics over a whole office episode: the hand proxy really
carries out an action other than the one H chose, the trays hold what the hand made, and R sees
what physics showed, not H's choice.
"""

import numpy as np
import pytest

import cirl_mujoco
from cirl_mujoco.agents import population
from cirl_mujoco.agents.finite import full_information_q, softmax_over_range
from cirl_mujoco.agents.protocol import Observation
from cirl_mujoco.agents.registry import make_human, make_robot
from cirl_mujoco.domains.office.game import HUMAN_ACTIONS, START


@pytest.fixture(scope="module")
def office():
    return cirl_mujoco.load("office-supplies", seed=0)


def _draws(human, task, theta_index, episodes=300):
    actions = []
    for seed in range(episodes):
        human.reset(task.human_info(seed, theta_index))
        actions.append(human.act(Observation(0, START, None, None)))
    return np.bincount(actions, minlength=3) / episodes


def test_every_family_has_eight_members_that_differ_in_kind():
    for family in ("finite", "navigation"):
        members = population.members(family)
        assert len(members) == 8 and len({m.name for m in members}) == 8
        assert {m.beta for m in members if m.human == "softmax"} == {1.0, 10.0, 100.0}
    assert population.resolve("finite", "softmax-10", None, 0) == ("softmax", 10.0, "softmax-10")
    assert population.resolve("finite", "boltzmann", 2.0, 0) == ("boltzmann", 2.0, None)
    drawn = {population.draw("finite", seed).name for seed in range(200)}
    assert drawn == {m.name for m in population.members("finite")}


def test_softmax_humans_sharpen_with_beta_towards_the_expert(office):
    k = int(np.argmin(np.abs(office.game.theta_values - 0.8)))  # the expert plays (2,0)
    expert = HUMAN_ACTIONS.index((2, 0))
    frequencies = [_draws(make_human("softmax", family="finite", beta=b), office, k)[expert] for b in (1, 10, 100)]
    assert frequencies[0] < 0.6 < frequencies[1] <= frequencies[2] and frequencies[2] == 1.0
    q = full_information_q(office.game)[0][START].max(axis=1)[:, k]
    assert np.allclose(softmax_over_range(q, 1.0).sum(), 1.0) and np.argmax(q) == expert


def test_the_noisy_human_is_right_or_uniformly_wrong(office):
    k = int(np.argmin(np.abs(office.game.theta_values - 0.8)))
    frequencies = _draws(make_human("noisy", family="finite", epsilon=0.3), office, k, episodes=600)
    expert = HUMAN_ACTIONS.index((2, 0))
    assert frequencies[expert] == pytest.approx(0.7 + 0.1, abs=0.05)
    assert all(f == pytest.approx(0.1, abs=0.04) for i, f in enumerate(frequencies) if i != expert)


def test_the_myopic_human_takes_the_best_immediate_reward_and_ignores_the_future():
    task = cirl_mujoco.load("chef-world-shared", seed=0)
    game = task.game
    human = make_human("myopic", family="finite")
    human.reset(task.human_info(0, 0))
    start = int(np.argmax(game.initial[:, 0]))
    immediate = game.reward[start, :, :, 0].max(axis=1)
    assert immediate[human.act(Observation(0, start, None, None))] == immediate.max()


def test_the_fumbling_human_mistakes_are_physical_and_read_back(office):
    """Rate 1: the hand carries out another action every time. θ = 0.9, the expert chooses (2,0)."""
    task = cirl_mujoco.load("office-supplies", seed=0, overrides={"episode": {"fumble_rate": 1.0}})
    result = task.run_episode(theta=0.9, robot="irl", human="fumbling")
    chosen, seen = result["steps"][0]["human"], result["steps"][0]["observed_human"]
    assert chosen == "2,0" and seen in ("0,2", "1,1")  # R saw what the hand made, not H's choice
    human_status = next(s for s in result["statuses"] if s["actor"] == "human")
    assert human_status["status"] == "ok" and human_status["action"] == seen
    p, q = (int(x) for x in seen.split(","))
    robot_units = [(int(a), int(b)) for a, b in [result["steps"][1]["robot"].split(",")]][0]
    assert result["counts"] == {"paperclips": p + robot_units[0], "staples": q + robot_units[1]}


def test_the_prior_robot_never_moves_its_belief_and_bayes_and_irl_do(office):
    after = Observation(1, 1 + HUMAN_ACTIONS.index((2, 0)), HUMAN_ACTIONS.index((2, 0)), 0)
    means = {}
    for name in ("prior", "bayes", "irl"):
        robot = make_robot(name, family="finite")
        robot.reset(office.info(0))
        robot.act(Observation(0, START, None, None))
        robot.act(after)
        means[name] = float(robot.belief.probs @ office.game.theta_values)
    assert means["prior"] == pytest.approx(0.5) and means["irl"] > means["bayes"] > 0.55


def test_the_goal_reaching_bayes_robot_reads_the_sign_of_one_feature_and_beats_the_prior():
    """With one RBF feature an expert walks towards its centre when θ > 0 and away when θ < 0: the
    posterior mean must say which, and deploying on it must earn more than the prior robot."""
    agree, gains = [], []
    for seed in range(12):
        episode = cirl_mujoco.load("goal-reaching", seed=seed)
        result = episode.run_episode(robot="bayes", human="expert", physics=False, features=1)
        prior = episode.run_episode(robot="prior", human="expert", physics=False, features=1)
        agree.append(np.sign(result["theta_hat"][0]) == np.sign(result["theta"][0]))
        gains.append(result["return"] - prior["return"])
        assert prior["theta_hat"] == [0.0]
    assert np.mean(agree) >= 0.8 and np.mean(gains) > 0
