"""The best fixed plan: the third θ-blind reference of the score's floor, on finite games.

`random` and `prior` are not the best a robot can do without inferring θ. Where H adapts to what R
does, a plan that reads nothing (ChefWorld-trio: wait, add the third ingredient, wait, wait) can
earn most of the oracle's return, because every ingredient is in three of the four recipes and H
completes the dish around R's blind unit. So the floor also holds the best *fixed plan*, a sequence
of R's actions played whatever R observes, against the cell's human model: it is chosen on
validation episodes (never on the test ones it is then played on) by trying every plan, and played
as the robot `blind:A0,A1,...` (agents/finite.FixedPlanRobot) on the cell's own episodes.

The candidates are the products of the actions worth trying at each step: at a step where R's
action changes nothing in any state reachable then (the office's H rounds) only action 0, and
elsewhere the actions some reachable state's mask allows (envs/masks.py: ChefWorld's out-of-turn
moves never). A game with more than MAX_PLANS candidates, or a navigation game (whose plans are
moves on a grid of a hundred cells, and whose θ has mean 0), has no blind reference, nor has a cell
whose human model is an outside one (it would run in a sandbox for every candidate).
"""

from __future__ import annotations

import functools
import itertools

import numpy as np

from cirl_mujoco.agents import population
from cirl_mujoco.envs.masks import dead_states, robot_action_mask

MAX_PLANS = 512
CHOOSING_EPISODES = 32  # validation episodes each candidate is scored on
PREFIX = "blind:"


def plan_name(plan: tuple[int, ...]) -> str:
    return PREFIX + ",".join(str(a) for a in plan)


def candidate_plans(game) -> list[tuple[int, ...]] | None:
    """Every fixed plan worth trying (see the module docstring), or None past MAX_PLANS."""
    reachable = game.initial.sum(axis=1) > 0
    dead = dead_states(game)  # nothing R does there matters: no reward is reachable from them
    choices = []
    for _ in range(game.horizon):
        every = np.flatnonzero(reachable)
        states = np.flatnonzero(reachable & ~dead)
        if states.size == 0:
            choices.append((0,))
            reachable = _next_reachable(game, every)
            continue
        moves = game.transition[states]  # [s, a_H, a_R, s']
        rewards = game.reward[states]  # [s, a_H, a_R, θ]
        ignored = all(np.array_equal(moves[:, :, 0], moves[:, :, a])
                      and np.array_equal(rewards[:, :, 0], rewards[:, :, a]) for a in range(game.num_robot_actions))
        if ignored:
            choices.append((0,))
        else:
            allowed = np.zeros(game.num_robot_actions, dtype=bool)
            for s in states:
                allowed |= robot_action_mask(game, int(s))
            choices.append(tuple(int(a) for a in np.flatnonzero(allowed)))
        reachable = _next_reachable(game, every)
    if np.prod([len(c) for c in choices], dtype=float) > MAX_PLANS:
        return None
    return list(itertools.product(*choices))


def _next_reachable(game, states: np.ndarray) -> np.ndarray:
    """[S] bool: the states some joint action leads to from `states`."""
    return (game.transition[states] > 0).any(axis=(0, 1, 2))


@functools.lru_cache(maxsize=64)
def best_plan(task_name: str, config_json: str, human: str, beta) -> tuple[int, ...] | None:
    """The fixed plan with the largest mean return over CHOOSING_EPISODES validation episodes against
    `human` (the population: a member drawn per episode, as evaluate does), or None where the game
    has no blind reference. Ties go to the earliest candidate."""
    import json

    from cirl_mujoco.agents.registry import is_outside
    from cirl_mujoco.domains import registry
    from cirl_mujoco.envs.robot_env import RobotEnvironment

    overrides = json.loads(config_json)
    task = registry.load(task_name, seed=0, overrides=overrides or None)
    builtin = population.joined(human) is not None or population.member(task.family, human) is not None
    if task.family != "finite" or (not builtin and is_outside(human, "human model")):
        return None  # an outside human model would be sandboxed for every candidate: no blind reference
    plans = candidate_plans(task.game)
    if plans is None:
        return None
    # The validation episodes, each with its θ and its human as evaluate draws them, played abstractly.
    env = RobotEnvironment(task, human, physics=False, beta=beta, split="validation")
    totals = np.zeros(len(plans))
    for p, plan in enumerate(plans):
        env.reseed(0)
        for _ in range(CHOOSING_EPISODES):
            env.begin()
            session = env.session
            for action in plan:
                if session.done:
                    break
                session.step(action)
            totals[p] += session.trace.discounted_return
    return plans[int(np.argmax(totals))]
