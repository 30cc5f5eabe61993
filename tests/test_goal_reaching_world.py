"""The goal-reaching world: its phases, what R observes, the deployment teleport, the rewards, moves
off the grid, physics against the abstraction, and physics that cannot go on."""

import numpy as np
import pytest

import cirl_mujoco
from cirl_mujoco.domains.goal_reaching.view import MOVE_NAMES, STAY
from cirl_mujoco.episode import Session

N, S, E, W = (MOVE_NAMES.index(m) for m in "NSEW")
HUMAN_MOVES = [N, E, E, S, W, STAY, N, N]  # from the middle of the 10 × 10 grid: never off it


@pytest.fixture(scope="module")
def task():
    return cirl_mujoco.load("goal-reaching", seed=0)


def _seed_near_the_west_edge(task) -> int:
    """The first seed whose deployment starts within 3 columns of the west edge (so 8 W moves hit it)."""
    return next(seed for seed in range(100) if task.trial_of(seed).deploy_start % task.game.width <= 3)


def _play(task, seed, physics, human_moves, robot_moves, observer=None):
    """Step a world with scripted moves; returns (observations R got, rewards, outcomes, world)."""
    view, theta = task.info(seed).game, task.sample_theta(seed)
    world = task.new_world(seed, theta, physics, observer=observer)
    session = Session(view, world, None, theta)
    observations, rewards = [session.start()], []
    for a_h, a_r in zip(human_moves, robot_moves, strict=True):
        observation, reward, done = session.step(a_r, a_h)
        observations.append(observation)
        rewards.append(reward)
    assert done
    return observations, rewards, session.trace, world


def _cell_reward(view, theta, cell) -> float:
    """θᵀφ at a cell's centre, computed here from the RBF's definition, φ_i = exp(−‖x − c_i‖ / σ)."""
    row, col = divmod(cell, view.navigation.width)
    distance = np.linalg.norm(np.array([col, row], dtype=float) - view.centres, axis=1)
    return float(np.exp(-distance / view.navigation.sigma) @ theta)


def test_the_phases_what_r_observes_and_the_rewards(task):
    seed = _seed_near_the_west_edge(task)
    view, trial = task.info(seed).game, task.trial_of(seed)
    L = view.learning_steps
    robot_moves = [E] * L + [W] * view.deployment_steps  # R's learning-phase moves must be ignored
    observations, rewards, _, world = _play(task, seed, False, HUMAN_MOVES + [STAY] * view.deployment_steps,
                                            robot_moves)
    demo = view.path_of(view.start, HUMAN_MOVES)
    assert [o.state for o in observations[:L]] == demo[:L]
    assert [o.human_action for o in observations[1:L + 1]] == HUMAN_MOVES  # the last one arrives at t = L
    assert observations[L].state == trial.deploy_start  # teleported to R's start
    assert all(o.human_action is None for o in observations[L + 1:])  # H does not act in deployment
    assert world.cells("demonstration") == demo
    assert rewards[:L] == [0.0] * L
    # Deployment: W until the west edge, where a move off the grid keeps the cell (and is paid again).
    row, col = divmod(trial.deploy_start, view.navigation.width)
    cells = [row * view.navigation.width + max(col - i, 0) for i in range(1, view.deployment_steps + 1)]
    assert [o.state for o in observations[L + 1:]] == cells and cells[-1] == cells[-2]
    assert rewards[L:] == pytest.approx([_cell_reward(view, trial.theta, c) for c in cells], abs=1e-12)


def test_physics_and_the_abstraction_agree_when_physics_succeeds(task):
    seed = _seed_near_the_west_edge(task)
    view, trial = task.info(seed).game, task.trial_of(seed)
    moves = (HUMAN_MOVES + [STAY] * view.deployment_steps, [STAY] * view.learning_steps + [W] * view.deployment_steps)
    abstract = _play(task, seed, False, *moves)
    physical = _play(task, seed, True, *moves)
    world = physical[3]
    assert [e.status for e in physical[2].executions] == ["ok"] * 18
    assert [(o.t, o.state, o.human_action, o.robot_action) for o in physical[0]] == [
        (o.t, o.state, o.human_action, o.robot_action) for o in abstract[0]]
    assert physical[2].exact_states == abstract[2].exact_states == [True] * view.horizon
    # Physics pays θᵀφ of where the pinch site came to rest, within position_tolerance of the cell
    # centre: |Δ reward| ≤ Σ|θ_i| · (tolerance in cells) / σ, since |∂φ_i/∂x| ≤ 1/σ.
    scene = world.arm.scene
    cells_off = scene.config["arm"]["position_tolerance"] / scene.extra.cell_size
    bound = np.abs(trial.theta).sum() * cells_off / view.navigation.sigma
    assert np.max(np.abs(np.subtract(physical[1], abstract[1]))) <= bound
    assert physical[1] != abstract[1]  # and it is the physical position, not the cell, that is paid


def test_physical_rewards_are_the_rbf_of_the_pinch_site_and_the_teleport_takes_no_time(task):
    from cirl_mujoco.core.features import rbf_features
    from cirl_mujoco.domains.goal_reaching.scene import cell_centre, grid_coords, index_cell

    seed = 2
    view, trial = task.info(seed).game, task.trial_of(seed)
    L = view.learning_steps
    theta = trial.theta
    world = task.new_world(seed, theta, True)
    scene = world.arm.scene
    session = Session(view, world, None, theta)
    session.start()
    for t in range(view.horizon):
        _, reward, _ = session.step(N if t >= L else STAY, HUMAN_MOVES[t] if t < L else STAY)
        if t == L - 1:
            *_, last, placed = session.trace.executions
            assert placed.action is None and placed.actor == "robot"  # the arm put at R's start ...
            assert placed.physics_steps == 0 and placed.sim_time == last.sim_time  # ... at once
            target = cell_centre(scene, index_cell(scene, trial.deploy_start))
            assert np.linalg.norm(scene.ee_pos() - target) < scene.config["arm"]["position_tolerance"]
        if t >= L:
            paid = rbf_features(grid_coords(scene, scene.ee_pos()), trial.centres, view.navigation.sigma) @ theta
            assert reward == pytest.approx(float(paid), abs=1e-12)
        else:
            assert reward == 0.0


def test_unstable_physics_stops_the_episode(task):
    updates = []

    def blow_up(executor):
        updates.append(1)
        if len(updates) == 30:  # during H's second move
            executor.scene.data.qvel[:] = 1e12

    result = task.run_episode(robot="oracle", observer=blow_up)
    assert "unstable" in result["stopped_early"]
    assert [s["status"] for s in result["statuses"]] == ["ok", "ok", "unstable"]
    assert len(result["steps"]) == 2 and result["regret"]["abstract"] is None and result["return"] == 0.0
