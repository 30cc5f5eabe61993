"""Every task as an environment: dm_env (robot's view, human inside), Gymnasium, PettingZoo."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

import cirl_mujoco
import cirl_mujoco.errors
from cirl_mujoco.domains.office.game import HUMAN_ACTIONS, ROBOT_ACTIONS
from cirl_mujoco.envs.gym_env import gym_id
from cirl_mujoco.envs.two_agent import TwoAgentEnv

TASKS = sorted(e.removeprefix("cirl_mujoco/") for e in gymnasium.registry if e.startswith("cirl_mujoco/"))


def test_every_task_is_registered():
    assert {"OfficeSupplies-v1", "ChefWorld-v1", "ChefWorldSmall-v1", "ChefWorldLarge-v1", "GoalReaching-v1"} <= set(
        TASKS)
    assert gym_id("chef-world-small-v1") == "cirl_mujoco/ChefWorldSmall-v1"


def test_office_in_physics_pays_what_the_trays_hold():
    env = cirl_mujoco.make("office-supplies", human="expert", seed=3, theta=900)  # θ = 0.9: π_E plays (2,0)
    ts = env.reset()
    assert ts.first() and int(ts.observation["state"]) == 0 and int(ts.observation["human_action"]) == -1
    assert set(ts.observation) == {"t", "state", "human_action", "robot_action"}  # no θ for R
    ts = env.step(0)  # R's action is ignored in round 0
    assert ts.reward == pytest.approx(0.9 * 2) and not ts.last()
    assert int(ts.observation["human_action"]) == HUMAN_ACTIONS.index((2, 0))  # as physics showed it
    ts = env.step(ROBOT_ACTIONS.index((90, 0)))
    assert ts.last() and ts.reward == pytest.approx(0.9 * 90)
    for key, spec in env.observation_spec().items():
        spec.validate(ts.observation[key])
    assert env.step(0).first()  # stepping after the end starts a new episode


def _rollout(env, actions):
    ts, seen = env.reset(), []
    for a in actions:
        ts = env.step(a)
        seen.append((ts.reward, {k: int(v) for k, v in ts.observation.items()}))
    return seen


def test_same_seed_same_episodes_and_theta_drawn_from_the_prior():
    a = cirl_mujoco.make("chef-world-small", physics=False, seed=5)
    b = cirl_mujoco.make("chef-world-small", physics=False, seed=5)
    assert _rollout(a, [0, 1, 0, 2]) == _rollout(b, [0, 1, 0, 2])
    task = a.task
    draws = {task.sample_theta(seed) for seed in range(40)}
    assert draws == set(range(task.game.num_theta))


@pytest.mark.parametrize("task", TASKS)
def test_gymnasium_check_env_passes_on_the_abstraction(task):
    check_env(gymnasium.make(f"cirl_mujoco/{task}", physics=False).unwrapped, skip_render_check=True)


@pytest.mark.parametrize("task", ["OfficeSupplies-v1", "ChefWorldSmall-v1", "GoalReaching-v1"])
def test_gymnasium_check_env_passes_in_physics(task):
    env = gymnasium.make(f"cirl_mujoco/{task}")
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=2)
    assert env.observation_space.contains(obs) and env.unwrapped.task_info.epsilon >= 0


@pytest.mark.parametrize("task", ["office-supplies", "chef-world", "chef-world-small", "goal-reaching"])
def test_pettingzoo_parallel_api_passes_on_the_abstraction(task):
    parallel_api_test(TwoAgentEnv(task, physics=False), num_cycles=30)


def test_pettingzoo_parallel_api_passes_in_the_kitchen():
    parallel_api_test(TwoAgentEnv("chef-world-small", physics=True), num_cycles=2)


def test_goal_reaching_in_physics_shows_r_the_cells_and_h_s_moves_but_not_theta():
    env = cirl_mujoco.make("goal-reaching", human="expert", seed=6)
    trial = env.task.trial_of(6)
    L, horizon = env.task.game.learning_steps, env.task.game.learning_steps + env.task.game.deployment_steps
    ts = env.reset()
    assert set(ts.observation) == {"t", "state", "human_action", "robot_action", "centres"}  # no θ for R
    assert np.array_equal(ts.observation["centres"], trial.centres) and int(ts.observation["state"]) == 55
    plan = env.human.plan
    for t in range(horizon):
        ts = env.step(0)  # N: ignored while H demonstrates
        for key, spec in env.observation_spec().items():
            spec.validate(ts.observation[key])
        if t < L - 1:
            assert int(ts.observation["state"]) == plan[t + 1] and ts.reward == 0.0
        elif t == L - 1:
            assert int(ts.observation["state"]) == trial.deploy_start and ts.reward == 0.0  # R's start
            assert int(ts.observation["human_action"]) == env.game.move_between(plan[-2], plan[-1])
        else:
            assert int(ts.observation["human_action"]) == -1 and int(ts.observation["robot_action"]) == 0
    assert ts.last() and int(ts.observation["t"]) == horizon
    with pytest.raises(cirl_mujoco.errors.UserError, match="theta cannot be fixed"):
        cirl_mujoco.make("goal-reaching", theta=3)


def test_goal_reaching_two_agent_view_in_physics_gives_theta_to_the_human_only():
    env = TwoAgentEnv("goal-reaching", physics=True, seed=2)
    parallel_api_test(env, num_cycles=3)
    observations, _ = env.reset(seed=5)
    assert np.array_equal(observations["human"]["theta"], env.task.sample_theta(5))
    assert "theta" not in observations["robot"]
    assert env.observation_space("human").contains(observations["human"])


def test_pettingzoo_parallel_api_passes_in_physics_and_only_the_human_sees_theta():
    env = TwoAgentEnv("office-supplies", physics=True, seed=1)
    parallel_api_test(env, num_cycles=3)
    observations, _ = env.reset(seed=4)
    assert "theta" in observations["human"] and "theta" not in observations["robot"]
    _, rewards, terminations, _, _ = env.step({"human": HUMAN_ACTIONS.index((1, 1)), "robot": 0})
    assert rewards["human"] == rewards["robot"] == pytest.approx(1.0)  # (1,1) pays 1 for every θ
    assert not any(terminations.values())
    env.step({"human": 0, "robot": 0})
    assert env.agents == []
    with pytest.raises(RuntimeError, match="reset"):
        env.step({"human": 0, "robot": 0})


def _dm_env_suite(task_name: str):
    """dm_env's own conformance suite (dm_env.test_utils.EnvironmentTestMixin) on one task, on the
    abstraction, with random actions from a seeded stream long enough to end two episodes."""
    import unittest

    from dm_env import test_utils

    class Conformance(test_utils.EnvironmentTestMixin, unittest.TestCase):
        def make_object_under_test(self):
            return cirl_mujoco.make(task_name, physics=False, seed=0)

        def make_action_sequence(self):
            rng = np.random.default_rng(0)
            for _ in range(60):
                yield np.int64(rng.integers(self.environment.action_spec().num_values))

    return unittest.defaultTestLoader.loadTestsFromTestCase(Conformance)


@pytest.mark.parametrize("task", TASKS)
def test_dm_env_conformance_suite_passes(task):
    import unittest

    result = unittest.TestResult()
    _dm_env_suite(_spec_name(task)).run(result)
    assert result.testsRun >= 4 and not result.failures and not result.errors, result.failures + result.errors


def _spec_name(gym_task: str) -> str:
    """The spec name (chef-world-small-v1) of a Gymnasium id's task part (ChefWorldSmall-v1)."""
    from cirl_mujoco.domains import registry

    return next(name for name in registry.spec_files() if gym_id(name) == f"cirl_mujoco/{gym_task}")
