"""The one small protocol every robot and every human model speaks, and what each side may know.

A robot is any object with `reset(info)` and `act(observation) -> action`:
- `info` (TaskInfo) describes the task and its game without θ: the abstract CIRLGame (states,
  actions, dynamics, the Θ grid and its prior) of a finite-game task, or goal reaching's
  NavigationView of the episode (grid, phases, RBF centres, λ); the execution-noise term ε of the
  observation model, and a seed for the robot's own randomness;
- `observation` (Observation) is what R may know at that step: the step index, the abstract state
  read back from physics, what H did at the previous step as inferred from physics (never what H
  chose), and R's own previous action.
A human model has the same two methods and also sees θ (`HumanInfo.theta_index` on a finite game,
`HumanInfo.theta` on goal reaching's continuous Θ). The one robot also given θ is the built-in
oracle, an upper reference: the registry decides (registry.PRIVILEGED), never the agent, and an
outside agent that claims privilege is refused. Each agent's `seed` is its own stream of the
episode's root seed (splits.agent_seed): θ, the scene's draws and the other agent's randomness
cannot be computed from it. Outside agents get all of this as messages in a process of their own
(agents/sandbox.py), so nothing else of the runner is within their reach.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from cirl_mujoco.core.game import CIRLGame

if TYPE_CHECKING:
    from cirl_mujoco.domains.goal_reaching.view import NavigationView


@dataclass(frozen=True)
class TaskInfo:
    """What R knows before an episode. `epsilon` is the probability that what physics shows of H's
    action is not what H chose (the observation model's execution noise: docs/physics.md; 0 on goal
    reaching, whose robots model H's noise through the rationality λ instead); `seed` seeds the
    agent's own randomness (its own stream: splits.agent_seed)."""

    task: str
    game: CIRLGame | NavigationView
    epsilon: float
    seed: int
    # The task's order for breaking ties between H's equally good actions (None: lowest index),
    # e.g. the office game's expert plays (1,1) where all three actions tie.
    human_tie_preference: tuple[int, ...] | None = None


@dataclass(frozen=True)
class HumanInfo(TaskInfo):
    """What H knows: everything R knows, and θ: on a finite game `theta_index`, an index into
    game.theta_values; on goal reaching `theta`, the θ vector of its continuous Θ = [−1, 1]^k
    (None on finite games)."""

    theta_index: int = 0
    theta: tuple[float, ...] | None = None


@dataclass(frozen=True)
class Observation:
    """What an agent sees at step t. state: the abstract state read back from physics (None when
    physics matches no abstract state); human_action: H's action at step t-1 as inferred from
    physics (None at t = 0, or when the physical change matches no human action); robot_action:
    R's action at step t-1 (None at t = 0)."""

    t: int
    state: int | None
    human_action: int | None
    robot_action: int | None


@runtime_checkable
class Robot(Protocol):
    def reset(self, info: TaskInfo) -> None: ...

    def act(self, observation: Observation) -> int: ...


@runtime_checkable
class Human(Protocol):
    def reset(self, info: HumanInfo) -> None: ...

    def act(self, observation: Observation) -> int: ...


def is_action_index(value) -> bool:
    """Whether an agent's answer is an integer (Python's or numpy's, never a bool): what `act` must
    return. Checked where the runner takes it (episode.checked_action) and where the sandbox sends
    it (agents/sandbox_child.py); a float is never truncated into one."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def noisy_likelihood(likelihood: np.ndarray, epsilon: float, num_actions: int) -> np.ndarray:
    """P(observed a_H | θ) when, with probability ε, execution replaces H's action by a uniformly
    random one: (1 − ε)·P(a_H | θ) + ε / |A_H|. With ε > 0 no observation is impossible, so an
    outcome the human model rules out moves the belief instead of ending the episode."""
    return (1.0 - epsilon) * np.asarray(likelihood, dtype=np.float64) + epsilon / num_actions
