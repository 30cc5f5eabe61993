"""The office-supply game of the CIRL paper (docs/theory.md §6) as a finite `CIRLGame`, and its
several-round variant.

The paper's game: round 0, H makes two items and R's action is ignored; round 1, R makes 90 units
and H's action is ignored; then a sink with no reward. Since H's round-0 action fixes (p, q), the
five states are: start, one per H action, sink. Θ = [0, 1] is discretised into `resolution` evenly
spaced points with a uniform prior, and R(s, (p_a, q_a); θ) = θ·p_a + (1 − θ)·q_a, which is affine
in θ (exact switching points follow).

With `human_rounds` = n and `items` = m, H makes m items in each of n rounds before R makes its
units, so R must read several of H's moves. A state is what H has made so far ("H1,2": one
paperclip, two staples; with a pass, and how many rounds H passed); n = 1, m = 2 is the paper's game, state for
state. `human_pass` lets H make nothing in a round, and `robot_actions` replaces R's menu (the
paper's (0,90), (50,50), (90,0)). office-supplies-rounds-v1 is three rounds of one item with the
paper's menu: there (50,50) is R's best only while its posterior mean of θ lies in (0.444, 0.556),
and every model of H reads three one-item moves as a majority vote, so irl and bayes act alike.
office-supplies-rounds-v2 adds the pass and a menu of five sets, each R's best on a band of θ
(tasks/office-supplies-rounds-v2.toml): how far θ is from ½ matters, and a Boltzmann H's minority
moves and passes carry it (the spread of its action values is the best item's value, not the gap
between the two kinds), where an expert's moves do not.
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


def human_actions(items: int = 2, human_pass: bool = False) -> tuple[tuple[int, int], ...]:
    """H's actions when it makes `items` items: (paperclips, staples), paperclips ascending, then
    (0, 0), making nothing, where H may pass."""
    return tuple((p, items - p) for p in range(items + 1)) + (((0, 0),) if human_pass else ())


def tie_preference(items: int = 2, human_pass: bool = False) -> list[int]:
    """The most balanced action first, then by index (the paper's [1, 0, 2] for two items); a pass,
    which is never among H's best (it makes nothing), last."""
    actions = human_actions(items)
    order = sorted(range(len(actions)), key=lambda a: (abs(actions[a][0] - actions[a][1]), a))
    return order + ([len(actions)] if human_pass else [])


def after_human(a_h: int) -> int:
    """The round-1 state of the paper's game reached when H plays HUMAN_ACTIONS[a_h]."""
    return 1 + a_h


def human_states(human_rounds: int, items: int, human_pass: bool = False) -> list[tuple[int, int, int]]:
    """(round, H's paperclips so far, H's staples so far) of every state before the sink, in index
    order: by round, then paperclips ascending, then staples descending. Without a pass H has made
    round × items items, so the paperclips fix the state (the paper's order); with one, every round
    made `items` or nothing."""
    return [(r, p, q) for r in range(human_rounds + 1) for p in range(r * items + 1)
            for q in range(r * items - p, -1 if human_pass else r * items - p - 1, -1) if (p + q) % items == 0]


def state_name(r: int, p: int, q: int, items: int, human_pass: bool) -> str:
    """"start", or what H made: "H1,2" (one paperclip, two staples); where H may pass, the rounds it
    passed follow ("H1,0+1": a paperclip and a pass), so no two states share a name."""
    if r == 0:
        return "start"
    return f"H{p},{q}" + (f"+{r - (p + q) // items}" if human_pass else "")


def check_robot_actions(robot_actions) -> tuple[tuple[int, int], ...]:
    """R's menu as a tuple of distinct (paperclips, staples) pairs of non-negative integers, at least
    two; anything else is a SpecError."""
    def pair(a) -> bool:
        return (isinstance(a, (list, tuple)) and len(a) == 2
                and all(isinstance(u, (int, np.integer)) and not isinstance(u, bool) and u >= 0 for u in a))

    if not isinstance(robot_actions, (list, tuple)) or len(robot_actions) < 2 or not all(map(pair, robot_actions)):
        raise SpecError("R's menu (game.robot_actions) must be at least two [paperclips, staples] pairs of "
                        f"non-negative integers, got {robot_actions!r}")
    menu = tuple((int(p), int(q)) for p, q in robot_actions)
    if len(set(menu)) != len(menu):
        raise SpecError(f"R's menu (game.robot_actions) must be distinct, got {robot_actions!r}")
    return menu


def office_supply_game(resolution: int = 1001, human_rounds: int = 1, items: int = 2,
                       robot_actions=ROBOT_ACTIONS, human_pass: bool = False) -> CIRLGame:
    if isinstance(resolution, bool) or not isinstance(resolution, (int, np.integer)) or resolution < 2:
        raise SpecError(f"theta resolution must be an integer ≥ 2, got {resolution!r}")
    if not 1 <= human_rounds <= MAX_HUMAN_ROUNDS or not 1 <= items <= MAX_ITEMS:
        raise SpecError(f"human_rounds must be in [1, {MAX_HUMAN_ROUNDS}] and items in [1, {MAX_ITEMS}], "
                        f"got {human_rounds} and {items}")
    menu = check_robot_actions(robot_actions)
    theta = np.linspace(0.0, 1.0, int(resolution))
    h_actions = human_actions(items, bool(human_pass))
    states = human_states(human_rounds, items, bool(human_pass))
    index = {rpq: i for i, rpq in enumerate(states)}
    sink = len(states)
    n_s, n_h, n_r = sink + 1, len(h_actions), len(menu)
    T = np.zeros((n_s, n_h, n_r, n_s))
    R = np.zeros((n_s, n_h, n_r, theta.size))
    for s, (r, c, d) in enumerate(states):
        if r < human_rounds:  # H's round: R's action is ignored
            for a_h, (p, q) in enumerate(h_actions):
                T[s, a_h, :, index[(r + 1, c + p, d + q)]] = 1.0
                R[s, a_h, :, :] = theta * p + (1 - theta) * q
        else:  # R's round: H's action is ignored
            T[s, :, :, sink] = 1.0
            for a_r, (p, q) in enumerate(menu):
                R[s, :, a_r, :] = theta * p + (1 - theta) * q
    T[sink, :, :, sink] = 1.0
    P0 = np.zeros((n_s, theta.size))
    P0[START] = 1.0 / theta.size
    names = [state_name(r, c, d, items, bool(human_pass)) for r, c, d in states]
    return CIRLGame(
        transition=T,
        reward=R,
        initial=P0,
        discount=1.0,
        horizon=human_rounds + 1,
        theta_values=theta,
        state_names=[*names, "sink"],
        human_action_names=[f"{p},{q}" for p, q in h_actions],
        robot_action_names=[f"{p},{q}" for p, q in menu],
    )


def theta_index(game: CIRLGame, theta: float) -> int:
    """The grid point nearest θ; θ outside [0, 1] is an error."""
    if not 0.0 <= theta <= 1.0:
        raise SpecError(f"theta must lie in [0, 1], got {theta}")
    return int(np.argmin(np.abs(game.theta_values - theta)))


def reward_of_counts(theta: float, paperclips: float, staples: float) -> float:
    return theta * paperclips + (1.0 - theta) * staples
