"""The one loop that joins core and sim: decide -> execute -> observe -> update.

Data goes one way. The human model picks a_H on the abstract game; the task's physical world
executes it; the world's abstraction reads back the abstract state physics actually reached; R
updates its belief from that observation and plans (Theorem 2: the posterior-mean MDP); the world
executes R's actions. Nothing here imports mujoco or rerun: the world and the logger are passed in,
so the same loop runs against physics or against a purely abstract world.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from cirl_mujoco.core import acirl
from cirl_mujoco.core.belief import Belief
from cirl_mujoco.core.game import CIRLGame
from cirl_mujoco.core.humans import DecisionRuleHuman


@dataclass(frozen=True)
class Execution:
    """What the world reports after running one abstract action."""

    actor: str
    action: int
    status: str  # "ok" | "timeout" | "dropped" | "unstable"
    sim_time: float  # simulated time when the action finished
    physics_steps: int


class World(Protocol):
    """A task's executable world: runs abstract actions, reports the abstract state reached."""

    def execute(self, actor: str, action: int) -> Execution: ...

    def observe_state(self) -> int | None:
        """The abstract state physics is in, or None when it matches no abstract state."""


class EpisodeLog(Protocol):
    def belief(self, label: str, step: int, sim_time: float, belief: Belief) -> None: ...

    def decision(self, step: int, sim_time: float, text: str) -> None: ...

    def executed(self, execution: Execution) -> None: ...


@dataclass
class EpisodeTrace:
    theta_index: int
    states: list = field(default_factory=list)  # abstract states read back (None: unrecognised)
    human_action: int | None = None
    robot_actions: list = field(default_factory=list)
    executions: list = field(default_factory=list)
    belief_before: Belief | None = None
    belief_after: Belief | None = None
    stopped_early: str | None = None  # why the loop stopped before the horizon, if it did


def run_apprenticeship_episode(
    game: CIRLGame,
    human: DecisionRuleHuman,
    assumed_human: DecisionRuleHuman,
    theta_index: int,
    world: World,
    rng: np.random.Generator,
    log: EpisodeLog | None = None,
) -> EpisodeTrace:
    """One learning round by H, then deployment by R, as `acirl` defines the game.

    If physics ends up in a state the abstraction does not recognise (an item dropped outside a
    tray), R cannot interpret it: the episode stops there and says so in `stopped_early`, rather
    than pretending the intended state was reached.
    """
    trace = EpisodeTrace(theta_index=theta_index)
    s0 = world.observe_state()
    if s0 is None or game.initial[s0, theta_index] <= 0:
        raise RuntimeError(f"the physical scene does not start in a start state of the game (read {s0})")
    trace.states.append(s0)
    belief = Belief.from_probs(game.initial[s0])
    trace.belief_before = belief
    sim_time = 0.0
    if log:
        log.belief("before", 0, sim_time, belief)

    a_h = human.act(s0, theta_index, rng)
    trace.human_action = a_h
    if log:
        log.decision(0, sim_time, f"H ({human.name}) plays {game.human_action_names[a_h]}")
    execution = world.execute("human", a_h)
    trace.executions.append(execution)
    sim_time = execution.sim_time
    if log:
        log.executed(execution)
    state = world.observe_state()
    trace.states.append(state)
    if state is None:
        trace.stopped_early = "after the human's action physics matches no abstract state"
        return trace

    belief = belief.update_with_probs(acirl.state_likelihood(game, assumed_human.rule, s0, state))
    trace.belief_after = belief
    if log:
        log.belief("after", 1, sim_time, belief)
    plan = acirl.deployment_plan(game, belief)
    for t in range(1, game.horizon):
        a_r = int(plan[t - 1, state])
        trace.robot_actions.append(a_r)
        if log:
            log.decision(t, sim_time, f"R plays {game.robot_action_names[a_r]} (belief mean {_mean(game, belief)})")
        execution = world.execute("robot", a_r)
        trace.executions.append(execution)
        sim_time = execution.sim_time
        if log:
            log.executed(execution)
        state = world.observe_state()
        trace.states.append(state)
        if state is None:
            trace.stopped_early = f"after the robot's action at round {t} physics matches no abstract state"
            break
    return trace


def _mean(game: CIRLGame, belief: Belief) -> str:
    return np.array2string(np.asarray(belief.mean(game.theta_values)), precision=4)
