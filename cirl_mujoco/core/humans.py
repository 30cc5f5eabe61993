"""Human models for apprenticeship games, as the episode loop uses them.

A human model does two jobs: H uses it to choose a_H knowing θ, and R uses (its assumption of) it
to turn an observed a_H into a likelihood over Θ. Both come from one decision rule rule[s, θ, a_H],
so what R assumes and what H does can only differ when the experiment says they do (the `irl`
robot assumes an expert whatever H really is; the `aware` robot assumes the model in use).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cirl_mujoco.core import acirl
from cirl_mujoco.core.game import CIRLGame
from cirl_mujoco.errors import UnknownNameError


@dataclass(frozen=True)
class DecisionRuleHuman:
    """H playing a fixed decision rule; `name` says which one (e.g. "expert")."""

    name: str
    rule: np.ndarray  # [s, θ, a_H]

    def act(self, state: int, theta_index: int, rng: np.random.Generator) -> int:
        probs = self.rule[state, theta_index]
        if np.count_nonzero(probs) == 1:
            return int(np.argmax(probs))
        return int(rng.choice(probs.size, p=probs))

    def likelihood(self, state: int, human_action: int) -> np.ndarray:
        """P(a_H | s, θ) for every θ: what R multiplies its belief by."""
        return self.rule[state, :, human_action]


HUMAN_MODELS = ("expert", "best-response")


def make_human(game: CIRLGame, name: str, tie_preference: list[int] | None = None) -> DecisionRuleHuman:
    """The named human model on `game`.

    expert         π_E, demonstration by expert
    best-response  br(br(π_E)): H's best response to the robot that best-responds to π_E
    """
    if name == "expert":
        return DecisionRuleHuman("expert", acirl.expert_rule(game, tie_preference))
    if name == "best-response":
        return DecisionRuleHuman("best-response", acirl.best_response_chain(game, tie_preference)[2])
    raise UnknownNameError(f"unknown human model '{name}' (known: {', '.join(HUMAN_MODELS)})")


ROBOT_POLICIES = ("irl", "aware")


def make_robot(game: CIRLGame, name: str, human: DecisionRuleHuman, tie_preference=None):
    """R's policy and the human model it assumes when updating its belief.

    irl    R best-responds to an expert human (classic IRL), whatever H actually is
    aware  R best-responds to the human model actually in use
    """
    if name == "irl":
        assumed = make_human(game, "expert", tie_preference)
    elif name == "aware":
        assumed = human
    else:
        raise UnknownNameError(f"unknown robot policy '{name}' (known: {', '.join(ROBOT_POLICIES)})")
    return acirl.robot_best_response(game, assumed.rule), assumed
