"""The navigation game: trials drawn from their own seeds, and the executor hook physics plugs into."""

import numpy as np
import pytest
import torch

from cirl_mujoco.domains import registry
from cirl_mujoco.domains.goal_reaching.navigation import NavigationGame


@pytest.fixture(scope="module")
def game():
    return NavigationGame(width=5, height=5, horizon=8, learning_steps=4)


def test_trials_depend_only_on_seed_stream_k_and_index(game):
    a = game.sample_trial(3, "test", 7, seed=1)
    b = game.sample_trial(3, "test", 7, seed=1)
    assert np.array_equal(a.centres, b.centres) and np.array_equal(a.theta, b.theta)
    other = [
        game.sample_trial(3, "validation", 7, 1),
        game.sample_trial(3, "test", 8, 1),
        game.sample_trial(3, "test", 7, 2),
    ]
    assert all(not np.array_equal(a.theta, o.theta) for o in other)
    assert len({tuple(c) for c in a.centres}) == 3 and np.all(np.abs(a.theta) <= 1)


def test_start_is_the_middle_cell(game):
    assert game.start == 12
    assert NavigationGame().start == 55


def test_identity_executor_changes_nothing_and_a_perturbing_one_is_what_r_learns_from(game):
    trials = [game.sample_trial(2, "test", i, 0) for i in range(3)]
    plain = game.play(trials, "instructive", (0.5,))
    calls = []

    def identity(trial, phase, path):
        calls.append((trial.index, phase, len(path)))
        return path

    same = game.play(trials, "instructive", (0.5,), executor=identity)
    assert sorted(calls) == sorted([(i, p, 5) for i in range(3) for p in ("demonstration", "deployment")])
    for a, b in zip(plain, same, strict=True):
        assert b.pop("planned_demo") == a["demo"]
        assert b.pop("physics_failures") == 0  # an executor without statuses reports no failures
        assert a == b

    def stay_put(trial, phase, path):
        return np.full_like(path, path[0]) if phase == "demonstration" else path

    stay_put.last_statuses = ["ok", "timeout"]  # as a physical executor reports them, per path
    moved = game.play(trials, "instructive", (0.5,), executor=stay_put)
    assert [row["physics_failures"] for row in moved] == [2, 2, 2]  # one per phase
    for row in moved:
        assert row["demo"] == [game.start] * 5 and row["planned_demo"] != row["demo"]
    assert any(m["theta_hat"] != p["theta_hat"] for m, p in zip(moved, plain, strict=True))


def test_executor_must_return_a_path_of_cells(game):
    trials = [game.sample_trial(2, "test", 0, 0)]
    with pytest.raises(ValueError, match="executor returned"):
        game.play(trials, "expert", executor=lambda trial, phase, path: path[:-1])
    with pytest.raises(ValueError, match="executor returned"):
        game.play(trials, "expert", executor=lambda trial, phase, path: path + 100)


def test_rows_carry_measures_and_one_row_per_eta(game):
    trials = [game.sample_trial(2, "test", i, 0) for i in range(2)]
    rows = game.play(trials, "instructive", (0.0, 1.0, 10.0))
    assert [(r["index"], r["eta"]) for r in rows] == [(i, e) for i in range(2) for e in (0.0, 1.0, 10.0)]
    assert all(r["regret"] >= -1e-12 and r["kl"] >= -1e-12 and r["reward_l2"] >= 0 and r["theta_sq"] >= 0 for r in rows)
    expert = game.play(trials, "expert")
    assert [r["eta"] for r in expert] == [None, None]
    with pytest.raises(ValueError, match="unknown human"):
        game.play(trials, "oracle")


def test_goal_reaching_task_loads_with_its_game_and_trial():
    task = registry.load("goal-reaching", seed=4)
    assert task.name == "goal-reaching-v1" and task.seed == 4
    assert task.game.num_cells == 100 and task.game.deployment_steps == 8
    assert task.trial.theta.shape == (task.config["num_features"],)
    assert torch.equal(task.game.mdp.valid, NavigationGame().mdp.valid)
