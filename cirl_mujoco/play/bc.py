"""A θ-conditioned behaviour-cloned human policy for one finite game, in torch.

π(a_H | t, s, θ) = softmax(MLP(x)), x the decision's features: one-hot step t and state s, θ's
coordinates in the game's Θ scaled to [0, 1] (and θ's one-hot where Θ has at most THETA_ONE_HOT
points, as ChefWorld's recipes, whose indices are names, not magnitudes), and H's full-information
action values at the decision scaled by their spread to [−1, 0] (play/decisions.scaled_values).
The values are what make it θ-conditioned across a large Θ (the office's 1,001 θ, each seen a few
times at most): what θ asks of H enters as the same numbers the Boltzmann model uses, and the
network learns how this participant turns them into choices, which need not be a softmax (a
participant who always adds one ingredient first, say).

Trained by full-batch Adam on the negative log-likelihood with weight decay, from a seeded
initialisation on the device asked for (default CPU; the same seed on the CPU gives the same
weights bit for bit). Weights are kept as JSON lists of float32 values, which read back exactly,
so a fitted model is data that runs no code when loaded (unlike a torch pickle).
"""

from __future__ import annotations

import numpy as np
import torch

THETA_ONE_HOT = 32
HIDDEN = 64
STEPS = 400
LEARNING_RATE = 0.01
WEIGHT_DECAY = 1e-3


def game_shape(game) -> dict:
    return {"horizon": game.horizon, "states": game.num_states, "theta": game.num_theta,
            "actions": game.num_human_actions}


def features(game, t: np.ndarray, s: np.ndarray, k: np.ndarray, values: np.ndarray) -> np.ndarray:
    """The network's input [n, F] for decisions (t, s, k) with scaled action values [n, A]."""
    coords = np.asarray(game.theta_values, dtype=np.float64).reshape(game.num_theta, -1)
    span = coords.max(axis=0) - coords.min(axis=0)
    scaled = np.divide(coords - coords.min(axis=0), span, out=np.zeros_like(coords), where=span > 0)
    parts = [np.eye(game.horizon)[t], np.eye(game.num_states)[s], scaled[k]]
    if game.num_theta <= THETA_ONE_HOT:
        parts.append(np.eye(game.num_theta)[k])
    parts.append(values)
    return np.concatenate(parts, axis=1)


def _network(inputs: int, actions: int, hidden: int) -> torch.nn.Module:
    return torch.nn.Sequential(torch.nn.Linear(inputs, hidden), torch.nn.Tanh(), torch.nn.Linear(hidden, actions))


class BCPolicy:
    """The network and what it was built for: `probs(x)` gives P(a_H) per row of features."""

    def __init__(self, network: torch.nn.Module):
        self.network = network.to(dtype=torch.float32, device="cpu").eval()

    @classmethod
    def train(cls, x: np.ndarray, action: np.ndarray, actions: int, seed: int = 0, device: str = "cpu",
              hidden: int = HIDDEN) -> BCPolicy:
        """Fit to decisions with features `x` [n, F] and chosen `action` [n] of `actions` actions.
        On the CPU in one thread: a network this small trains ten times faster so on a shared
        machine than in two contending ones, and its weights do not depend on the core count."""
        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            with torch.random.fork_rng(devices=[]):
                torch.manual_seed(seed)
                network = _network(x.shape[1], actions, hidden)
            network = network.to(device)
            inputs = torch.as_tensor(x, dtype=torch.float32, device=device)
            target = torch.as_tensor(action, dtype=torch.int64, device=device)
            optimiser = torch.optim.Adam(network.parameters(), lr=LEARNING_RATE, weight_decay=WEIGHT_DECAY)
            for _ in range(STEPS):
                optimiser.zero_grad()
                loss = torch.nn.functional.cross_entropy(network(inputs), target)
                loss.backward()
                optimiser.step()
        finally:
            torch.set_num_threads(threads)
        return cls(network)

    def probs(self, x: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            logits = self.network(torch.as_tensor(x, dtype=torch.float32))
            return torch.softmax(logits.double(), dim=1).numpy()

    def to_json(self) -> dict:
        return {"hidden": self.network[0].out_features,
                "weights": {k: v.tolist() for k, v in self.network.state_dict().items()}}

    @classmethod
    def from_json(cls, data: dict, inputs: int, actions: int) -> BCPolicy:
        """The policy kept by `to_json`; ValueError where its weights do not fit the game."""
        network = _network(inputs, actions, int(data["hidden"]))
        state = {k: torch.as_tensor(v, dtype=torch.float32) for k, v in data["weights"].items()}
        expected = {k: tuple(v.shape) for k, v in network.state_dict().items()}
        if {k: tuple(v.shape) for k, v in state.items()} != expected:
            raise ValueError(f"its weights are not those of a {inputs}-input, {actions}-action network")
        network.load_state_dict(state)
        return cls(network)

