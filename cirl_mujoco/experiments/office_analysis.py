"""The office-supply analysis of the CIRL paper (docs/theory.md §6), derived from the game definition.

Nothing here is typed in: R's reply to the expert, H's best response to that reply (with its
switching points) and the Theorem 2 deployment example all come from the ACIRL tools applied to
`office_supply_game`.
"""

from __future__ import annotations

import numpy as np

from cirl_mujoco.core import acirl
from cirl_mujoco.domains.office.game import (
    EXPERT_TIE_PREFERENCE,
    HUMAN_ACTIONS,
    ROBOT_ACTIONS,
    START,
    after_human,
    office_supply_game,
)

# The Theorem 2 example's human: (0,2) for θ < 1/3, (1,1) for 1/3 ≤ θ ≤ 2/3, (2,0) otherwise.
DEPLOYMENT_EXAMPLE_CUTS = (1.0 / 3.0, 2.0 / 3.0)


def _robot_reply(robot: acirl.RobotPolicy, a_h: int) -> list[int]:
    return list(ROBOT_ACTIONS[robot.action(START, a_h, t=1, s=after_human(a_h))])


def threshold_rule(game, cuts: tuple[float, float]) -> np.ndarray:
    """The decision rule playing (0,2) below cuts[0], (1,1) on [cuts[0], cuts[1]], (2,0) above."""
    theta = game.theta_values
    choice = np.where(theta < cuts[0], 0, np.where(theta <= cuts[1], 1, 2))
    rule = np.zeros((game.num_states, game.num_theta, game.num_human_actions))
    rule[:, :, 0] = 1.0
    rule[START] = np.eye(game.num_human_actions)[choice]
    return rule


def analyse(resolution: int = 1001) -> dict:
    game = office_supply_game(resolution)
    expert, robot, human_br = acirl.best_response_chain(game, EXPERT_TIE_PREFERENCE)
    q_human = acirl.human_action_values(game, robot)[START]
    intervals = acirl.rule_intervals(game, human_br, START, values=q_human)

    example_rule = threshold_rule(game, DEPLOYMENT_EXAMPLE_CUTS)
    observed = HUMAN_ACTIONS.index((0, 2))
    example_robot = acirl.robot_best_response(game, example_rule)
    example_belief = example_robot.beliefs[(START, observed)]
    return {
        "robot_response_to_expert": {
            f"{p},{q}": _robot_reply(robot, a_h) for a_h, (p, q) in enumerate(HUMAN_ACTIONS)
        },
        "human_response_to_that_robot": [
            {"action": list(HUMAN_ACTIONS[iv.action]), "theta_from": iv.theta_from, "theta_to": iv.theta_to}
            for iv in intervals
        ],
        "differs_from_expert": bool(np.any(human_br[START].argmax(-1) != expert[START].argmax(-1))),
        "deployment_example": {
            "observed": list(HUMAN_ACTIONS[observed]),
            "posterior_mean": example_belief.mean(game.theta_values),
            "robot_action": _robot_reply(example_robot, observed),
        },
        "theta_resolution": resolution,
    }


def format_table(result: dict) -> str:
    lines = ["R's best response to the expert human, br(π_E):"]
    for obs, act in result["robot_response_to_expert"].items():
        lines.append(f"  sees H make ({obs})  ->  R makes ({act[0]}, {act[1]})")
    lines.append("H's best response to that robot, br(br(π_E)):")
    for row in result["human_response_to_that_robot"]:
        p, q = row["action"]
        lines.append(f"  θ in [{row['theta_from']:.6f}, {row['theta_to']:.6f}]  ->  H makes ({p}, {q})")
    lines.append(f"  differs from the expert π_E: {result['differs_from_expert']}")
    ex = result["deployment_example"]
    lines.append(
        f"Theorem 2 example: R sees {tuple(ex['observed'])}, posterior mean θ = {ex['posterior_mean']:.6f},"
        f" R makes {tuple(ex['robot_action'])}"
    )
    lines.append(f"Θ resolution: {result['theta_resolution']} points")
    return "\n".join(lines)
