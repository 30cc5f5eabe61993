"""Human models fitted from play (`cirl-mujoco fit-human`, play/fit.py), played as `fitted:OUT`.

OUT, the fit's JSON, is the model: with model "boltzmann" the softmax human (agents/imperfect.
SoftmaxExpertHuman) at the pooled β, which means the same on every finite game (β is in units of
the spread of H's action values); with model "bc" the pooled behaviour-cloned policy (play/bc.py),
which plays only the task it was fitted on (its spec hash is checked where the task is known, its
game's shape always). Fitted models are data, not code: loading one runs nothing, so they play in
the runner's process like the built-ins, and the results store keys their rows by a hash of the
file (`fingerprint`), so a refit under the same path is scored afresh. They join the population as
`population+fitted:OUT[+fitted:OUT2...]` (agents/population.py).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from cirl_mujoco.agents.protocol import HumanInfo, Observation
from cirl_mujoco.errors import UserError

PREFIX = "fitted:"


def is_fitted(name: str) -> bool:
    return isinstance(name, str) and name.startswith(PREFIX)


def path_of(name: str) -> Path:
    path = name[len(PREFIX):]
    if not path:
        raise UserError("fitted: needs the path of a fit-human result, e.g. --human fitted:out/fit.json")
    return Path(path)


def _bytes(name: str) -> bytes:
    path = path_of(name)
    try:
        return path.read_bytes()
    except OSError as err:
        raise UserError(f"cannot read the fitted human model {path}: {err.strerror or err}") from None


def fingerprint(name: str) -> str:
    """16 hex digits of the fit file's bytes (what the results store keys a fitted model's rows by)."""
    return hashlib.sha256(_bytes(name)).hexdigest()[:16]


def load(name: str) -> dict:
    """The fit `fitted:OUT` names, checked to be one fit-human wrote; else a one-line UserError."""
    path = path_of(name)
    try:
        fit = json.loads(_bytes(name).decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise UserError(f"{path} is not a fit-human result (not JSON: {err})") from None
    if not isinstance(fit, dict) or fit.get("experiment") != "fit-human" or fit.get("model") not in ("boltzmann", "bc"):
        raise UserError(f"{path} is not a fit-human result (no \"experiment\": \"fit-human\" with a model)")
    pooled = fit.get("pooled")
    beta = pooled.get("beta") if isinstance(pooled, dict) else None
    if not isinstance(beta, (int, float)) or isinstance(beta, bool) or not 0 < beta < float("inf"):
        raise UserError(f"{path}: its pooled β is missing or not a number > 0")
    if fit["model"] == "bc" and not isinstance(pooled.get("network"), dict):
        raise UserError(f"{path}: a bc fit without its network")
    return fit


def fitted_human(name: str):
    """The human model `fitted:OUT` plays (see the module docstring)."""
    fit = load(name)
    if fit["model"] == "boltzmann":
        from cirl_mujoco.agents.imperfect import SoftmaxExpertHuman

        return SoftmaxExpertHuman(float(fit["pooled"]["beta"]))
    return ClonedHuman(fit["pooled"]["network"], str(path_of(name)))


class ClonedHuman:
    """Plays the behaviour-cloned policy's P(a_H | t, s, θ), drawing from its own seeded stream."""

    def __init__(self, network: dict, source: str):
        self.network, self.source = network, source

    def reset(self, info: HumanInfo) -> None:
        from cirl_mujoco.play import bc

        game, fitted_on = info.game, self.network.get("task")
        if info.task != fitted_on:
            raise UserError(f"the fitted human {self.source} was cloned from play of {fitted_on}; it plays that "
                            f"task only, not {info.task}")
        if bc.game_shape(game) != self.network.get("shape"):
            raise UserError(f"the fitted human {self.source} was cloned from a {fitted_on} of another shape "
                            f"({self.network.get('shape')}, now {bc.game_shape(game)}): refit it")
        inputs = bc.features(game, np.zeros(1, int), np.zeros(1, int), np.zeros(1, int),
                             np.zeros((1, game.num_human_actions))).shape[1]
        try:
            self.policy = bc.BCPolicy.from_json(self.network, inputs, game.num_human_actions)
        except (KeyError, TypeError, ValueError) as err:
            raise UserError(f"the fitted human {self.source}: {err}") from None
        self.game, self.theta = game, info.theta_index
        self.rng = np.random.default_rng(np.random.SeedSequence(info.seed, spawn_key=(0x4643,)))

    def distribution(self, observation: Observation) -> np.ndarray:
        """P(a_H) at this step (one-hot on 0 where no state was read back or past the horizon)."""
        from cirl_mujoco.play import bc
        from cirl_mujoco.play.decisions import scaled_values

        t, s, game = observation.t, observation.state, self.game
        if s is None or t >= game.horizon:
            return np.eye(game.num_human_actions)[0]
        values = scaled_values(game, t, s, self.theta)[None]
        return self.policy.probs(bc.features(game, np.array([t]), np.array([s]), np.array([self.theta]), values))[0]

    def act(self, observation: Observation) -> int:
        probs = self.distribution(observation)
        return int(self.rng.choice(probs.size, p=probs / probs.sum()))
