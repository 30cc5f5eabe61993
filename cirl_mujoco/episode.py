"""The one loop that joins agents and worlds: decide -> execute -> observe -> update.

Data goes one way. At each step of a game (a finite CIRLGame, or a view with the same stepping
attributes, `SteppedGame`, such as goal reaching's NavigationView) the robot acts on what it
observed, the human model (which knows θ) acts on the same observation, the world executes both (in
physics, or on the abstract game) and reports the abstract state it reached, what it showed of H's
action and the reward it paid; the next observation is built from that report alone. Nothing here
imports mujoco or rerun: the world and the logger are passed in, so the same loop runs against
physics or against an abstract world.
"""

from __future__ import annotations

import functools
import reprlib
import time
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from cirl_mujoco.agents.protocol import Human, Observation, Robot, is_action_index
from cirl_mujoco.core.game import CIRLGame
from cirl_mujoco.errors import AgentFault


class SteppedGame(Protocol):
    """What the loop needs of a game: its horizon and discount, how many actions each player has,
    and names for states and actions (for logs and results). CIRLGame has them; so does every view
    of a task's episode that steps through a Session."""

    horizon: int
    discount: float
    num_human_actions: int
    num_robot_actions: int
    state_names: tuple[str, ...]
    human_action_names: tuple[str, ...]
    robot_action_names: tuple[str, ...]


@dataclass(frozen=True)
class Execution:
    """What the world reports after running one plan: who ran it, for which abstract action (None
    for a plan that is no action of the game, such as the arm put at a phase's start cell), how it
    went (executor status, or "ok" on the abstraction), when it ended, how many physics steps it
    took, why it failed (empty when ok), and its effect: how each count the world reads back (tray
    counts, the pot's contents) changed during the plan (non-zero changes only; None where
    nothing is read back, on the abstraction)."""

    actor: str
    action: int | None
    status: str
    sim_time: float
    physics_steps: int
    detail: str = ""
    effect: dict | None = None


@dataclass(frozen=True)
class StepOutcome:
    """A joint step as the world played it. state: the abstract state read back; exact: whether
    physics matched it exactly (False: the nearest abstract state, for R to act in); human_action:
    H's action as the world showed it (None: the change matches no human action); reward: H's
    reward as the world paid it; stop: why the episode cannot go on (physics blew up), else None."""

    state: int | None
    human_action: int | None
    reward: float
    executions: list[Execution]
    stop: str | None = None
    exact: bool = True


class World(Protocol):
    """A task's executable world for one episode with a fixed θ."""

    def start(self) -> int | None:
        """The abstract state the world starts in (read back)."""

    def step(self, human_action: int, robot_action: int) -> StepOutcome: ...


class EpisodeLog(Protocol):
    """Where the loop reports each decision and execution; a log with a `belief(label, step,
    sim_time, belief)` method also gets the belief of a robot that exposes one (a finite Θ's)."""

    def decision(self, step: int, sim_time: float, text: str) -> None: ...

    def executed(self, execution: Execution) -> None: ...


@dataclass
class EpisodeTrace:
    """One episode: θ as the task names it (an index into a finite Θ, or goal reaching's θ vector);
    per step the state R acted in, both actions, what R saw of H, whether the state read back after
    the step matched physics exactly, the reward and (for a robot that exposes one) R's belief when
    it acted; the executions in order; the discounted return; and why it stopped early, if it did.
    For the play record (play/record.py) also: what H's hand carried out (a fumble differs from the
    choice), how many executions each step made, the wall-clock time (seconds since the epoch) the
    episode started and each step's actions were all in, and the state read back after the last
    step."""

    theta: object
    states: list = field(default_factory=list)
    human_actions: list = field(default_factory=list)
    robot_actions: list = field(default_factory=list)
    observed_human_actions: list = field(default_factory=list)
    exact_states: list = field(default_factory=list)
    rewards: list = field(default_factory=list)
    executions: list = field(default_factory=list)
    beliefs: list = field(default_factory=list)
    stopped_early: str | None = None
    discount: float = 1.0
    executed_human_actions: list = field(default_factory=list)
    execution_counts: list = field(default_factory=list)
    started_at: float | None = None
    wall_times: list = field(default_factory=list)
    final_state: int | None = None

    @property
    def discounted_return(self) -> float:
        return discounted_return(self.rewards, self.discount)

    def named_steps(self, game: SteppedGame) -> list[dict]:
        """Each step as results report it: the state R acted in, both actions and what R saw of H's,
        by the game's names, and whether the state read back after the step was exact."""
        names_h, names_r = game.human_action_names, game.robot_action_names
        return [
            {"t": t, "state": None if s is None else game.state_names[s], "human": names_h[h], "robot": names_r[r],
             "observed_human": None if o is None else names_h[o], "exact": e}
            for t, (s, h, r, o, e) in enumerate(zip(self.states, self.human_actions, self.robot_actions,
                                                    self.observed_human_actions, self.exact_states, strict=False))
        ]


class Session:
    """One episode stepped from outside: the world and the human model inside, R's actions in.

    `start()` gives R's first observation; each `step(a_R)` lets the human model act on the same
    observation R acted on, has the world execute both, and returns R's next observation, the reward
    the world paid and whether the episode is over (the horizon, or physics that cannot go on).
    `run_episode` drives it with a robot object; the environments (cirl_mujoco.envs) hand it to
    whatever calls their step.
    """

    def __init__(self, game: SteppedGame, world: World, human: Human | None, theta, log: EpisodeLog | None = None,
                 robot_label: str = "robot"):
        self.game, self.world, self.human, self.log = game, world, human, log
        self.robot_label = robot_label
        self.human_label = agent_label(human, "human model")
        self.trace = EpisodeTrace(theta=theta, discount=game.discount)
        self.observation: Observation | None = None
        self.done = False
        self.sim_time = 0.0

    def start(self) -> Observation:
        self.trace.started_at = time.time()
        self.observation = Observation(t=0, state=self.world.start(), human_action=None, robot_action=None)
        return self.observation

    def step(self, robot_action: int, human_action: int | None = None) -> tuple[Observation, float, bool]:
        """One joint step; `human_action` plays H's action given from outside (the two-agent view)
        instead of asking the session's human model."""
        if self.observation is None or self.done:
            raise RuntimeError("the episode is over (or not started): start a new one first")
        game, trace, log, observation = self.game, self.trace, self.log, self.observation
        t = observation.t
        a_r = checked_action(robot_action, game.num_robot_actions, self.robot_label, t)
        a_h = checked_action(self.human.act(observation) if human_action is None else human_action,
                             game.num_human_actions, self.human_label, t)
        trace.wall_times.append(time.time())
        trace.states.append(observation.state)
        trace.human_actions.append(a_h)
        trace.robot_actions.append(a_r)
        if log:
            where = "no abstract state" if observation.state is None else game.state_names[observation.state]
            log.decision(t, self.sim_time, f"t={t} {where}: H plays {game.human_action_names[a_h]}, "
                                           f"R plays {game.robot_action_names[a_r]}")
        # A human model whose hand can fumble (agents/imperfect.FumblingHuman) says what it carried out.
        slip = getattr(self.human, "slip", None) if human_action is None else None
        executed = a_h if slip is None else slip(a_h)
        if log and executed != a_h:
            log.decision(t, self.sim_time, f"t={t}: H's hand fumbles and carries out "
                                           f"{game.human_action_names[executed]}")
        outcome = self.world.step(executed, a_r)
        trace.executed_human_actions.append(executed)
        trace.execution_counts.append(len(outcome.executions))
        trace.final_state = outcome.state
        trace.executions.extend(outcome.executions)
        if outcome.executions:
            self.sim_time = outcome.executions[-1].sim_time
        if log:
            for execution in outcome.executions:
                log.executed(execution)
        trace.observed_human_actions.append(outcome.human_action)
        trace.exact_states.append(outcome.exact)
        trace.rewards.append(float(outcome.reward))
        if outcome.stop:
            trace.stopped_early = f"after step {t}: {outcome.stop}"
        self.done = outcome.stop is not None or t + 1 >= game.horizon
        self.observation = Observation(t=t + 1, state=outcome.state, human_action=outcome.human_action,
                                       robot_action=a_r)
        return self.observation, float(outcome.reward), self.done


def discounted_return(rewards, discount: float) -> float:
    """Σ_t γᵗ r_t, summed in step order (every reader of a return computes it so, bit for bit)."""
    return float(sum(r * discount**t for t, r in enumerate(rewards)))


def run_episode(
    game: SteppedGame,
    world: World,
    robot: Robot,
    human: Human,
    theta,
    log: EpisodeLog | None = None,
) -> EpisodeTrace:
    """Play the game's horizon in `world` with agents already reset for this episode."""
    session = Session(game, world, human, theta, log, agent_label(robot, "robot"))
    observation = session.start()
    while not session.done:
        a_r = robot.act(observation)
        belief = getattr(robot, "belief", None)
        if belief is not None:
            session.trace.beliefs.append(belief.probs.tolist())
            if hasattr(log, "belief"):
                log.belief("current", observation.t, session.sim_time, belief)
        observation, _, _ = session.step(a_r)
    return session.trace


def agent_label(agent, kind: str) -> str:
    """How faults name an agent: a sandboxed one's label ("robot 'module:attr'"), else its kind."""
    return getattr(agent, "label", None) or kind


def checked_action(value, count: int, agent: str, t: int) -> int:
    """`value` as an action index, or the agent's fault: an integer (numpy's too, never a bool) in
    0..count-1. A float is not truncated, None or a string not taken for 0."""
    if is_action_index(value) and 0 <= value < count:
        return int(value)
    what = f"{type(value).__name__} {reprlib.repr(value)}"
    raise AgentFault(agent, t, f"returned {what}, not an action in 0..{count - 1}")


class AbstractWorld:
    """A finite CIRLGame itself as a world: transitions drawn from T with a seeded stream, H's action
    seen as chosen, rewards from R. What physics is measured against.

    Where a transition (or the start) is certain, nothing is drawn: the stream is made on the first
    uncertain one, so the games of the benchmark, whose moves are all certain, step without it."""

    def __init__(self, game: CIRLGame, theta_index: int, seed: int):
        self.game, self.theta, self.seed = game, theta_index, seed
        self._rng = None
        self.state: int | None = None

    @property
    def rng(self) -> np.random.Generator:
        if self._rng is None:
            self._rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(0x57,)))
        return self._rng

    def start(self) -> int:
        certain = _certain_starts(self.game)[self.theta]
        if certain >= 0:
            self.state = int(certain)
        else:
            column = self.game.initial[:, self.theta]
            self.state = int(self.rng.choice(column.size, p=column / column.sum()))
        return self.state

    def step(self, human_action: int, robot_action: int) -> StepOutcome:
        g, s = self.game, self.state
        reward = float(g.reward[s, human_action, robot_action, self.theta])
        certain = _certain_successors(g)[s, human_action, robot_action]
        if certain >= 0:
            self.state = int(certain)
        else:
            self.state = int(self.rng.choice(g.num_states, p=g.transition[s, human_action, robot_action]))
        executions = [Execution("human", human_action, "ok", 0.0, 0), Execution("robot", robot_action, "ok", 0.0, 0)]
        return StepOutcome(self.state, human_action, reward, executions)


@functools.lru_cache(maxsize=32)
def _certain_successors(game: CIRLGame) -> np.ndarray:
    """[S, A_H, A_R]: the successor a transition reaches with probability 1, or -1 where it is random."""
    certain = game.transition.max(axis=3) == 1.0
    return np.where(certain, game.transition.argmax(axis=3), -1)


@functools.lru_cache(maxsize=32)
def _certain_starts(game: CIRLGame) -> np.ndarray:
    """[Θ]: the start state for each θ where it is certain, or -1."""
    initial = game.initial / game.initial.sum(axis=0, keepdims=True)
    return np.where(initial.max(axis=0) == 1.0, initial.argmax(axis=0), -1)
