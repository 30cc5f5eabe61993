"""The dm_env and PettingZoo-style views of a CIRL game: returns, information structure, determinism."""

import numpy as np
import pytest

from cirl_mujoco.domains.office_game import HUMAN_ACTIONS, ROBOT_ACTIONS, office_supply_game
from cirl_mujoco.env import CIRLEnvironment, TwoAgentCIRL


def test_office_episode_return_is_the_game_reward():
    game = office_supply_game(11)
    env = CIRLEnvironment(game, seed=3, theta_index=8)  # θ = 0.8
    ts = env.reset()
    assert ts.first() and int(ts.observation["state"]) == 0
    ts = env.step((HUMAN_ACTIONS.index((2, 0)), 0))
    assert ts.reward == pytest.approx(0.8 * 2) and ts.discount == 1.0 and not ts.last()
    ts = env.step((0, ROBOT_ACTIONS.index((90, 0))))
    assert ts.reward == pytest.approx(0.8 * 90) and ts.last()
    assert env.step((0, 0)).first()  # stepping after the end starts a new episode


def test_specs_bound_the_observations():
    env = CIRLEnvironment(office_supply_game(5), seed=0)
    ts = env.reset()
    for key, spec in env.observation_spec().items():
        spec.validate(ts.observation[key])
    env.action_spec().validate(np.array([2, 2]))
    with pytest.raises(ValueError, match="outside"):
        env.step((3, 0))
    with pytest.raises(ValueError, match="theta index 5 is outside 0..4"):
        CIRLEnvironment(office_supply_game(5), theta_index=5)


def test_robot_never_sees_theta_and_same_seed_same_draws():
    game = office_supply_game(101)
    draws = []
    for _ in range(2):
        two = TwoAgentCIRL(game, seed=11)
        obs, _ = two.reset()
        assert "theta" in obs["human"] and "theta" not in obs["robot"]
        obs, rewards, term, _, _ = two.step({"human": 1, "robot": 0})
        assert rewards["human"] == rewards["robot"] == pytest.approx(1.0)  # (1,1) pays 1 for every θ
        assert obs["robot"]["last_human_action"] == 1 and not any(term.values())
        draws.append(two._env._theta)
    assert draws[0] == draws[1]


def test_two_agent_step_after_the_end_asks_for_reset():
    two = TwoAgentCIRL(office_supply_game(5), seed=0)
    with pytest.raises(RuntimeError, match="reset"):
        two.step({"human": 0, "robot": 0})
    two.reset()
    two.step({"human": 0, "robot": 0})
    _, _, term, _, _ = two.step({"human": 0, "robot": 0})
    assert all(term.values()) and two.agents == []
    with pytest.raises(RuntimeError, match="reset"):
        two.step({"human": 0, "robot": 0})
