"""The Gymnasium environments as a learner meets them: spaces SB3 takes, history, masks, info,
seeds, the horizon, rendering, and the exact-belief wrapper."""

import gymnasium
import numpy as np
import pytest
from gymnasium.wrappers import FlattenObservation

import cirl_mujoco
from cirl_mujoco.envs.belief_wrapper import BeliefObservation
from cirl_mujoco.envs.gym_env import STREAM_EPISODES, gym_id
from cirl_mujoco.errors import UserError
from cirl_mujoco.splits import episode_seed

TASKS = ["office-supplies", "chef-world-shared", "chef-world-trio", "goal-reaching-k10"]


def _make(task, **kwargs):
    return gymnasium.make(gym_id(cirl_mujoco.load(task).name), physics=False, **kwargs)


def _play(env, seed, pick=lambda env, rng: None):
    """One episode with random unmasked actions; (observations, rewards, infos)."""
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    observations, rewards, infos = [obs], [], [info]
    done = False
    while not done:
        allowed = np.flatnonzero(info["action_mask"])
        obs, reward, terminated, truncated, info = env.step(int(rng.choice(allowed)))
        observations.append(obs)
        rewards.append(reward)
        infos.append(info)
        done = terminated or truncated
    return observations, rewards, infos


@pytest.mark.parametrize("task", TASKS)
def test_every_space_takes_sb3s_policies_and_flattening(task):
    from sb3_contrib import MaskablePPO

    env = _make(task)
    for space in env.observation_space.spaces.values():
        if isinstance(space, gymnasium.spaces.Discrete):
            assert space.start == 0
    flat = FlattenObservation(env)
    obs, _ = flat.reset(seed=1)
    assert flat.observation_space.contains(obs)
    model = MaskablePPO("MultiInputPolicy", env, n_steps=32, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(64)  # raised "Class values must be non-negative" on the old Discrete(start=-1) fields


@pytest.mark.parametrize("task", TASKS)
def test_the_observation_keeps_every_move_r_saw_and_the_end_says_the_return(task):
    env = _make(task, fast=False)  # the Session's trace to check against (the fast path plays the same: test_fast_play)
    observations, rewards, infos = _play(env, seed=4)
    session = env.unwrapped._env.session
    trace = session.trace
    last = observations[-1]
    horizon = env.unwrapped._env.game.horizon
    assert env.spec.max_episode_steps == horizon and len(rewards) == horizon
    seen = [0 if a is None else a + 1 for a in trace.observed_human_actions]
    assert last["human_actions"].tolist() == seen
    assert last["robot_actions"].tolist() == [a + 1 for a in trace.robot_actions]
    assert infos[-1]["return"] == pytest.approx(trace.discounted_return)
    assert infos[-1]["physics_failed"] is False
    assert all(info["statuses"] and set(info["statuses"]) == {"ok"} for info in infos[1:])
    for info in infos:  # θ never rides in info, nor in an observation
        assert not any("theta" in key for key in info)
    assert not any("theta" in key for key in last)
    with pytest.raises(RuntimeError, match="call reset"):
        env.unwrapped.step(0)


def test_chef_world_masks_out_of_turn_moves_and_office_masks_nothing():
    env = _make("chef-world-shared")
    obs, info = env.reset(seed=0)
    game = env.unwrapped._env.game
    assert game.state_names[int(obs["state"]) - 1].startswith("H:")  # H moves first
    assert info["action_mask"].tolist() == [True, False, False, False, False]  # R may only wait
    assert (env.unwrapped.action_masks() == info["action_mask"]).all()
    office = _make("office-supplies")
    _, info = office.reset(seed=0)
    assert info["action_mask"].all()
    _, _, infos = _play(office, seed=0)
    assert all(i["action_mask"].all() for i in infos)


def test_a_masked_action_is_one_that_ruins_the_dish():
    env = _make("chef-world-trio")
    _, info = env.reset(seed=2)
    masked = np.flatnonzero(~info["action_mask"])
    assert masked.size
    _, reward, terminated, _, _ = env.step(int(masked[0]))
    game = env.unwrapped._env.game
    sink = game.num_states - 1
    assert env.unwrapped.episodes.state == sink  # ruined: nothing can be earned from here


def test_vector_copies_play_disjoint_episodes_and_seeds_replay():
    def roots(seed, copies=3, episodes=4):
        envs = gymnasium.make_vec(gym_id(cirl_mujoco.load("chef-world-trio").name), num_envs=copies,
                                  vectorization_mode="sync", physics=False)
        envs.reset(seed=seed)
        seen = [[e.unwrapped._env._root] for e in envs.envs]
        for _ in range(episodes - 1):
            for e, row in zip(envs.envs, seen, strict=True):
                e.reset()
                row.append(e.unwrapped._env._root)
        return seen

    first = roots(seed=10)
    flat = [r for row in first for r in row]
    assert len(set(flat)) == len(flat)  # no copy replays another's episode
    assert first[1][0] == episode_seed("train", 11 * STREAM_EPISODES)  # copy k plays stream seed + k
    assert roots(seed=10) == first  # the same seed, the same episodes
    unseeded = _make("chef-world-trio")
    unseeded.reset()
    assert unseeded.unwrapped._env._root not in flat  # no seed: a random stream, not seed 0's


def test_same_seed_same_episode_bit_for_bit():
    a = _play(_make("goal-reaching-k10"), seed=7)
    b = _play(_make("goal-reaching-k10"), seed=7)
    assert a[1] == b[1]
    for x, y in zip(a[0], b[0], strict=True):
        assert all(np.array_equal(x[k], y[k]) for k in x)


def test_rgb_array_renders_the_scene_and_human_is_refused_in_one_line():
    env = gymnasium.make(gym_id(cirl_mujoco.load("office-supplies").name), physics=True, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (360, 480, 3) and frame.std() > 10  # a scene, not a blank
    env.close()
    with pytest.raises(UserError, match="render_mode 'human' is not offered"):
        gymnasium.make(gym_id(cirl_mujoco.load("office-supplies").name), render_mode="human")


def test_the_belief_wrapper_is_the_exact_posterior_r_would_hold():
    from cirl_mujoco.agents.registry import make_robot

    env = BeliefObservation(_make("chef-world-trio"))
    obs, _ = env.reset(seed=3)
    game = env.unwrapped._env.game
    assert obs["belief"] == pytest.approx(np.full(game.num_theta, 1.0 / game.num_theta))
    robot = make_robot("bayes", family="finite")
    robot.reset(env.unwrapped.task_info)
    robot.act(env.unwrapped.episodes.observation)
    obs, *_ = env.step(0)
    robot.act(env.unwrapped.episodes.observation)
    assert obs["belief"] == pytest.approx(robot.belief.probs)
    assert obs["belief"].sum() == pytest.approx(1.0) and obs["belief"].max() < 1.0
    with pytest.raises(UserError, match="finite"):
        BeliefObservation(_make("goal-reaching-k10"))


def test_a_learner_cannot_play_the_test_split_or_seed_with_a_bool():
    with pytest.raises(UserError, match="the test split is played through `cirl-mujoco evaluate`"):
        _make("chef-world-trio", split="test")
    env = _make("chef-world-trio", split="validation")
    with pytest.raises(UserError, match="seed must lie in"):
        env.unwrapped.reset(seed=True)
    env.reset(seed=0)
    assert env.unwrapped._env._root == episode_seed("validation", 0)
