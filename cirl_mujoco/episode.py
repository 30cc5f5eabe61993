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
    state, sim_time = _execute_and_observe(world, "human", a_h, trace, log)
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
        state, sim_time = _execute_and_observe(world, "robot", a_r, trace, log)
        if state is None:
            trace.stopped_early = f"after the robot's action at round {t} physics matches no abstract state"
            break
    return trace


def _execute_and_observe(world: World, actor: str, action: int, trace: EpisodeTrace, log) -> tuple[int | None, float]:
    """Run one abstract action in the world and read back the abstract state it reached."""
    execution = world.execute(actor, action)
    trace.executions.append(execution)
    if log:
        log.executed(execution)
    state = world.observe_state()
    trace.states.append(state)
    return state, execution.sim_time


def _mean(game: CIRLGame, belief: Belief) -> str:
    return np.array2string(np.asarray(belief.mean(game.theta_values)), precision=4)


@dataclass(frozen=True)
class JointOutcome:
    """A general CIRL step as physics played it: the plans run, the abstract state read back, and
    H's action as R saw it in the world (None for either: physics matches nothing abstract)."""

    executions: list
    state: int | None
    human_action: int | None


class JointWorld(Protocol):
    """A world where both players act every step (general CIRL, e.g. ChefWorld)."""

    def step(self, human_action: int, robot_action: int) -> JointOutcome: ...

    def observe_state(self) -> int | None: ...


@dataclass
class CIRLTrace:
    theta_index: int
    states: list = field(default_factory=list)
    human_actions: list = field(default_factory=list)  # as chosen by H
    observed_human_actions: list = field(default_factory=list)  # as R saw them in physics
    robot_actions: list = field(default_factory=list)
    rewards: list = field(default_factory=list)  # R(s_t, observed a_H, a_R; θ) with s_t read from physics
    beliefs: list = field(default_factory=list)  # R's belief before each step, and after the last
    executions: list = field(default_factory=list)
    stopped_early: str | None = None

    def discounted_return(self, discount: float) -> float:
        return float(sum(r * discount**t for t, r in enumerate(self.rewards)))


def run_cirl_episode(
    game: CIRLGame,
    policy,
    theta_index: int,
    world: JointWorld,
    rng: np.random.Generator,
    log: EpisodeLog | None = None,
) -> CIRLTrace:
    """A general CIRL game played with a solved policy (core.solvers result's `.policy`).

    Each step R acts on (t, s, b) and H, knowing θ, draws its action from π_H(· | t, s, b, θ); the
    world executes both; R updates b with the human action it observed in the world, and the step's
    reward is the game's reward for the state physics was in and the actions physics shows.
    """
    trace = CIRLTrace(theta_index=theta_index)
    state = world.observe_state()
    if state is None or game.initial[state, theta_index] <= 0:
        raise RuntimeError(f"the physical scene does not start in a start state of the game (read {state})")
    belief = Belief.from_probs(game.initial[state])
    trace.states.append(state)
    trace.beliefs.append(belief)
    sim_time = 0.0
    if log:
        log.belief("current", 0, sim_time, belief)
    for t in range(game.horizon):
        a_r = policy.robot_action(t, state, belief)
        probs = policy.human_distribution(t, state, belief, theta_index)
        a_h = int(np.argmax(probs)) if probs.max() == 1.0 else int(rng.choice(probs.size, p=probs))
        trace.human_actions.append(a_h)
        trace.robot_actions.append(a_r)
        if log:
            log.decision(t, sim_time, f"t={t} {game.state_names[state]}: H plays "
                         f"{game.human_action_names[a_h]}, R plays {game.robot_action_names[a_r]}")
        outcome = world.step(a_h, a_r)
        trace.executions.extend(outcome.executions)
        sim_time = outcome.executions[-1].sim_time
        if log:
            for execution in outcome.executions:
                log.executed(execution)
        trace.observed_human_actions.append(outcome.human_action)
        if outcome.state is None or outcome.human_action is None:
            trace.stopped_early = f"after step {t} physics matches no abstract state or human action"
            break
        trace.rewards.append(float(game.reward[state, outcome.human_action, a_r, theta_index]))
        belief = policy.update_belief(t, state, belief, outcome.human_action)
        state = outcome.state
        trace.states.append(state)
        trace.beliefs.append(belief)
        if log:
            log.belief("current", t + 1, sim_time, belief)
    return trace
