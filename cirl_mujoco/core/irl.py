"""Maximum-Entropy IRL with rationality λ, batched over many demonstrations (docs/theory.md §8).

R models a demonstration τ from start s_0 as drawn with probability exp(λ·θᵀφ(τ)) / Z(θ), where φ(τ)
sums the features of the states the path arrives in. The log-likelihood λ·θᵀφ(τ_D) − log Z(θ) is
concave in θ; its gradient is λ·(φ(τ_D) − E_θ[φ(τ)]) and its Hessian −λ²·Cov_θ[φ(τ)], both computed
exactly from one backward (soft value iteration) and one forward pass.

A single optimal demonstration usually has no finite maximiser (the likelihood keeps rising as θ
grows along the demonstrated direction), so θ̂ is the maximiser over the prior's support, the box
[−1, 1]^k. Projected gradient ascent crawls here: RBF features with nearby centres are strongly
correlated, so the problem is ill-conditioned. The fit therefore uses Bertsekas' projected Newton
method (1982): a Newton step on the coordinates not pinned at a bound, a gradient step on the
others, and an Armijo search along the projection arc. It converges in a handful of iterations.
A NaN, a failed line search, or no convergence within the iteration budget raises `IRLError` saying
which, for which demonstration; nothing is returned silently unconverged.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from cirl_mujoco.core.solvers.mdp import (
    DeterministicMDP,
    expected_future,
    soft_value_iteration,
    state_visitation,
)

_ARMIJO = 1e-4
_MIN_STEP = 2.0**-40


class IRLError(RuntimeError):
    """MaxEnt IRL produced a NaN, its line search failed, or it did not converge: says which.
    (The CLI reports it as one line; it finds it by name, so that starting the CLI imports no torch.)"""


@dataclass(frozen=True)
class IRLResult:
    """θ̂ [B, k]; iterations [B] until each converged; log-likelihood [B]; θ per iteration if recorded."""

    theta: torch.Tensor
    iterations: torch.Tensor
    log_likelihood: torch.Tensor
    history: torch.Tensor | None = None


@dataclass(frozen=True)
class Moments:
    """log Z(θ) [B], and, when asked for, E_θ[φ(τ)] [B, k] and Cov_θ[φ(τ)] [B, k, k]."""

    log_partition: torch.Tensor
    mean: torch.Tensor | None = None
    covariance: torch.Tensor | None = None


def path_feature_counts(features: torch.Tensor, paths: torch.Tensor) -> torch.Tensor:
    """φ(τ) = Σ_{t ≥ 1} φ(s_t) for paths [B, T+1] under per-demonstration features [B, S, k]."""
    rows = torch.arange(paths.shape[0], device=paths.device)[:, None]
    return features[rows, paths[:, 1:]].sum(dim=1)


def trajectory_moments(
    mdp: DeterministicMDP,
    features: torch.Tensor,
    start: torch.Tensor,
    theta: torch.Tensor,
    horizon: int,
    rationality: float,
    order: int = 1,
) -> Moments:
    """log Z and (order ≥ 1) the mean, (order 2) the covariance, of φ(τ) under the MaxEnt distribution.

    The covariance uses E[φφᵀ] = Σ_t Σ_s d_t(s)·[φ(s)φ(s)ᵀ + φ(s)G_t(s)ᵀ + G_t(s)φ(s)ᵀ], where d_t is
    the state distribution at step t and G_t(s) the expected features still to come from s.
    """
    batch = features.shape[0]
    reward = torch.einsum("bsk,bk->bs", features, theta)
    soft = soft_value_iteration(mdp, reward, horizon, rationality)
    rows = torch.arange(batch, device=mdp.device)
    log_z = soft.value[0, rows, start]
    if order == 0:
        return Moments(log_partition=log_z)
    policy = soft.policy
    initial = torch.zeros(batch, mdp.num_states, dtype=torch.float64, device=mdp.device)
    initial[rows, start] = 1.0
    visits = state_visitation(mdp, policy, initial)[1:]
    occupancy = visits.sum(dim=0)
    mean = torch.einsum("bs,bsk->bk", occupancy, features)
    if order == 1:
        return Moments(log_partition=log_z, mean=mean)
    future = expected_future(mdp, policy, features)[1:]
    cross = torch.einsum("tbs,tbsk->bsk", visits, future)
    weighted = occupancy[..., None] * features
    second = weighted.transpose(1, 2) @ features
    mixed = cross.transpose(1, 2) @ features
    covariance = second + mixed + mixed.transpose(1, 2) - mean[:, :, None] * mean[:, None, :]
    return Moments(log_partition=log_z, mean=mean, covariance=covariance)


def log_likelihood(mdp, features, demo_counts, start, theta, horizon, rationality) -> torch.Tensor:
    """log P_θ(τ_D) = λ·θᵀφ(τ_D) − log Z(θ), per demonstration [B]."""
    moments = trajectory_moments(mdp, features, start, theta, horizon, rationality, order=0)
    return rationality * (theta * demo_counts).sum(dim=-1) - moments.log_partition


def log_likelihood_gradient(mdp, features, demo_counts, start, theta, horizon, rationality) -> torch.Tensor:
    """∇_θ log P_θ(τ_D) = λ·(φ(τ_D) − E_θ[φ(τ)]) [B, k]."""
    moments = trajectory_moments(mdp, features, start, theta, horizon, rationality, order=1)
    return rationality * (demo_counts - moments.mean)


def fit_maxent_irl(
    mdp: DeterministicMDP,
    features: torch.Tensor,
    demo_counts: torch.Tensor,
    start: torch.Tensor,
    horizon: int,
    rationality: float,
    bound: float = 1.0,
    tol: float = 1e-7,
    max_iters: int = 100,
    steps: int | None = None,
    record_history: bool = False,
) -> IRLResult:
    """θ̂ maximising the MaxEnt likelihood of each demonstration over the box [−bound, bound]^k.

    features [B, S, k] (one feature map per demonstration), demo_counts [B, k] = φ(τ_D), start [B].
    Converged means the projected gradient of the per-λ objective (in feature-count units) is below
    `tol` in every coordinate. `steps` instead runs exactly that many iterations on every
    demonstration without a convergence check (benchmarks compare fixed work).
    """
    if not rationality > 0:
        raise ValueError(f"rationality λ must be > 0, got {rationality}")
    features = features.to(device=mdp.device, dtype=torch.float64)
    demo_counts = demo_counts.to(device=mdp.device, dtype=torch.float64)
    start = start.to(device=mdp.device)
    batch, k = demo_counts.shape
    theta = torch.zeros(batch, k, dtype=torch.float64, device=mdp.device)
    iterations = torch.zeros(batch, dtype=torch.int64)
    history = [theta.clone()] if record_history else None
    active = torch.arange(batch, device=mdp.device)
    budget = steps if steps is not None else max_iters

    def objective(idx, th):
        """(log Z − λ·θᵀφ_D)/λ: the negative log-likelihood per unit λ, minimised below."""
        m = trajectory_moments(mdp, features[idx], start[idx], th, horizon, rationality, order=0)
        return m.log_partition / rationality - (th * demo_counts[idx]).sum(-1)

    for it in range(budget + 1):
        if steps is not None and it == steps:
            break
        idx = active
        th = theta[idx]
        m = trajectory_moments(mdp, features[idx], start[idx], th, horizon, rationality, order=2)
        f = m.log_partition / rationality - (th * demo_counts[idx]).sum(-1)
        grad = m.mean - demo_counts[idx]
        finite = torch.isfinite(f) & torch.isfinite(grad).all(-1)
        if not finite.all():
            bad = idx[~finite][0].item()
            raise IRLError(
                f"MaxEnt IRL: NaN or inf in the objective or gradient of demonstration {bad} "
                f"at iteration {it}"
            )
        projected = th - (th - grad).clamp(-bound, bound)
        hessian = rationality * m.covariance
        if steps is None:
            moving = projected.abs().amax(-1) >= tol
            if not moving.any():
                break
            if it == max_iters:
                raise IRLError(
                    f"MaxEnt IRL stalled: {int(moving.sum())} demonstration(s) not converged after "
                    f"{max_iters} iterations (first: {idx[moving][0].item()}, tol {tol})"
                )
            idx, th, f, grad = idx[moving], th[moving], f[moving], grad[moving]
            projected, hessian = projected[moving], hessian[moving]
        direction, pinned = _newton_direction(th, grad, hessian, projected, bound)
        theta[idx] = _line_search(objective, idx, th, f, grad, direction, pinned, bound, it)
        iterations[idx.cpu()] += 1
        active = idx
        if history is not None:
            history.append(theta.clone())
    final = log_likelihood(mdp, features, demo_counts, start, theta, horizon, rationality)
    return IRLResult(
        theta=theta,
        iterations=iterations,
        log_likelihood=final,
        history=torch.stack(history) if history is not None else None,
    )


def _newton_direction(theta, grad, hessian, projected, bound):
    """Bertsekas' direction: Newton on the free coordinates, −gradient on those pinned at a bound.

    A coordinate is pinned when it lies within ε of a bound and the gradient pushes it outward, with
    ε = min(0.1, ‖projected gradient‖∞), so the set settles as the iterate converges.
    """
    eps = projected.abs().amax(-1, keepdim=True).clamp(max=0.1)
    pinned = ((theta <= -bound + eps) & (grad > 0)) | ((theta >= bound - eps) & (grad < 0))
    free = ~pinned
    both = free[:, :, None] & free[:, None, :]
    eye = torch.eye(theta.shape[1], dtype=torch.float64, device=theta.device)
    scale = hessian.diagonal(dim1=1, dim2=2).amax(-1).clamp(min=1e-300)[:, None, None]
    reduced = torch.where(both, hessian, torch.zeros_like(hessian)) + eye * torch.where(
        free[:, None, :], 1e-10 * scale, torch.ones_like(hessian)
    )
    rhs = torch.where(free, grad, torch.zeros_like(grad))
    solution, info = torch.linalg.solve_ex(reduced, rhs[..., None])
    if bool((info != 0).any()) or not bool(torch.isfinite(solution).all()):
        raise IRLError("MaxEnt IRL: the Newton system is singular or not finite (the rationality λ or the "
                       "rewards are too large for float64)")
    return torch.where(free, -solution[..., 0], -grad), pinned


def _line_search(objective, idx, theta, f, grad, direction, pinned, bound, it):
    """Armijo search along the projection arc θ(α) = clip(θ + α·d); returns the accepted iterates."""
    alpha = torch.ones(len(idx), 1, dtype=torch.float64, device=theta.device)
    accepted = theta.clone()
    pending = torch.ones(len(idx), dtype=torch.bool, device=theta.device)
    while pending.any():
        rows = pending.nonzero()[:, 0]
        cand = (theta[rows] + alpha[rows] * direction[rows]).clamp(-bound, bound)
        step = cand - theta[rows]
        decrease = torch.where(pinned[rows], -grad[rows] * step, -alpha[rows] * grad[rows] * direction[rows])
        predicted = decrease.sum(-1)
        value = objective(idx[rows], cand)
        noise = 1e-12 * (1.0 + f[rows].abs())
        ok = value <= f[rows] - _ARMIJO * predicted + noise
        accepted[rows[ok]] = cand[ok]
        pending[rows[ok]] = False
        alpha[rows[~ok]] /= 2.0
        if pending.any() and alpha[pending].min() < _MIN_STEP:
            bad = idx[pending.nonzero()[0, 0]].item()
            raise IRLError(f"MaxEnt IRL: line search failed for demonstration {bad} at iteration {it}")
    return accepted
