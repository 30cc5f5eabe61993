"""The goal-reaching robots and human models, checked on the abstraction against independent
computations: the irl robot's fit, the oracle's optimum by enumeration, the humans' demonstrations."""

import numpy as np
import pytest
import torch
from navigation_brute_force import all_paths

import cirl_mujoco
from cirl_mujoco.agents.protocol import Observation
from cirl_mujoco.agents.registry import make_human, make_robot
from cirl_mujoco.core.irl import fit_maxent_irl, path_feature_counts
from cirl_mujoco.domains.goal_reaching.view import MOVE_NAMES, STAY

SMALL = {"grid": {"width": 4, "height": 4}, "horizon": 6, "learning_steps": 3, "num_features": 2}


@pytest.fixture(scope="module")
def task():
    return cirl_mujoco.load("goal-reaching", seed=0)


def _fit(view, cells):
    """θ̂ of core.irl's MaxEnt fit on a path of cells, with the task's λ and tolerances."""
    nav, demo = view.navigation, torch.tensor([cells])
    return fit_maxent_irl(view.mdp, view.features, path_feature_counts(view.features, demo), demo[:, 0],
                          len(cells) - 1, view.rationality, tol=nav.irl_tol, max_iters=nav.irl_max_iters).theta[0]


@pytest.mark.parametrize("seed", [0, 7])
def test_irl_theta_hat_is_maxent_irl_on_the_demonstration_it_saw(seed):
    task = cirl_mujoco.load("goal-reaching", seed=seed)
    robot, human = task.agents("irl", "expert")
    result = task.run_episode(physics=False, agents=(robot, human))
    demo = result["demonstration"]["realized"]
    assert robot.demonstration == demo and len(demo) == task.game.learning_steps + 1
    assert np.array_equal(robot.theta_hat, _fit(task.info(seed).game, demo).numpy())
    assert result["theta_hat"] == robot.theta_hat.tolist()
    assert np.array_equal(robot.theta_hat_history[-1], robot.theta_hat)


def test_irl_fits_the_steps_it_saw_when_physics_showed_no_last_move(task):
    view = task.info(0).game
    L = view.learning_steps
    moves = [0, 2, 2, 1, 3, STAY, 0, 0]
    path = view.path_of(view.start, moves)
    robot = make_robot("irl", family="navigation")
    robot.reset(task.info(0))
    for t in range(L):
        seen = (None, None) if t == 0 else (moves[t - 1], STAY)
        assert robot.act(Observation(t, path[t], *seen)) == STAY
    robot.act(Observation(L, 12, None, STAY))  # at R's start; H's last move matched no move
    assert robot.demonstration == path[:L]
    assert np.array_equal(robot.theta_hat, _fit(view, path[:L]).numpy())


@pytest.mark.parametrize("seed", range(4))
def test_oracle_earns_the_optimal_value_from_the_deployment_start(seed):
    """The optimum by enumerating every deployment path (4 × 4 grid, 3 deployment steps)."""
    task = cirl_mujoco.load("goal-reaching", seed=seed, overrides=SMALL)
    view, trial = task.info(seed).game, task.trial_of(seed)
    reward = view.rewards(torch.as_tensor(trial.theta[None]))[0].numpy()
    paths = all_paths(4, 4, trial.deploy_start, view.deployment_steps)
    best = max(reward[list(p[1:])].sum() for p in paths)
    returns = {robot: task.run_episode(robot=robot, physics=False)["return"] for robot in ("oracle", "irl", "random")}
    assert returns["oracle"] == pytest.approx(best, abs=1e-12)
    assert returns["irl"] <= returns["oracle"] + 1e-12 and returns["random"] <= returns["oracle"] + 1e-12


@pytest.mark.parametrize("kind, eta", [("expert", None), ("instructive", 3.0), ("instructive", 0.1)])
def test_demonstrations_are_the_navigation_games_paths(kind, eta):
    for seed in (0, 3):
        task = cirl_mujoco.load("goal-reaching", seed=seed)
        view, trial = task.info(seed).game, task.trial_of(seed)
        theta = torch.as_tensor(trial.theta[None])
        expected = view.navigation.demonstrations(view.features, theta, kind, (eta or 0.0,))[0, 0].tolist()
        robot, human = task.agents("random", kind, eta=eta)
        result = task.run_episode(physics=False, agents=(robot, human))
        assert human.plan == result["demonstration"]["planned"] == result["demonstration"]["realized"] == expected
        assert human.eta_info["eta"] == eta


def test_a_human_off_its_plan_moves_towards_the_next_planned_cell(task):
    human = make_human("expert", family="navigation")
    info = task.info(0)
    human.reset(task.human_info(0, task.sample_theta(0)))
    view, plan = info.game, human.plan
    assert [human.act(Observation(t, plan[t], None, None)) for t in range(view.learning_steps)] == [
        view.move_between(a, b) for a, b in zip(plan, plan[1:], strict=False)]
    width = view.navigation.width
    target = plan[1]
    off = target + 2 if (target % width) + 2 < width else target - 2  # two columns away from it
    move = human.act(Observation(0, off, None, None))
    assert MOVE_NAMES[move] == ("W" if off > target else "E")
    assert human.act(Observation(view.learning_steps, plan[-1], None, None)) == STAY


def test_the_random_robot_is_seeded_and_the_oracle_alone_is_told_theta(task, tmp_path):
    def moves(seed):
        robot = make_robot("random", family="navigation")
        robot.reset(task.info(seed))
        return [robot.act(Observation(t, 55, None, None)) for t in range(40)]

    assert moves(1) == moves(1) and moves(1) != moves(2) and set(moves(1)) == set(range(5))
    from plugin_agents import recorded

    robot = make_robot("plugin_agents:FirstActionRobot", family="navigation", args={"record": str(tmp_path / "r")})
    task.run_episode(physics=False, agents=(robot, make_human("expert", family="navigation")))
    calls = recorded(tmp_path / "r")
    (info,) = [value for method, _, value in calls if method == "reset"]
    observations = [value for method, _, value in calls if method == "act"]
    assert not hasattr(info, "theta") and info.game.centres.tolist() == task.trial.centres.tolist()
    L = info.game.learning_steps
    assert observations[L].state == task.trial.deploy_start and observations[L].human_action is not None


def test_the_instructive_human_cross_validates_eta_when_none_is_given(tmp_path, monkeypatch):
    from cirl_mujoco.domains.goal_reaching.instructive_eta import cross_validated_eta

    monkeypatch.setenv("CIRL_MUJOCO_CACHE_DIR", str(tmp_path))
    small = {"instructive": {"validation_samples": 2, "eta_grid": [0.0, 10.0]}}
    task = cirl_mujoco.load("goal-reaching", seed=4, overrides=small)
    human = make_human("instructive", family="navigation")
    human.reset(task.human_info(4, task.sample_theta(4)))
    assert human.eta_info["source"] == "cross-validation"
    assert human.eta_info["eta"] == cross_validated_eta(task.game, 3, task.config, 0)["eta"]
