"""Built-in robots and human models for goal reaching, whose game is a NavigationView per episode.

What each may know is agents/protocol.py's: R gets the view (grid, phases, σ, λ, the episode's RBF
centres) and at each step the cell read back from physics, H's last move as the cells showed it and
its own last move; a human model, and the privileged oracle, also get θ. While H demonstrates
(t < L) R's moves are ignored and every robot here plays stay; at t = L R stands at its deployment
start, and H's last move arrives with that observation.

Robots:
  irl     classic IRL: assumes an expert human. It reconstructs the demonstration from what it
          observed (the cells read back at t = 0..L-1, then the cell H's last move leads to; when
          physics showed no move at t = L, the L-1 steps it saw), fits θ̂ by MaxEnt IRL with the
          task's λ (core/irl.py), and deploys the policy optimal for θ̂ (value iteration, ties to
          the lowest move). Exposes `theta_hat`, `theta_hat_history` (per IRL iteration) and
          `demonstration` (the cells it fitted on).
  oracle  knows θ (privileged: the upper reference): deploys the policy optimal for θ.
  random  agents.finite.RandomRobot: uniform over the five moves, from its own seeded stream.
Humans:
  expert       demonstrates the learning-phase path optimal for θ;
  instructive  demonstrates the instructive path for θ with η (option `eta`; without it, η is
               cross-validated exactly as `run goal-reaching` always did: instructive_eta, cached).
Both plan their path at reset on the abstraction (NavigationGame.demonstrations); at each learning
step they move towards the next planned cell from the cell physics shows now, and stay in
deployment. `plan` is the path, `eta_info` the η used and where it came from.
"""

from __future__ import annotations

import math

import torch

from cirl_mujoco.agents.protocol import HumanInfo, Observation, TaskInfo
from cirl_mujoco.core.irl import fit_maxent_irl, path_feature_counts
from cirl_mujoco.core.solvers.mdp import value_iteration
from cirl_mujoco.domains.navigation_view import STAY, NavigationView
from cirl_mujoco.errors import UserError


def deployment_policy(view: NavigationView, theta: torch.Tensor) -> torch.Tensor:
    """The deployment policy [D, 1, S] optimal for θ [1, k]: the move at each step taken and cell."""
    return value_iteration(view.mdp, view.rewards(theta), view.deployment_steps).policy


def _deploy(view: NavigationView, policy: torch.Tensor, observation: Observation) -> int:
    return int(policy[observation.t - view.learning_steps, 0, observation.state])


class IRLRobot:
    """See the module docstring."""

    def reset(self, info: TaskInfo) -> None:
        self.view: NavigationView = info.game
        self.seen: list[int] = []
        self.demonstration: list[int] | None = None
        self.theta_hat = self.theta_hat_history = self._policy = None

    def act(self, observation: Observation) -> int:
        view = self.view
        if observation.t < view.learning_steps:
            self.seen.append(observation.state)
            return STAY
        if observation.t == view.learning_steps:
            self._learn(observation.human_action)
        return _deploy(view, self._policy, observation)

    def _learn(self, last_move: int | None) -> None:
        view = self.view
        cells = list(self.seen)
        if last_move is not None:
            cells.append(view.next_cell(cells[-1], last_move))
        self.demonstration = cells
        k = view.num_features
        if len(cells) == 1:  # nothing seen (one learning step, and physics showed no move): θ̂ = 0
            theta = torch.zeros(1, k, dtype=torch.float64)
            history = theta[None]
        else:
            nav, features = view.navigation, view.features
            demo = torch.as_tensor([cells], device=view.mdp.device)
            fit = fit_maxent_irl(
                view.mdp, features, path_feature_counts(features, demo), demo[:, 0], len(cells) - 1,
                view.rationality, tol=nav.irl_tol, max_iters=nav.irl_max_iters, record_history=True,
            )
            theta, history = fit.theta, fit.history
        self.theta_hat = theta[0].cpu().numpy()
        self.theta_hat_history = history[:, 0].cpu().numpy()
        self._policy = deployment_policy(view, theta)


class OracleRobot:
    """Knows θ: plays stay while H demonstrates, then the deployment policy optimal for θ.
    Privileged, so it is an upper reference, not an entrant."""

    privileged = True

    def reset(self, info: HumanInfo) -> None:
        self.view: NavigationView = info.game
        self._policy = deployment_policy(self.view, torch.as_tensor([info.theta], dtype=torch.float64))

    def act(self, observation: Observation) -> int:
        if observation.t < self.view.learning_steps:
            return STAY
        return _deploy(self.view, self._policy, observation)


class DemonstratingHuman:
    """H demonstrates a path planned at reset (`kind`: "expert" or "instructive" with η `eta`, None:
    cross-validated); see the module docstring."""

    def __init__(self, kind: str, eta: float | None = None):
        self.kind, self.eta = kind, eta

    def reset(self, info: HumanInfo) -> None:
        view: NavigationView = info.game
        self.view = view
        self.eta_info = self._eta_info(view, info.seed)
        etas = (self.eta_info["eta"] or 0.0,)  # the expert's path does not depend on η
        theta = torch.as_tensor([info.theta], dtype=torch.float64)
        self.plan = view.navigation.demonstrations(view.features, theta, self.kind, etas)[0, 0].tolist()

    def _eta_info(self, view: NavigationView, seed: int) -> dict:
        if self.kind == "expert":
            return {"eta": None, "source": "not used (expert)"}
        if self.eta is not None:
            return {"eta": self.eta, "source": "given"}
        from cirl_mujoco.domains.instructive_eta import cross_validated_eta

        return {"source": "cross-validation", **cross_validated_eta(view.navigation, view.num_features, view.config,
                                                                       seed)}

    def act(self, observation: Observation) -> int:
        if observation.t >= self.view.learning_steps:
            return STAY
        return self.view.move_towards(observation.state, self.plan[observation.t + 1])


def expert_human() -> DemonstratingHuman:
    return DemonstratingHuman("expert")


def instructive_human(eta: float | None = None) -> DemonstratingHuman:
    if eta is not None and not (0 <= eta and math.isfinite(eta)):
        raise UserError(f"η must be ≥ 0 and finite, got {eta}")
    return DemonstratingHuman("instructive", None if eta is None else float(eta))

