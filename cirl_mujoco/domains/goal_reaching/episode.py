"""What one goal-reaching episode reports, and its Rerun log: issue 3's figures of an issue 8 episode.

An episode is played through episode.Session in a GoalReachingWorld, by any robot and human model.
`episode_result` turns it into what `run goal-reaching` reports: the demonstration (planned: the
cells H's chosen moves make on the abstract grid from the middle; realized: the cells read back;
observed: what the robot fitted on, for a robot that says), the deployment likewise from R's start,
the return (H's reward as the world paid it: Σ over R's moves of θᵀφ(x), x where the move left the
pinch site; learning steps pay 0), regret as the optimal value from R's start minus what R earned,
abstractly (true reward of the cells read back) and physically (the return in physics), and, for a
robot that exposes a θ estimate `theta_hat`, the regret expected over a uniform deployment start,
the KL between the MaxEnt deployment distributions and the ℓ2 between the reward maps
(core/metrics.py). `log_episode` writes the physical episode's .rrd: the scene over time, each
phase's physical and abstract path, the true and inferred reward maps, the RBF markers and θ̂ per
IRL iteration.
"""

from __future__ import annotations

import numpy as np
import torch

from cirl_mujoco.core.metrics import deployment_kl, regret_by_start, reward_l2, theta_sq
from cirl_mujoco.core.solvers.mdp import value_iteration
from cirl_mujoco.domains.goal_reaching.navigation import Trial
from cirl_mujoco.domains.goal_reaching.view import NavigationView
from cirl_mujoco.domains.goal_reaching.world import DEMONSTRATION, DEPLOYMENT, GoalReachingWorld
from cirl_mujoco.episode import EpisodeTrace

DEMO_COLOR, DEPLOY_COLOR = (230, 150, 60), (60, 140, 230)


def episode_result(view: NavigationView, trial: Trial, world: GoalReachingWorld, trace: EpisodeTrace, robot,
                   human, physics: bool) -> dict:
    """The episode's figures (see the module docstring); None where the episode stopped before its
    end (regret) or the robot has no θ estimate (θ̂, KL, ‖θ_GT − θ̂‖², reward-map ℓ2, expected regret)."""
    mdp, steps, learning = view.mdp, view.deployment_steps, view.learning_steps
    true_reward = view.rewards(torch.as_tensor(trial.theta[None]))
    realized = world.cells(DEPLOYMENT)
    finished = trace.stopped_early is None
    best = float(value_iteration(mdp, true_reward, steps).value[0][0, trial.deploy_start])
    theta_hat = getattr(robot, "theta_hat", None)
    history = getattr(robot, "theta_hat_history", None)
    measures = {"expected_over_starts": None, "kl": None, "theta_sq": None, "reward_l2": None}
    if theta_hat is not None:
        estimated = view.rewards(torch.as_tensor(np.asarray(theta_hat, dtype=np.float64)[None]))
        measures = {
            "expected_over_starts": float(regret_by_start(mdp, true_reward, estimated, steps)[0].mean()),
            "kl": float(deployment_kl(mdp, true_reward, estimated, steps, view.rationality)[0]),
            "theta_sq": float(theta_sq(torch.as_tensor(trial.theta[None]), torch.as_tensor(
                np.asarray(theta_hat, dtype=np.float64)[None]))[0]),
            "reward_l2": float(reward_l2(true_reward, estimated)[0]),
        }
    names = view.robot_action_names
    return {
        "physics": physics,
        "num_features": view.num_features,
        "eta": getattr(human, "eta_info", None),
        "centres": trial.centres.tolist(),
        "theta": trial.theta.tolist(),
        "theta_hat": None if theta_hat is None else np.asarray(theta_hat).tolist(),
        "irl_iterations": None if history is None else len(history) - 1,
        "demonstration": {
            "planned": view.path_of(view.start, trace.human_actions[:learning]),
            "realized": world.cells(DEMONSTRATION),
            "observed": getattr(robot, "demonstration", None),
        },
        "deployment": {
            "start": trial.deploy_start,
            "planned": view.path_of(trial.deploy_start, trace.robot_actions[learning:]),
            "realized": realized,
        },
        "return": trace.discounted_return,
        "rewards": trace.rewards,
        "regret": {
            "abstract": best - float(true_reward[0, realized[1:]].sum()) if finished else None,
            "physical": best - trace.discounted_return if finished and physics else None,
            "expected_over_starts": measures["expected_over_starts"],
        },
        "kl": measures["kl"],
        "theta_sq": measures["theta_sq"],
        "reward_l2": measures["reward_l2"],
        "steps": trace.named_steps(view),
        "statuses": [
            {"actor": m.actor, "phase": m.phase, "action": "place" if m.action is None else names[m.action],
             "cell": m.target, "reached": m.cell, "status": m.execution.status, "detail": m.execution.detail}
            for m in world.moves
        ],
        "stopped_early": trace.stopped_early,
    }


def log_episode(recording, view: NavigationView, trial: Trial, world: GoalReachingWorld, result: dict, robot) -> None:
    """Everything issue 3 asks the .rrd to show, after a physical episode (world.arm a ReachArm)."""
    from cirl_mujoco.domains.goal_reaching.scene import cell_centre, index_cell

    arm = world.arm
    scene, frames = arm.scene, arm.runner.recorder.arrays()
    times = frames["time"]
    recording.log_frames(times, frames["xpos"], frames["xquat"])
    split = arm.placements[1] if len(arm.placements) > 1 else len(times)  # where the deployment starts
    for name, window, color in ((DEMONSTRATION, slice(0, split), DEMO_COLOR),
                                (DEPLOYMENT, slice(split, None), DEPLOY_COLOR)):
        recording.log_path(f"{name}/physical", times[window], frames["ee"][window], color)
        cells = np.array([cell_centre(scene, index_cell(scene, int(i))) for i in result[name]["planned"]])
        recording.log_static_path(f"{name}/abstract", cells, color)
        moves = [m for m in world.moves if m.phase == name]
        if moves:
            ok = sum(m.execution.status == "ok" for m in moves)
            step = view.learning_steps - 1 if name == DEMONSTRATION else view.horizon - 1
            recording.log_decision(step, moves[-1].execution.sim_time,
                                   f"{name}: {ok}/{len(moves)} plans ok; cells {result[name]['realized']}")
    maps = {"true": view.navigation.reward_map(trial.centres, trial.theta)}
    if result["theta_hat"] is not None:
        maps["inferred"] = view.navigation.reward_map(trial.centres, np.asarray(result["theta_hat"]))
    bound = max(max(np.abs(m).max() for m in maps.values()), 1e-9)
    for name, values in maps.items():
        recording.log_image(f"reward/{name}", values, -bound, bound)
    positions = np.array([cell_centre(scene, (int(round(y)), int(round(x)))) for x, y in trial.centres])
    colors = [(40, 170, 60) if t > 0 else (200, 50, 50) if t < 0 else (140, 140, 140) for t in trial.theta]
    radii = [0.004 + 0.01 * abs(t) for t in trial.theta]
    labels = [f"θ{i}={t:+.2f}" for i, t in enumerate(trial.theta)]
    recording.log_markers("rbf/centres", positions, colors, radii, labels)
    history = getattr(robot, "theta_hat_history", None)
    if history is not None:
        recording.log_series("irl/theta_hat", "irl_iteration", np.asarray(history))


def format_result(result: dict) -> str:
    r, eta = result["regret"], result["eta"]

    def figure(value) -> str:
        return "n/a" if value is None else f"{value:.4f}"

    ok = sum(s["status"] == "ok" for s in result["statuses"])
    lines = [
        f"{result['robot']} robot, {result['human']} human, {result['num_features']} RBF features"
        + (f", η = {eta['eta']} ({eta['source']}{', cached' if eta.get('cached') else ''})"
           if eta and eta["eta"] is not None else ""),
        f"θ_GT = {np.round(result['theta'], 3).tolist()}"
        + ("" if result["theta_hat"] is None else f"  θ̂ = {np.round(result['theta_hat'], 3).tolist()}"
           f"  ({result['irl_iterations']} IRL iterations)"),
        f"demonstration cells: {result['demonstration']['realized']}",
        f"deployment cells:    {result['deployment']['realized']}  -> return {result['return']:.4f}",
        f"regret: abstract {figure(r['abstract'])}, physical {figure(r['physical'])}, "
        f"expected over starts {figure(r['expected_over_starts'])};  KL {figure(result['kl'])}  "
        f"‖θ_GT − θ̂‖² {figure(result['theta_sq'])}  reward-map ℓ2 {figure(result['reward_l2'])}",
        f"statuses: {ok}/{len(result['statuses'])} plans ok",
    ]
    if result["physics"]:
        lines[-1] += f";  sim {result['sim_seconds']:.2f} s in {result['wall_seconds']:.2f} s wall"
    if result["stopped_early"]:
        lines.append(f"stopped early: {result['stopped_early']}")
    return "\n".join(lines)
