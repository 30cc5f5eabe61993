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
  bayes   Bayesian IRL over a discretised Θ: the exact posterior over a θ grid given the moves it
          saw, H assumed Boltzmann-rational with λ; deploys the policy optimal for the posterior
          mean. Where irl takes the single most likely θ, bayes weighs every θ the moves allow.
  prior   infers nothing: deploys for the prior mean θ̂ = 0 (the no-inference baseline).
  oracle  knows θ (privileged: the upper reference): deploys the policy optimal for θ.
  random  agents.finite.RandomRobot: uniform over the five moves, from its own seeded stream.
Humans:
  expert       demonstrates the learning-phase path optimal for θ;
  instructive  demonstrates the instructive path for θ with η (option `eta`; without it, η is
               cross-validated once on the validation trials of seed 0: instructive_eta, cached).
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
from cirl_mujoco.domains.goal_reaching.view import STAY, NavigationView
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
            theta, history = self._estimate(cells)
        self.theta_hat = theta[0].cpu().numpy()
        self.theta_hat_history = history[:, 0].cpu().numpy()
        self._policy = deployment_policy(view, theta)

    def _estimate(self, cells: list[int]) -> tuple[torch.Tensor, torch.Tensor]:
        """(θ̂ [1, k], its history [iterations, 1, k]) from the demonstration's cells: MaxEnt IRL."""
        view = self.view
        nav, features = view.navigation, view.features
        demo = torch.as_tensor([cells], device=view.mdp.device)
        fit = fit_maxent_irl(
            view.mdp, features, path_feature_counts(features, demo), demo[:, 0], len(cells) - 1,
            view.rationality, tol=nav.irl_tol, max_iters=nav.irl_max_iters, bound=nav.irl_bound,
            record_history=True,
        )
        return fit.theta, fit.history


class PriorRobot(IRLRobot):
    """Infers nothing: deploys the policy optimal for the prior mean of θ (θ̂ = 0, so every move ties
    and the lowest is played), the score a robot gets without inferring θ."""

    def _estimate(self, cells: list[int]) -> tuple[torch.Tensor, torch.Tensor]:
        theta = torch.zeros(1, self.view.num_features, dtype=torch.float64)
        return theta, theta[None]


class BayesRobot(IRLRobot):
    """Bayesian IRL over a discretised Θ: the exact posterior over a grid of θ in [−1, 1]^k
    (`points` per coordinate; where that grid would pass MAX_CANDIDATES = 2,048 points, as many uniform
    draws from R's own seed), each weighted by the likelihood of the moves R saw under the MaxEnt
    policy of rationality λ for it (a Boltzmann-rational H, not an optimal one); then it deploys the
    policy optimal for the posterior mean, which is optimal for the posterior because the reward
    is linear in θ. `posterior` holds the weights, `candidates` the θ grid."""

    MAX_CANDIDATES = 2048

    def __init__(self, points: int = 5):
        self.points = int(points)

    def reset(self, info: TaskInfo) -> None:
        super().reset(info)
        self.seed = info.seed

    def _estimate(self, cells: list[int]) -> tuple[torch.Tensor, torch.Tensor]:
        from cirl_mujoco.core.solvers.mdp import soft_value_iteration

        view, k = self.view, self.view.num_features
        if self.points**k <= self.MAX_CANDIDATES:
            axis = torch.linspace(-1.0, 1.0, self.points, dtype=torch.float64)
            candidates = torch.cartesian_prod(*[axis] * k).reshape(-1, k)
        else:
            generator = torch.Generator().manual_seed(self.seed)
            candidates = torch.rand(self.MAX_CANDIDATES, k, generator=generator, dtype=torch.float64) * 2 - 1
        steps = len(cells) - 1
        log_policy = soft_value_iteration(view.mdp, view.rewards(candidates), steps, view.rationality).log_policy
        log_likelihood = torch.zeros(len(candidates), dtype=torch.float64)
        for t, (here, there) in enumerate(zip(cells, cells[1:], strict=False)):
            move = view.move_between(here, there)
            if move is not None:  # a change no move makes (physics) says nothing under this model
                log_likelihood += log_policy[t, :, here, move]
        posterior = torch.softmax(log_likelihood, dim=0)
        self.candidates, self.posterior = candidates.numpy(), posterior.numpy()
        theta = (posterior[:, None] * candidates).sum(dim=0, keepdim=True)
        return theta, theta[None]


class OracleRobot:
    """Knows θ: plays stay while H demonstrates, then the deployment policy optimal for θ.
    Privileged, so it is an upper reference, not an entrant."""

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
        self.eta_info = self._eta_info(view)
        etas = (self.eta_info["eta"] or 0.0,)  # the expert's path does not depend on η
        theta = torch.as_tensor([info.theta], dtype=torch.float64)
        self.plan = view.navigation.demonstrations(view.features, theta, self.kind, etas)[0, 0].tolist()

    def _eta_info(self, view: NavigationView) -> dict:
        """η as given, else cross-validated on the validation trials of seed 0: a property of the
        human model and the task (k, the spec), not of the episode, so it is computed once."""
        if self.kind == "expert":
            return {"eta": None, "source": "not used (expert)"}
        if self.eta is not None:
            return {"eta": self.eta, "source": "given"}
        from cirl_mujoco.domains.goal_reaching.instructive_eta import cross_validated_eta

        return {"source": "cross-validation", **cross_validated_eta(view.navigation, view.num_features, view.config,
                                                                       0)}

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

