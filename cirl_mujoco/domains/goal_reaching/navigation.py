"""The paper's 2D navigation game (docs/theory.md §8) as an apprenticeship CIRL game on a grid.

A trial: RBF centres and θ_GT ~ U([−1, 1]^k) are drawn from the trial's own seed; H demonstrates for
`learning_steps` steps from the middle cell (R no-ops); R fits θ̂ by MaxEnt IRL on what it saw; then
R is placed in a random cell and acts optimally for θ̂ for the remaining steps. Since θ is static and
the learning phase's moves are H's alone, the game reduces to: a demonstration (a human model's
choice of path), an IRL fit, and a deployment MDP, which is how it is computed here, batched over
trials, rather than through the general CIRLGame tensors (whose Θ is finite).

Physics plugs in through a `PathExecutor`: it receives each abstract path (the demonstration H
intends, the deployment path R plans) and returns the path of cells actually realized; R learns from
the realized demonstration. Without an executor the realized path is the planned one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import torch

from cirl_mujoco.core.demonstrations import (
    PathCandidates,
    beam_instructive_paths,
    exact_instructive_choice,
    expert_paths,
    instructive_objective,
    maxent_targets,
)
from cirl_mujoco.core.features import cell_centres, rbf_features
from cirl_mujoco.core.irl import fit_maxent_irl, path_feature_counts
from cirl_mujoco.core.metrics import deployment_kl, regret_by_start, reward_l2, theta_sq
from cirl_mujoco.core.solvers.mdp import DeterministicMDP, rollout, value_iteration

MOVES = ((0, 1), (0, -1), (1, 0), (-1, 0), (0, 0))  # (dx, dy) of N, S, E, W, no-op; N is +y (row + 1)
HUMANS = ("expert", "instructive")
STREAMS = {"test": 0, "validation": 1, "figure": 2, "run": 3}
_CANDIDATES: dict[tuple, PathCandidates] = {}  # see NavigationGame.candidates


def grid_mdp(width: int, height: int, device: str = "cpu") -> DeterministicMDP:
    """The grid's moves N, S, E, W, no-op; a move off the grid is unavailable (not a bump in place)."""
    positions = cell_centres(width, height).astype(np.int64)
    moved = positions[:, None, :] + np.asarray(MOVES)[None, :, :]
    valid = (moved[..., 0] >= 0) & (moved[..., 0] < width) & (moved[..., 1] >= 0) & (moved[..., 1] < height)
    next_state = np.where(valid, moved[..., 1] * width + moved[..., 0], np.arange(width * height)[:, None])
    return DeterministicMDP.from_arrays(next_state, valid, device=device)


@dataclass(frozen=True)
class Trial:
    """One sampled game: its stream and index, RBF centres [k, 2] (cell units), θ_GT [k], R's start."""

    stream: str
    index: int
    centres: np.ndarray
    theta: np.ndarray
    deploy_start: int


class PathExecutor(Protocol):
    """Runs one abstract path and reports the cells actually visited.

    `phase` is "demonstration" (H teleoperates along `path`) or "deployment" (R drives along it);
    `path` holds cell indices [T+1], start included; the result must have the same length.
    A physical executor also sets `last_statuses`, the executor status of each cell of the latest
    path, so that failed moves are counted in the rows rather than hidden in the realized cells.
    """

    def __call__(self, trial: Trial, phase: str, path: np.ndarray) -> np.ndarray: ...


class NavigationGame:
    """A grid, its horizon split into learning and deployment, σ and R's rationality λ."""

    def __init__(
        self,
        width: int = 10,
        height: int = 10,
        horizon: int = 16,
        learning_steps: int = 8,
        sigma: float = 1.0,
        rationality: float = 1.0,
        search: str = "exact",
        beam_width: int = 1000,
        irl_tol: float = 1e-7,
        irl_max_iters: int = 100,
        irl_bound: float = 1.0,
        device: str = "cpu",
    ):
        if not 1 <= learning_steps < horizon:
            raise ValueError(f"need 1 ≤ learning_steps < horizon, got {learning_steps} and {horizon}")
        self.width, self.height = width, height
        self.learning_steps = learning_steps
        self.deployment_steps = horizon - learning_steps
        self.sigma, self.rationality = sigma, rationality
        self.search, self.beam_width = search, beam_width
        self.irl_tol, self.irl_max_iters, self.irl_bound = irl_tol, irl_max_iters, irl_bound
        self.mdp = grid_mdp(width, height, device)
        self.positions = cell_centres(width, height)
        self.start = (height // 2) * width + width // 2

    @classmethod
    def from_config(cls, config: dict, rationality: float | None = None) -> NavigationGame:
        """The game of a goal-reaching spec's config (see goal_reaching.default_config)."""
        return cls(
            width=config["grid"]["width"],
            height=config["grid"]["height"],
            horizon=config["horizon"],
            learning_steps=config["learning_steps"],
            sigma=config["sigma"],
            rationality=config["rationality"] if rationality is None else rationality,
            search=config["instructive"]["search"],
            beam_width=config["instructive"]["beam_width"],
            irl_tol=config["irl"]["tol"],
            irl_max_iters=config["irl"]["max_iters"],
            irl_bound=config["irl"]["bound"],
        )

    @property
    def num_cells(self) -> int:
        return self.width * self.height

    @property
    def candidates(self) -> PathCandidates:
        """The exact instructive search's candidate paths: built on first use, then shared by every game
        of this process with the same grid, start and learning steps (they depend on nothing else: not
        on λ, σ, θ or the centres), so a λ sweep builds them once per process, not once per λ."""
        key = (self.width, self.height, self.start, self.learning_steps, str(self.mdp.device))
        if key not in _CANDIDATES:
            _CANDIDATES[key] = PathCandidates.build(self.mdp, self.start, self.learning_steps)
        return _CANDIDATES[key]

    def sample_trial(self, num_features: int, stream: str, index: int, seed: int) -> Trial:
        """Trial `index` of `stream`: a function of (seed, stream, k, index) only, so trials can be
        drawn in any order, by any worker, and validation trials never coincide with test trials."""
        if not 1 <= num_features <= self.num_cells:
            raise ValueError(f"num_features must be in [1, {self.num_cells}], got {num_features}")
        rng = np.random.default_rng([seed, STREAMS[stream], num_features, index])
        cells = rng.choice(self.num_cells, size=num_features, replace=False)
        theta = rng.uniform(-1.0, 1.0, size=num_features)
        return Trial(stream, index, self.positions[cells], theta, int(rng.integers(self.num_cells)))

    def features(self, centres: np.ndarray) -> torch.Tensor:
        """φ on every cell [S, k] for centres [k, 2]."""
        return torch.as_tensor(rbf_features(self.positions, centres, self.sigma), device=self.mdp.device)

    def reward_map(self, centres: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """φ(s)ᵀθ as a [height, width] image (row = y)."""
        return (rbf_features(self.positions, centres, self.sigma) @ theta).reshape(self.height, self.width)

    def batch(self, trials: list[Trial]) -> tuple[torch.Tensor, torch.Tensor]:
        """The trials' feature maps [B, S, k] and θ_GT [B, k] (all trials share one k)."""
        features = torch.stack([self.features(t.centres) for t in trials])
        theta = torch.as_tensor(np.stack([t.theta for t in trials]), device=self.mdp.device)
        return features, theta

    def demonstrations(
        self, features: torch.Tensor, theta: torch.Tensor, human: str, etas=(0.0,)
    ) -> torch.Tensor:
        """Planned learning-phase paths [B, E, L+1]: E = len(etas) for instructive, 1 for expert."""
        if human not in HUMANS:
            raise ValueError(f"unknown human model '{human}' (known: {', '.join(HUMANS)})")
        mdp, steps = self.mdp, self.learning_steps
        start = torch.full((len(theta),), self.start, dtype=torch.int64, device=mdp.device)
        if human == "expert":
            return expert_paths(mdp, features, theta, start, steps)[:, None, :]
        target = maxent_targets(mdp, features, theta, start, steps, self.rationality)
        if self.search == "exact":
            choice = exact_instructive_choice(self.candidates, features, theta, target, etas)
            return self.candidates.paths[choice]
        return torch.stack(
            [
                beam_instructive_paths(
                    mdp, features, theta, target, float(eta), start, steps, self.rationality, self.beam_width
                )
                for eta in etas
            ],
            dim=1,
        )

    def play(
        self, trials: list[Trial], human: str, etas=(0.0,), executor: PathExecutor | None = None
    ) -> list[dict]:
        """Play every trial with the human model (and each η for instructive): one row per pair.

        Rows carry the measures (regret over a uniform deployment start, KL, ‖θ_GT − θ̂‖², the reward
        map's ℓ2), θ̂, the path R saw,
        and the deployment from the trial's own start: planned for θ̂, executed, and its regret.
        """
        mdp = self.mdp
        trial_features, trial_theta = self.batch(trials)
        planned = self.demonstrations(trial_features, trial_theta, human, etas)
        row_etas = [float(e) for e in etas] if human == "instructive" else [None]
        planned = planned.reshape(-1, planned.shape[2])
        owner = [trial for trial in trials for _ in row_etas]
        features = trial_features.repeat_interleave(len(row_etas), dim=0)
        theta = trial_theta.repeat_interleave(len(row_etas), dim=0)
        failures = torch.zeros(len(owner), dtype=torch.int64)
        demo = planned if executor is None else self._execute_all(executor, owner, "demonstration", planned, failures)
        fit = fit_maxent_irl(
            mdp,
            features,
            path_feature_counts(features, demo),
            demo[:, 0],
            self.learning_steps,
            self.rationality,
            tol=self.irl_tol,
            max_iters=self.irl_max_iters,
            bound=self.irl_bound,
        )
        true_reward = torch.einsum("bsk,bk->bs", features, theta)
        est_reward = torch.einsum("bsk,bk->bs", features, fit.theta)
        by_start = regret_by_start(mdp, true_reward, est_reward, self.deployment_steps)
        kl = deployment_kl(mdp, true_reward, est_reward, self.deployment_steps, self.rationality)
        l2 = reward_l2(true_reward, est_reward)
        sq = theta_sq(theta, fit.theta)
        deploy_start = torch.as_tensor([t.deploy_start for t in owner], device=mdp.device)
        if executor is None:
            deploy_regret = by_start[torch.arange(len(owner), device=mdp.device), deploy_start]
        else:
            deploy_regret = self._executed_deployment_regret(executor, owner, true_reward, est_reward, failures)
        rows = []
        for i, trial in enumerate(owner):
            row = {
                "stream": trial.stream,
                "index": trial.index,
                "human": human,
                "num_features": len(trial.theta),
                "rationality": self.rationality,
                "eta": row_etas[i % len(row_etas)],
                "centres": trial.centres.tolist(),
                "theta": trial.theta.tolist(),
                "theta_hat": fit.theta[i].tolist(),
                "irl_iterations": int(fit.iterations[i]),
                "demo": demo[i].tolist(),
                "regret": float(by_start[i].mean()),
                "kl": float(kl[i]),
                "theta_sq": float(sq[i]),
                "reward_l2": float(l2[i]),
                "deploy_start": trial.deploy_start,
                "deploy_regret": float(deploy_regret[i]),
            }
            if executor is not None:
                row["planned_demo"] = planned[i].tolist()
                row["physics_failures"] = int(failures[i])
            rows.append(row)
        return rows

    def search_gap(self, trials: list[Trial], eta: float) -> list[dict]:
        """The instructive objective of the exact argmax and of the beam search, per trial: how much
        the approximate search (meant for horizons the exact one cannot reach) gives up here."""
        features, theta = self.batch(trials)
        start = torch.full((len(trials),), self.start, dtype=torch.int64, device=self.mdp.device)
        steps, lam = self.learning_steps, self.rationality
        target = maxent_targets(self.mdp, features, theta, start, steps, lam)
        choice = exact_instructive_choice(self.candidates, features, theta, target, (eta,))[:, 0]
        beam = beam_instructive_paths(
            self.mdp, features, theta, target, eta, start, steps, lam, self.beam_width
        )
        exact_value, beam_value = (
            instructive_objective(path_feature_counts(features, paths), theta, target, eta)
            for paths in (self.candidates.paths[choice], beam)
        )
        return [
            {
                "stream": t.stream,
                "index": t.index,
                "num_features": len(t.theta),
                "eta": eta,
                "exact_objective": float(exact_value[i]),
                "beam_objective": float(beam_value[i]),
            }
            for i, t in enumerate(trials)
        ]

    def _execute_all(self, executor: PathExecutor, owner: list[Trial], phase: str, paths: torch.Tensor, failures):
        """Each row's path run by the executor, checked to be a path of cells of the same length;
        `failures[i]` grows by the number of row i's moves whose status was not ok."""
        realized = []
        for i, (trial, path) in enumerate(zip(owner, paths, strict=True)):
            cells = np.asarray(executor(trial, phase, path.cpu().numpy()), dtype=np.int64)
            failures[i] += sum(status != "ok" for status in getattr(executor, "last_statuses", ()))
            if cells.shape != tuple(path.shape) or cells.min() < 0 or cells.max() >= self.num_cells:
                raise ValueError(
                    f"executor returned {cells.tolist()} for the {phase} path {path.tolist()}: "
                    f"expected {len(path)} cell indices in [0, {self.num_cells})"
                )
            realized.append(torch.as_tensor(cells, device=self.mdp.device))
        return torch.stack(realized)

    def _executed_deployment_regret(self, executor, owner, true_reward, est_reward, failures):
        """V*_GT(s_0) minus the true reward of R's deployment path as executed, per row."""
        steps = self.deployment_steps
        deploy_start = torch.as_tensor([t.deploy_start for t in owner], device=self.mdp.device)
        planned = rollout(self.mdp, value_iteration(self.mdp, est_reward, steps).policy, deploy_start)
        realized = self._execute_all(executor, owner, "deployment", planned, failures)
        best = value_iteration(self.mdp, true_reward, steps).value[0]
        earned = torch.gather(true_reward, 1, realized[:, 1:]).sum(dim=1)
        return best[torch.arange(len(owner), device=self.mdp.device), deploy_start] - earned
