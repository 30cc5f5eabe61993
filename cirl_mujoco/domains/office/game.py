"""The office-supply game of the CIRL paper (docs/theory.md §6) as a finite `CIRLGame`, and its
several-round variant.

The paper's game: round 0, H makes two items and R's action is ignored; round 1, R makes 90 units
and H's action is ignored; then a sink with no reward. Since H's round-0 action fixes (p, q), the
five states are: start, one per H action, sink. Θ = [0, 1] is discretised into `resolution` evenly
spaced points with a uniform prior, and R(s, (p_a, q_a); θ) = θ·p_a + (1 − θ)·q_a, which is affine
in θ (exact switching points follow).

With `human_rounds` = n and `items` = m, H makes m items in each of n rounds before R makes its 90
units, so R must read several of H's moves (office-supplies-rounds: three rounds of one item). A
state is H's paperclips and staples so far ("H1,2": one paperclip, two staples), which the round
follows from; n = 1, m = 2 is the paper's game, state for state. R's decision depends on how sure
it is, not only on which way θ leans: (50,50) is worth more than 90 units of one kind while the
posterior mean of θ lies in (0.444, 0.556), so a robot that reads a noisy H's 2-to-1 as a lean and
one that reads it as noise act differently.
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
MAX_HUMAN_ROUNDS, MAX_ITEMS = 4, 3  # H's stock in the scene: rounds × items tokens of each kind


def human_actions(items: int = 2) -> tuple[tuple[int, int], ...]:
    """H's actions when it makes `items` items: (paperclips, staples), paperclips ascending."""
    return tuple((p, items - p) for p in range(items + 1))


def tie_preference(items: int = 2) -> list[int]:
    """The most balanced action first, then by index (the paper's [1, 0, 2] for two items)."""
    actions = human_actions(items)
    return sorted(range(len(actions)), key=lambda a: (abs(actions[a][0] - actions[a][1]), a))


def after_human(a_h: int) -> int:
    """The round-1 state of the paper's game reached when H plays HUMAN_ACTIONS[a_h]."""
    return 1 + a_h


def human_states(human_rounds: int, items: int) -> list[tuple[int, int]]:
    """(round, H's paperclips so far) of every state before the sink, in index order."""
    return [(r, c) for r in range(human_rounds + 1) for c in range(r * items + 1)]


def office_supply_game(resolution: int = 1001, human_rounds: int = 1, items: int = 2) -> CIRLGame:
    if isinstance(resolution, bool) or not isinstance(resolution, (int, np.integer)) or resolution < 2:
        raise SpecError(f"theta resolution must be an integer ≥ 2, got {resolution!r}")
    if not 1 <= human_rounds <= MAX_HUMAN_ROUNDS or not 1 <= items <= MAX_ITEMS:
        raise SpecError(f"human_rounds must be in [1, {MAX_HUMAN_ROUNDS}] and items in [1, {MAX_ITEMS}], "
                        f"got {human_rounds} and {items}")
    theta = np.linspace(0.0, 1.0, int(resolution))
    h_actions = human_actions(items)
    states = human_states(human_rounds, items)
    index = {rc: i for i, rc in enumerate(states)}
    sink = len(states)
    n_s, n_h, n_r = sink + 1, len(h_actions), len(ROBOT_ACTIONS)
    T = np.zeros((n_s, n_h, n_r, n_s))
    R = np.zeros((n_s, n_h, n_r, theta.size))
    for s, (r, c) in enumerate(states):
        if r < human_rounds:  # H's round: R's action is ignored
            for a_h, (p, q) in enumerate(h_actions):
                T[s, a_h, :, index[(r + 1, c + p)]] = 1.0
                R[s, a_h, :, :] = theta * p + (1 - theta) * q
        else:  # R's round: H's action is ignored
            T[s, :, :, sink] = 1.0
            for a_r, (p, q) in enumerate(ROBOT_ACTIONS):
                R[s, :, a_r, :] = theta * p + (1 - theta) * q
    T[sink, :, :, sink] = 1.0
    P0 = np.zeros((n_s, theta.size))
    P0[START] = 1.0 / theta.size
    names = ["start" if r == 0 else f"H{c},{r * items - c}" for r, c in states]
    return CIRLGame(
        transition=T,
        reward=R,
        initial=P0,
        discount=1.0,
        horizon=human_rounds + 1,
        theta_values=theta,
        state_names=[*names, "sink"],
        human_action_names=[f"{p},{q}" for p, q in h_actions],
        robot_action_names=[f"{p},{q}" for p, q in ROBOT_ACTIONS],
    )


def theta_index(game: CIRLGame, theta: float) -> int:
    """The grid point nearest θ; θ outside [0, 1] is an error."""
    if not 0.0 <= theta <= 1.0:
        raise SpecError(f"theta must lie in [0, 1], got {theta}")
    return int(np.argmin(np.abs(game.theta_values - theta)))


def reward_of_counts(theta: float, paperclips: float, staples: float) -> float:
    return theta * paperclips + (1.0 - theta) * staples
