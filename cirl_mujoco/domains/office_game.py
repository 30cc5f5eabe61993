"""The office-supply game of the CIRL paper (docs/theory.md §6) as a finite `CIRLGame`.

State (p, q, t): H's paperclips and staples and the round. Round 0: H makes two items and R's action
is ignored; round 1: R makes 90 units and H's action is ignored; round 2: a sink with no reward.
Since H's round-0 action fixes (p, q), the five states are: start, one per H action, sink.
Θ = [0, 1] is discretised into `resolution` evenly spaced points with a uniform prior, and
R(s, (p_a, q_a); θ) = θ·p_a + (1 − θ)·q_a, which is affine in θ (exact switching points follow).
"""

from __future__ import annotations

import numpy as np

from cirl_mujoco.core.game import CIRLGame
from cirl_mujoco.errors import SpecError

HUMAN_ACTIONS = ((0, 2), (1, 1), (2, 0))
ROBOT_ACTIONS = ((0, 90), (50, 50), (90, 0))
# π_E at θ = 0.5, where all three human actions tie, plays (1, 1) (docs/theory.md §6): ties go to the
# balanced action first.
EXPERT_TIE_PREFERENCE = [1, 0, 2]
START, SINK = 0, 4


def after_human(a_h: int) -> int:
    """The round-1 state reached when H plays HUMAN_ACTIONS[a_h]."""
    return 1 + a_h


def office_supply_game(resolution: int = 1001) -> CIRLGame:
    if isinstance(resolution, bool) or not isinstance(resolution, (int, np.integer)) or resolution < 2:
        raise SpecError(f"theta resolution must be an integer ≥ 2, got {resolution!r}")
    theta = np.linspace(0.0, 1.0, int(resolution))
    n_s, n_h, n_r = 5, len(HUMAN_ACTIONS), len(ROBOT_ACTIONS)
    T = np.zeros((n_s, n_h, n_r, n_s))
    R = np.zeros((n_s, n_h, n_r, theta.size))
    for a_h, (p, q) in enumerate(HUMAN_ACTIONS):
        T[START, a_h, :, after_human(a_h)] = 1.0
        R[START, a_h, :, :] = theta * p + (1 - theta) * q
    for s in (1, 2, 3):
        T[s, :, :, SINK] = 1.0
        for a_r, (p, q) in enumerate(ROBOT_ACTIONS):
            R[s, :, a_r, :] = theta * p + (1 - theta) * q
    T[SINK, :, :, SINK] = 1.0
    P0 = np.zeros((n_s, theta.size))
    P0[START] = 1.0 / theta.size
    return CIRLGame(
        transition=T,
        reward=R,
        initial=P0,
        discount=1.0,
        horizon=2,
        theta_values=theta,
        state_names=["start"] + [f"H{p},{q}" for p, q in HUMAN_ACTIONS] + ["sink"],
        human_action_names=[f"{p},{q}" for p, q in HUMAN_ACTIONS],
        robot_action_names=[f"{p},{q}" for p, q in ROBOT_ACTIONS],
    )


def theta_index(game: CIRLGame, theta: float) -> int:
    """The grid point nearest θ; θ outside [0, 1] is an error."""
    if not 0.0 <= theta <= 1.0:
        raise SpecError(f"theta must lie in [0, 1], got {theta}")
    return int(np.argmin(np.abs(game.theta_values - theta)))


def reward_of_counts(theta: float, paperclips: float, staples: float) -> float:
    return theta * paperclips + (1.0 - theta) * staples
