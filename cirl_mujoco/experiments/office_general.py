"""The office-supply game solved as a general CIRL game, against the ACIRL pairs (docs/theory.md §6).

The generalized solver optimises over every joint policy pair; the ACIRL tools give particular pairs:
(π_E, br(π_E)), classic IRL, and (br(br(π_E)), its robot best response). The optimum bounds both
from above, and how close br∘br comes to it says how much one round of best responses recovers.
"""

from __future__ import annotations

import numpy as np

from cirl_mujoco.core import Belief, acirl, solve
from cirl_mujoco.domains.office.game import (
    EXPERT_TIE_PREFERENCE,
    HUMAN_ACTIONS,
    ROBOT_ACTIONS,
    START,
    after_human,
    office_supply_game,
)


def compare(resolution: int = 101) -> dict:
    """Values of the optimal pair, (br(br(π_E)), br) and (π_E, br(π_E)) on a Θ grid of `resolution`."""
    game = office_supply_game(resolution)
    optimal = solve(game, "generalized")
    expert, irl_robot, human_br = acirl.best_response_chain(game, EXPERT_TIE_PREFERENCE)
    br_robot = acirl.robot_best_response(game, human_br)

    prior = Belief.from_probs(game.initial[START])
    rule = np.zeros((game.num_states, game.num_theta, game.num_human_actions))
    rule[:, :, 0] = 1.0
    rule[START] = [optimal.policy.human_distribution(0, START, prior, k) for k in range(game.num_theta)]
    replies = {}
    for a_h, (p, q) in enumerate(HUMAN_ACTIONS):
        if rule[START, :, a_h].any():
            seen = optimal.policy.update_belief(0, START, prior, a_h)
            replies[f"{p},{q}"] = list(ROBOT_ACTIONS[optimal.policy.robot_action(1, after_human(a_h), seen)])
    return {
        "theta_resolution": resolution,
        "optimal_value": optimal.value,
        "optimal_seconds": optimal.stats["seconds"],
        "br_br_pair_value": acirl.pair_value(game, human_br, br_robot),
        "expert_pair_value": acirl.pair_value(game, expert, irl_robot),
        "optimal_human_rule": [
            {"action": list(HUMAN_ACTIONS[iv.action]), "theta_from": iv.theta_from, "theta_to": iv.theta_to}
            for iv in acirl.rule_intervals(game, rule, START)
        ],
        "optimal_robot_replies": replies,
    }


def format_table(result: dict) -> str:
    lines = [
        f"Office-supply game as a general CIRL game (Θ grid of {result['theta_resolution']} points):",
        f"  optimal pair (generalized solver)   {result['optimal_value']:.9f}"
        f"  ({result['optimal_seconds']:.3f} s)",
        f"  (br(br(π_E)), its robot br)          {result['br_br_pair_value']:.9f}",
        f"  (π_E, br(π_E)), classic IRL          {result['expert_pair_value']:.9f}",
        "  optimal human's first move:",
    ]
    for row in result["optimal_human_rule"]:
        p, q = row["action"]
        lines.append(f"    θ in [{row['theta_from']:.6f}, {row['theta_to']:.6f}]  ->  H makes ({p}, {q})")
    for seen, (p, q) in result["optimal_robot_replies"].items():
        lines.append(f"    R sees ({seen})  ->  R makes ({p}, {q})")
    return "\n".join(lines)
