"""Robots and human models behind the one protocol: registry, plug-ins, and that each built-in does
what its name says, checked on the abstract games against independent computations."""

import numpy as np
import pytest

import cirl_mujoco
from cirl_mujoco.agents.protocol import HumanInfo, Observation, TaskInfo, noisy_likelihood
from cirl_mujoco.agents.registry import ROBOTS, listing, make_human, make_robot
from cirl_mujoco.core import acirl
from cirl_mujoco.core.belief import Belief
from cirl_mujoco.core.solvers import solve
from cirl_mujoco.core.solvers.bounds import full_information_values
from cirl_mujoco.domains.office.game import EXPERT_TIE_PREFERENCE, START, after_human, office_supply_game
from cirl_mujoco.errors import UnknownNameError, UserError


@pytest.fixture(scope="module")
def office():
    return office_supply_game(101)


def _info(game, epsilon=0.0, seed=0, theta=None):
    base = TaskInfo("test", game, epsilon, seed, tuple(EXPERT_TIE_PREFERENCE))
    return base if theta is None else HumanInfo(**vars(base), theta_index=theta)


def _deployment_action(robot, game, a_h, epsilon=0.0):
    robot.reset(_info(game, epsilon))
    robot.act(Observation(0, START, None, None))
    return robot.act(Observation(1, after_human(a_h), a_h, 0))


@pytest.mark.parametrize("name, rule_index", [("irl", 0), ("aware", 2)])
def test_irl_and_aware_robots_are_acirls_best_responses(office, name, rule_index):
    """With ε = 0, irl answers each human action as br(π_E) does and aware as the best response to
    br(br(π_E)) does (acirl's independent construction)."""
    rule = acirl.best_response_chain(office, EXPERT_TIE_PREFERENCE)[rule_index]
    reference = acirl.robot_best_response(office, rule)
    for a_h in range(3):
        expected = reference.action(START, a_h, 1, after_human(a_h))
        assert _deployment_action(make_robot(name, family="finite"), office, a_h) == expected


def test_execution_noise_keeps_an_impossible_observation_from_crashing(office):
    """(1,1) is something π_E never plays at θ = 0.2 ... but an irl robot seeing it in a world where
    physics garbles actions keeps a belief that still covers every θ."""
    robot = make_robot("irl", family="finite")
    robot.reset(_info(office, epsilon=0.05))
    robot.act(Observation(0, START, None, None))
    robot.act(Observation(1, after_human(1), 1, 0))
    probs = robot.belief.probs
    assert np.all(probs > 0) and probs.sum() == pytest.approx(1.0)
    assert noisy_likelihood(np.array([0.0, 1.0]), 0.1, 3) == pytest.approx([0.1 / 3, 0.9 + 0.1 / 3])


def test_oracle_earns_the_full_information_value_on_every_theta(office):
    task = cirl_mujoco.load("chef-world-small", seed=0)
    for game, run in ((task.game, lambda k: task.run_episode(recipe=k, robot="oracle", human="expert",
                                                             physics=False)),):
        bound = full_information_values(game)
        start = int(np.flatnonzero(game.initial.sum(axis=1))[0])
        for k in range(game.num_theta):
            assert run(k)["return"] == pytest.approx(bound[start, k])


def test_cirl_exact_with_a_rational_human_earns_the_solver_value():
    task = cirl_mujoco.load("chef-world", seed=0)
    value = solve(task.game, method="generalized").value
    returns = [task.run_episode(recipe=k, robot="cirl-exact", human="rational", physics=False)["return"]
               for k in range(task.game.num_theta)]
    assert np.mean(returns) == pytest.approx(value)  # uniform prior over the recipes


def test_random_robot_is_seeded_and_covers_its_actions(office):
    def actions(seed):
        robot = make_robot("random", family="finite")
        robot.reset(_info(office, seed=seed))
        return [robot.act(Observation(t, START, None, None)) for t in range(60)]

    assert actions(1) == actions(1) and actions(1) != actions(2)
    assert set(actions(1)) == {0, 1, 2}


def test_the_oracle_alone_is_told_theta(tmp_path):
    from plugin_agents import recorded

    task = cirl_mujoco.load("office-supplies", seed=0)
    args = {"tag": "x", "record": str(tmp_path / "r")}
    robot = make_robot("plugin_agents:FirstActionRobot", family="finite", args=args)
    human = make_human("expert", family="finite")
    result = task.run_episode(theta=0.8, agents=(robot, human), physics=False)
    calls = recorded(tmp_path / "r")
    assert result["steps"][1]["robot"] == "0,90" and {tag for _, tag, _ in calls} == {"x"}
    (info,) = [value for method, _, value in calls if method == "reset"]
    assert not hasattr(info, "theta_index") and np.array_equal(info.game.reward, task.game.reward)
    assert info.seed != task.seed  # R's own stream, not the episode's root seed
    observations = [value for method, _, value in calls if method == "act"]
    assert [o.t for o in observations] == [0, 1]
    assert observations[1].human_action == 2  # π_E at θ = 0.8 plays (2,0), seen by R


def test_names_resolve_and_bad_names_are_one_line():
    assert {"random", "oracle", "irl", "aware", "cirl-exact", "point-based"} <= set(ROBOTS)
    rows = listing()
    assert {r["name"] for r in rows["humans"]} >= {"expert", "best-response", "rational", "boltzmann"}
    with pytest.raises(UnknownNameError, match="unknown robot 'nope'"):
        make_robot("nope", family="finite")
    with pytest.raises(UserError, match="robot 'no_such_module_here:Robot': cannot import"):
        make_robot("no_such_module_here:Robot", family="finite")
    with pytest.raises(UserError, match="has no attribute Nope"):
        make_robot("plugin_agents:Nope", family="finite")
    with pytest.raises(UserError, match="'instructive' does not apply to finite CIRL games"):
        make_human("instructive", family="finite")
    with pytest.raises(UserError, match="'aware' does not apply to the navigation game"):
        make_robot("aware", family="navigation")
    assert {r["name"]: r["families"] for r in rows["humans"]}["instructive"] == ["navigation"]
    with pytest.raises(UserError, match="takes no option --beta"):
        make_human("expert", family="finite", beta=2.0)
    assert make_human("boltzmann", family="finite", beta=2.0).solved.beta == 2.0


def test_policy_agents_follow_the_committed_plan_as_the_solver_defines_it():
    """With ε = 0 a cirl-exact robot and a Boltzmann human play exactly what the solved policy's own
    update_belief prescribes (the plan's continuation after each step), whatever H drew."""
    task = cirl_mujoco.load("chef-world-small", seed=0)
    game = task.game
    solved = solve(game, method="generalized", human="boltzmann", beta=1.0)
    for seed in range(12):
        info = TaskInfo("chef-world-small", game, 0.0, seed)
        robot, human = make_robot("cirl-exact", family="finite"), make_human("boltzmann", family="finite", beta=1.0)
        robot.solved = human.solved  # R plays the Boltzmann-solved policy (the same solve: per_game)
        k = task.sample_theta(seed)
        from cirl_mujoco.episode import AbstractWorld, run_episode

        robot.reset(info)
        human.reset(HumanInfo(**vars(info), theta_index=k))
        trace = run_episode(game, AbstractWorld(game, k, seed), robot, human, k)
        policy, belief, state = solved.policy, Belief.from_probs(game.initial[trace.states[0]]), trace.states[0]
        for t, (s, a_h, a_r) in enumerate(zip(trace.states, trace.human_actions, trace.robot_actions, strict=True)):
            assert s == state and a_r == policy.robot_action(t, s, belief)
            belief = policy.update_belief(t, s, belief, a_h)
            state = int(np.argmax(game.transition[s, a_h, a_r]))
        assert robot.follower.off_plan == 0 and robot.follower.off_policy == 0


@pytest.mark.parametrize("task", ["office-supplies", "office-supplies-rounds", "chef-world-small"])
def test_the_expert_rule_is_the_first_best_action_of_each_state_and_theta(task):
    """expert_rule picks, at once for every (s, θ), what _first_best picks for each: the best a_H of
    the full-information Q, ties within the tolerance to the first in the task's preference."""
    from cirl_mujoco.agents.finite import _first_best, expert_rule, full_information_q

    loaded = cirl_mujoco.load(task)
    game, preference = loaded.game, loaded.tie_preference
    q = full_information_q(game)
    for qt, rule in zip(q, expert_rule(game, q, preference), strict=True):
        best_h = qt.max(axis=2)
        for s in range(game.num_states):
            for k in range(game.num_theta):
                expected = np.eye(game.num_human_actions)[_first_best(best_h[s, :, k], preference)]
                assert np.array_equal(rule[s, k], expected)
