"""The fast path of the abstraction (envs/fast_play.py) plays RobotEnvironment's episodes bit for bit:
the same seeded episodes with the same random actions through it and through episode.Session
(`fast=False`, as evaluate plays them) give equal observations, rewards, ends and infos, field by
field, for every task the throughput benchmark measures and for human models of every kind."""

import gymnasium
import numpy as np
import pytest

import cirl_mujoco
from cirl_mujoco.domains.finite_task import _PRIOR_STREAM
from cirl_mujoco.envs.gym_env import STREAM_EPISODES, gym_id
from cirl_mujoco.envs.prior_draws import ThetaDraws
from cirl_mujoco.splits import episode_seed

TASKS = ["office-supplies", "office-supplies-rounds", "chef-world", "chef-world-shared", "chef-world-trio",
         "goal-reaching", "goal-reaching-k10"]


def _make(task, **kwargs):
    return gymnasium.make(gym_id(cirl_mujoco.load(task).name), physics=False, **kwargs)


def _play(env, seed: int, episodes: int) -> list:
    """Every return of reset and step over `episodes` episodes: mostly legal random actions, some
    masked ones (which ruin ChefWorld's dish), a reseed halfway."""
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    out, played = [(obs, info)], 0
    while played < episodes:
        legal = np.flatnonzero(info["action_mask"])
        action = int(rng.choice(legal)) if rng.random() < 0.85 else int(rng.integers(env.action_space.n))
        obs, reward, terminated, truncated, info = env.step(action)
        out.append((obs, reward, terminated, truncated, info))
        if terminated or truncated:
            played += 1
            obs, info = env.reset(seed=seed + 1) if played == episodes // 2 else env.reset()
            out.append((obs, info))
    return out


def _equal(a, b) -> bool:
    """Equal in value and in type, arrays in dtype and shape too (bit for bit)."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b)
    return type(a) is type(b) and a == b


def _assert_same_play(task, episodes=30, **kwargs):
    fast, reference = _make(task, **kwargs), _make(task, fast=False, **kwargs)
    assert type(fast.unwrapped.episodes).__name__ != "SessionEpisodes"
    a, b = _play(fast, 11, episodes), _play(reference, 11, episodes)
    assert len(a) == len(b)
    for i, (x, y) in enumerate(zip(a, b, strict=True)):
        assert _equal(x, y), f"{task} {kwargs}: return {i} differs:\n{x}\n{y}"
    assert fast.unwrapped._env._root == reference.unwrapped._env._root


@pytest.mark.parametrize("task", TASKS)
def test_the_fast_path_plays_the_sessions_episodes_bit_for_bit(task):
    _assert_same_play(task)


@pytest.mark.parametrize(("task", "human"), [
    ("chef-world-shared", "population"), ("office-supplies-rounds", "population"), ("goal-reaching", "population"),
    ("office-supplies", "boltzmann"), ("office-supplies", "best-response"), ("chef-world-trio", "fumbling"),
    ("chef-world", "noisy"), ("goal-reaching-k10", "softmax"),
])
def test_every_kind_of_human_model_plays_the_same_on_the_fast_path(task, human):
    _assert_same_play(task, episodes=20, human=human)


def test_validation_episodes_play_the_same():
    _assert_same_play("chef-world-trio", episodes=10, split="validation")


def test_theta_drawn_in_batches_is_sample_thetas():
    for name in ("office-supplies", "chef-world-shared"):
        task = cirl_mujoco.load(name)
        draws = ThetaDraws(task, _PRIOR_STREAM, batch=256)
        for first in (episode_seed("train", 0), episode_seed("train", 7 * STREAM_EPISODES + 3),
                      episode_seed("validation", 5), episode_seed("validation", 2**62 - 600)):
            roots = [first + i for i in range(600)]
            drawn = [draws.theta(r, lambda n, r=r: [r + 1 + j for j in range(n)]) for r in roots]
            assert drawn == [task.sample_theta(r) for r in roots]
        assert len(set(drawn)) > 1


def test_goal_reachings_observation_carries_the_episodes_own_centres():
    env = _make("goal-reaching")
    seen = []
    for seed in (0, 1):
        obs, _ = env.reset(seed=seed)
        centres = env.unwrapped.task_info.game.centres
        assert np.array_equal(obs["centres"], centres)
        seen.append(obs["centres"])
        while True:
            obs, _, terminated, truncated, _ = env.step(4)
            assert np.array_equal(obs["centres"], centres)
            if terminated or truncated:
                break
    assert not np.array_equal(*seen)  # two episodes, two sets of centres (they were both seed 0's)
