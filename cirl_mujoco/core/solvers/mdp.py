"""Finite-horizon value iteration, hard and soft (MaxEnt), batched over many reward functions.

The navigation game's learning and deployment phases are deterministic finite-horizon MDPs whose
reward depends on θ only; experiments solve them for hundreds of θ at once, so every routine takes a
batch of state rewards [B, S] and returns tensors with that batch axis. The MDP is given by a
next-state table with a validity mask (an action that would leave the grid is not available), which
makes action sequences and state paths the same thing: a MaxEnt distribution over action sequences
is then exactly the MaxEnt distribution over paths.

Conventions: reward r(s') is collected on arriving in s', so a path s_0..s_T earns Σ_{t=1..T} r(s_t);
values are indexed by the number of steps already taken, V[t] for t = 0..T with V[T] = 0. Ties in
hard value iteration go to the lowest action index (torch.argmax returns the first maximum), which
makes policies, and everything computed from them, deterministic. Everything is float64 and uses
gathers and fixed-order sums only, so results are reproducible bit for bit on one machine.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch


@dataclass(frozen=True, eq=False)
class DeterministicMDP:
    """s' = next_state[s, a] where valid[s, a]; `incoming` lists each state's (s, a) predecessors.

    incoming[s', j] is a flattened index s·A + a of an action leading to s' (padded with S·A, which
    points at a zero slot), so forward passes are gathers with a fixed summation order.
    """

    next_state: torch.Tensor
    valid: torch.Tensor
    incoming: torch.Tensor

    @classmethod
    def from_arrays(cls, next_state: np.ndarray, valid: np.ndarray, device: str = "cpu") -> DeterministicMDP:
        next_state = np.asarray(next_state, dtype=np.int64)
        valid = np.asarray(valid, dtype=bool)
        if next_state.ndim != 2 or valid.shape != next_state.shape:
            raise ValueError(
                f"next_state and valid must be [S, A] of one shape, got {next_state.shape}, {valid.shape}"
            )
        n_states, n_actions = next_state.shape
        if next_state.min() < 0 or next_state.max() >= n_states:
            raise ValueError("next_state: entries must be state indices in [0, S)")
        if not valid.any(axis=1).all():
            raise ValueError(f"state {int(np.argmin(valid.any(axis=1)))} has no valid action")
        sources = [[] for _ in range(n_states)]
        for s, a in zip(*np.nonzero(valid), strict=True):
            sources[next_state[s, a]].append(s * n_actions + a)
        width = max(len(src) for src in sources)
        incoming = np.full((n_states, width), n_states * n_actions, dtype=np.int64)
        for s, src in enumerate(sources):
            incoming[s, : len(src)] = src
        return cls(
            next_state=torch.as_tensor(next_state, device=device),
            valid=torch.as_tensor(valid, device=device),
            incoming=torch.as_tensor(incoming, device=device),
        )

    @property
    def num_states(self) -> int:
        return self.next_state.shape[0]

    @property
    def num_actions(self) -> int:
        return self.next_state.shape[1]

    @property
    def device(self) -> torch.device:
        return self.next_state.device

    def at_next(self, values: torch.Tensor) -> torch.Tensor:
        """values [B, S, ...] -> values of each (s, a)'s next state, [B, S, A, ...]."""
        flat = values[:, self.next_state.reshape(-1)]
        return flat.reshape(values.shape[0], self.num_states, self.num_actions, *values.shape[2:])


@dataclass(frozen=True)
class SoftSolution:
    """log_policy[t, b, s, a] = log π_t(a | s); value[t, b, s] = log Σ_paths exp(λ·reward to go)."""

    log_policy: torch.Tensor
    value: torch.Tensor

    @property
    def policy(self) -> torch.Tensor:
        return self.log_policy.exp()


@dataclass(frozen=True)
class Solution:
    """policy[t, b, s] = the optimal action (lowest index among ties); value[t, b, s] = reward to go."""

    policy: torch.Tensor
    value: torch.Tensor


def _check_reward(mdp: DeterministicMDP, reward: torch.Tensor, horizon: int) -> torch.Tensor:
    if reward.ndim != 2 or reward.shape[1] != mdp.num_states:
        raise ValueError(f"reward must be [B, {mdp.num_states}], got {tuple(reward.shape)}")
    if horizon < 1:
        raise ValueError(f"horizon must be ≥ 1, got {horizon}")
    return reward.to(device=mdp.device, dtype=torch.float64)


def soft_value_iteration(
    mdp: DeterministicMDP, reward: torch.Tensor, horizon: int, rationality: float
) -> SoftSolution:
    """MaxEnt backward pass: Q_t(s, a) = λ·r(s') + V_{t+1}(s'), V_t = logsumexp_a Q_t.

    The resulting policy draws paths from s_0 with probability exp(λ·Σ r(s_t)) / exp(V_0(s_0)), the
    MaxEnt trajectory distribution of rationality λ (exact, because dynamics are deterministic).
    """
    if not rationality > 0:
        raise ValueError(f"rationality λ must be > 0, got {rationality}")
    reward = _check_reward(mdp, reward, horizon)
    scaled = mdp.at_next(rationality * reward)
    value = torch.zeros(horizon + 1, *reward.shape, dtype=torch.float64, device=mdp.device)
    log_policy = torch.empty(horizon, *scaled.shape, dtype=torch.float64, device=mdp.device)
    invalid = ~mdp.valid
    for t in range(horizon - 1, -1, -1):
        q = (scaled + mdp.at_next(value[t + 1])).masked_fill(invalid, -torch.inf)
        value[t] = torch.logsumexp(q, dim=-1)
        log_policy[t] = q - value[t][..., None]
    return SoftSolution(log_policy=log_policy, value=value)


def value_iteration(mdp: DeterministicMDP, reward: torch.Tensor, horizon: int) -> Solution:
    """Optimal finite-horizon policy and values for each reward in the batch."""
    reward = _check_reward(mdp, reward, horizon)
    arrive = mdp.at_next(reward)
    value = torch.zeros(horizon + 1, *reward.shape, dtype=torch.float64, device=mdp.device)
    policy = torch.empty(horizon, *reward.shape, dtype=torch.int64, device=mdp.device)
    invalid = ~mdp.valid
    for t in range(horizon - 1, -1, -1):
        q = (arrive + mdp.at_next(value[t + 1])).masked_fill(invalid, -torch.inf)
        value[t], policy[t] = q.max(dim=-1)
    return Solution(policy=policy, value=value)


def evaluate_policy(mdp: DeterministicMDP, reward: torch.Tensor, policy: torch.Tensor) -> torch.Tensor:
    """Reward to go [T+1, B, S] of a deterministic policy [T, B, S] under the rewards [B, S]."""
    horizon = policy.shape[0]
    reward = _check_reward(mdp, reward, horizon)
    states = torch.arange(mdp.num_states, device=mdp.device)
    value = torch.zeros(horizon + 1, *reward.shape, dtype=torch.float64, device=mdp.device)
    for t in range(horizon - 1, -1, -1):
        nxt = mdp.next_state[states, policy[t]]
        value[t] = torch.gather(reward + value[t + 1], 1, nxt)
    return value


def state_visitation(mdp: DeterministicMDP, policy: torch.Tensor, initial: torch.Tensor) -> torch.Tensor:
    """Forward pass: d[t, b, s] = P(s_t = s) for a stochastic policy [T, B, S, A] from initial [B, S]."""
    horizon, batch = policy.shape[:2]
    zero_slot = torch.zeros(batch, 1, dtype=torch.float64, device=mdp.device)
    d = torch.empty(horizon + 1, batch, mdp.num_states, dtype=torch.float64, device=mdp.device)
    d[0] = initial
    for t in range(horizon):
        flow = torch.cat([(d[t][..., None] * policy[t]).reshape(batch, -1), zero_slot], dim=1)
        d[t + 1] = flow[:, mdp.incoming].sum(dim=-1)
    return d


def expected_future(mdp: DeterministicMDP, policy: torch.Tensor, per_state: torch.Tensor) -> torch.Tensor:
    """G[t, b, s] = E[Σ_{t' > t} x(s_t') | s_t = s] for per-state quantities x [B, S, ...].

    Backward policy evaluation of a vector-valued arrival reward under a stochastic policy
    [T, B, S, A]; with x = φ it gives the MaxEnt feature counts still to come from each state. It is
    the inner loop of every Newton step of the IRL fit, hence one gather and one fused multiply-add
    per action rather than a [B, S, A, k] temporary reduced over its middle axis.
    """
    horizon = policy.shape[0]
    extra = (1,) * (per_state.ndim - 2)
    future = torch.zeros(horizon + 1, *per_state.shape, dtype=torch.float64, device=mdp.device)
    for t in range(horizon - 1, -1, -1):
        arrive = per_state + future[t + 1]
        for a in range(mdp.num_actions):
            weight = policy[t, :, :, a].reshape(*policy.shape[1:3], *extra)
            future[t].addcmul_(weight, arrive.index_select(1, mdp.next_state[:, a]))
    return future


def rollout(mdp: DeterministicMDP, policy: torch.Tensor, start: torch.Tensor) -> torch.Tensor:
    """Paths [B, T+1] (state indices, start included) of a deterministic policy [T, B, S] from start [B]."""
    horizon, batch = policy.shape[:2]
    rows = torch.arange(batch, device=mdp.device)
    path = torch.empty(batch, horizon + 1, dtype=torch.int64, device=mdp.device)
    path[:, 0] = start
    for t in range(horizon):
        path[:, t + 1] = mdp.next_state[path[:, t], policy[t, rows, path[:, t]]]
    return path
