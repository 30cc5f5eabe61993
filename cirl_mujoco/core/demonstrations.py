"""The human's learning-phase demonstration in the navigation game: expert (DBE) or instructive.

Expert (demonstration by expert, docs/theory.md §5): the path that maximises the human's own reward θᵀφ(τ),
found by value iteration; ties go to the lowest action index, so the path is a function of θ.

Instructive (docs/theory.md §7): τ_H = argmax_τ θᵀφ(τ) − η·‖φ_θ − φ(τ)‖², with φ_θ the feature counts
R's MaxEnt model expects under the true θ. The objective depends on a path only through its multiset of
visited states, so the exact argmax needs one representative per distinct multiset, not every path:
`PathCandidates` builds them by a DP over (state, visited multiset) pairs. From the middle of a
10×10 grid, horizon 8 has 102,973 distinct multisets against 385,505 paths, and the candidate set
depends on neither θ nor the RBF centres, so it is built once per process and scored per trial.
The set grows exponentially with the horizon; `beam_instructive_paths` is the approximate search for
longer horizons, and `instructive_objective` lets callers measure its gap to the exact argmax.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

import numpy as np
import torch

from cirl_mujoco.core.irl import trajectory_moments
from cirl_mujoco.core.solvers.mdp import (
    DeterministicMDP,
    expected_future,
    rollout,
    soft_value_iteration,
    value_iteration,
)


def expert_paths(
    mdp: DeterministicMDP, features: torch.Tensor, theta: torch.Tensor, start: torch.Tensor, horizon: int
) -> torch.Tensor:
    """The optimal paths [B, T+1] for rewards φᵀθ (features [B, S, k], θ [B, k]) from start [B]."""
    reward = torch.einsum("bsk,bk->bs", features, theta)
    return rollout(mdp, value_iteration(mdp, reward, horizon).policy, start.to(mdp.device))


def instructive_objective(
    counts: torch.Tensor, theta: torch.Tensor, target: torch.Tensor, eta
) -> torch.Tensor:
    """θᵀφ(τ) − η·‖φ_θ − φ(τ)‖² for counts [..., k] (θ and φ_θ broadcast against them)."""
    return (counts * theta).sum(-1) - eta * ((counts - target) ** 2).sum(-1)


@dataclass(frozen=True, eq=False)
class PathCandidates:
    """One representative path per distinct multiset of visited states (paths of `horizon` steps).

    layers[t] = (parent, state) of the DP nodes after t+1 steps: a node is a distinct (state, visited
    multiset) pair and `parent` indexes the previous layer. The last layer keeps only the first node
    (in DP order, which is deterministic) of each distinct multiset: those are the candidates, and
    `paths` [M, T+1] holds their paths, start included.
    """

    start: int
    horizon: int
    layers: tuple[tuple[torch.Tensor, torch.Tensor], ...]
    paths: torch.Tensor

    @classmethod
    def build(
        cls, mdp: DeterministicMDP, start: int, horizon: int, max_nodes: int = 5_000_000
    ) -> PathCandidates:
        next_state = mdp.next_state.cpu().numpy()
        valid = mdp.valid.cpu().numpy()
        moves = [[int(next_state[s, a]) for a in np.nonzero(valid[s])[0]] for s in range(mdp.num_states)]
        keys: list[tuple[int, tuple[int, ...]]] = [(start, ())]
        layers, total = [], 0
        for step in range(horizon):
            index: dict[tuple[int, tuple[int, ...]], int] = {}
            parent, state = [], []
            for node, (s, visited) in enumerate(keys):
                for nxt in moves[s]:
                    grown = list(visited)
                    bisect.insort(grown, nxt)
                    key = (nxt, tuple(grown))
                    if key not in index:
                        index[key] = len(parent)
                        parent.append(node)
                        state.append(nxt)
            total += len(parent)
            if total > max_nodes:
                raise ValueError(
                    f"exact instructive search needs more than {max_nodes} DP nodes at horizon {horizon} "
                    f"(reached step {step + 1}); use the beam search for horizons this long"
                )
            keys = list(index)
            layers.append((np.asarray(parent, dtype=np.int64), np.asarray(state, dtype=np.int64)))
        first: dict[tuple[int, ...], int] = {}
        for node, (_, visited) in enumerate(keys):
            first.setdefault(visited, node)
        kept = np.fromiter(first.values(), dtype=np.int64)
        layers[-1] = (layers[-1][0][kept], layers[-1][1][kept])
        paths = np.empty((len(kept), horizon + 1), dtype=np.int64)
        nodes = np.arange(len(kept))
        for t in range(horizon - 1, -1, -1):
            parent, state = layers[t]
            paths[:, t + 1] = state[nodes]
            nodes = parent[nodes]
        paths[:, 0] = start
        device = mdp.device
        return cls(
            start=start,
            horizon=horizon,
            layers=tuple(
                (torch.as_tensor(p, device=device), torch.as_tensor(s, device=device)) for p, s in layers
            ),
            paths=torch.as_tensor(paths, device=device),
        )

    def __len__(self) -> int:
        return len(self.paths)

    def feature_counts(self, features: torch.Tensor) -> torch.Tensor:
        """φ(τ) [M, k] of every candidate for one feature map [S, k], summed along the DP tree."""
        counts = torch.zeros(1, features.shape[1], dtype=torch.float64, device=features.device)
        for parent, state in self.layers:
            counts = torch.index_select(counts, 0, parent) + features[state]
        return counts


def maxent_targets(
    mdp: DeterministicMDP,
    features: torch.Tensor,
    theta: torch.Tensor,
    start: torch.Tensor,
    horizon: int,
    rationality: float,
) -> torch.Tensor:
    """φ_θ [B, k]: the feature counts R's MaxEnt model (rationality λ) expects under the true θ."""
    return trajectory_moments(mdp, features, start, theta, horizon, rationality, order=1).mean


def exact_instructive_choice(
    candidates: PathCandidates, features: torch.Tensor, theta: torch.Tensor, target: torch.Tensor, etas
) -> torch.Tensor:
    """Index [B, E] of the argmax candidate for each trial b and each η in `etas` (first among ties)."""
    etas = torch.as_tensor(etas, dtype=torch.float64, device=features.device).reshape(-1)
    if (etas < 0).any():
        raise ValueError(f"η must be ≥ 0, got {etas.tolist()}")
    choice = torch.empty(features.shape[0], len(etas), dtype=torch.int64, device=features.device)
    for b in range(features.shape[0]):
        counts = candidates.feature_counts(features[b])
        gain = counts @ theta[b]
        miss = ((counts - target[b]) ** 2).sum(-1)
        choice[b] = torch.argmax(gain[None, :] - etas[:, None] * miss[None, :], dim=1)
    return choice


def beam_instructive_paths(
    mdp: DeterministicMDP,
    features: torch.Tensor,
    theta: torch.Tensor,
    target: torch.Tensor,
    eta: float,
    start: torch.Tensor,
    horizon: int,
    rationality: float,
    width: int,
) -> torch.Tensor:
    """Approximate instructive paths [B, T+1] by beam search over (state, visited multiset) prefixes.

    A prefix ending in s after t steps with counts φ_p is ranked by the objective of φ_p + G_t(s),
    where G_t(s) are the MaxEnt feature counts still to come from s under θ: an estimate of the
    complete path's counts, so prefixes are compared on the same footing as complete paths.
    Prefixes with the same end state and counts (equal to 1e-9) are merged, keeping the first.
    """
    if eta < 0:
        raise ValueError(f"η must be ≥ 0, got {eta}")
    reward = torch.einsum("bsk,bk->bs", features, theta)
    soft = soft_value_iteration(mdp, reward, horizon, rationality)
    future = expected_future(mdp, soft.policy, features)
    paths = torch.empty(features.shape[0], horizon + 1, dtype=torch.int64, device=mdp.device)
    for b in range(features.shape[0]):
        state = start[b : b + 1].to(mdp.device)
        counts = torch.zeros(1, features.shape[2], dtype=torch.float64, device=mdp.device)
        beam = []
        for t in range(1, horizon + 1):
            node, action = mdp.valid[state].nonzero(as_tuple=True)
            child = mdp.next_state[state[node], action]
            child_counts = counts[node] + features[b, child]
            keep = _first_of_each(child, child_counts)
            node, child, child_counts = node[keep], child[keep], child_counts[keep]
            score = instructive_objective(child_counts + future[t, b, child], theta[b], target[b], eta)
            order = torch.sort(score, descending=True, stable=True).indices[:width]
            state, counts = child[order], child_counts[order]
            beam.append((node[order], state))
        best = 0  # the last layer is sorted by the exact objective (nothing is left to come)
        for t in range(horizon, 0, -1):
            parent, states = beam[t - 1]
            paths[b, t] = states[best]
            best = int(parent[best])
        paths[b, 0] = start[b]
    return paths


def _first_of_each(state: torch.Tensor, counts: torch.Tensor) -> torch.Tensor:
    """Indices of the first occurrence of each distinct (state, counts rounded to 1e-9) row."""
    key = torch.cat([state[:, None].to(torch.float64), torch.round(counts * 1e9)], dim=1)
    _, inverse = torch.unique(key, dim=0, return_inverse=True)
    position = torch.arange(len(state), device=state.device)
    first = torch.full((int(inverse.max()) + 1,), len(state), dtype=torch.int64, device=state.device)
    first = first.scatter_reduce(0, inverse, position, reduce="amin")
    return torch.sort(first).values
