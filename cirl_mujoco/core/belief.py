"""The robot's belief over Θ, kept in log space.

Repeated Bayesian updates with sharp human models (an expert rules out most of Θ in one step)
underflow in probability space; in log space a ruled-out θ is exactly -inf and the rest stay
representable. An observation that rules out every θ of the support is a modelling error (the human
did something the assumed model says is impossible) and is raised as such, never turned into NaN.
"""

from __future__ import annotations

import numpy as np


class ImpossibleObservationError(ValueError):
    """Every θ in the belief's support assigns zero probability to what was observed."""


class Belief:
    """A distribution over the finite Θ of a game, stored as normalised log-probabilities."""

    __slots__ = ("_log",)

    def __init__(self, log_probs: np.ndarray):
        log_probs = np.asarray(log_probs, dtype=np.float64)
        if log_probs.ndim != 1 or log_probs.size == 0:
            raise ValueError(f"belief: expected a non-empty vector, got shape {log_probs.shape}")
        if not (log_probs < np.inf).all():  # false for NaN and for +inf, in one pass
            raise ValueError("belief: log-probabilities must not be NaN or +inf")
        self._normalise(log_probs)

    def _normalise(self, log_probs: np.ndarray) -> None:
        top = log_probs.max()
        if top == -np.inf:
            raise ValueError("belief: every θ has probability zero")
        normaliser = top + np.log(np.exp(log_probs - top).sum())
        self._log = log_probs - normaliser
        self._log.setflags(write=False)

    @classmethod
    def _checked(cls, log_probs: np.ndarray) -> Belief:
        """A belief from log-probabilities already known to be a float vector free of NaN and +inf
        (a posterior of two checked terms): the hot path of every update, checks not repeated."""
        belief = cls.__new__(cls)
        belief._normalise(log_probs)
        return belief

    @classmethod
    def from_probs(cls, probs: np.ndarray) -> Belief:
        probs = np.asarray(probs, dtype=np.float64)
        if np.any(probs < 0) or not np.all(np.isfinite(probs)):
            raise ValueError("belief: probabilities must be finite and non-negative")
        with np.errstate(divide="ignore"):
            return cls(np.log(probs))

    @classmethod
    def uniform(cls, size: int) -> Belief:
        return cls(np.zeros(size))

    @property
    def log_probs(self) -> np.ndarray:
        return self._log

    @property
    def probs(self) -> np.ndarray:
        return np.exp(self._log)

    def __len__(self) -> int:
        return self._log.size

    def mean(self, theta_values: np.ndarray) -> np.ndarray | float:
        """E_b[θ] in the coordinates of ``theta_values`` (shape [K] or [K, d])."""
        values = np.asarray(theta_values, dtype=np.float64)
        m = np.tensordot(self.probs, values, axes=(0, 0))
        return float(m) if np.ndim(m) == 0 else m

    def update(self, log_likelihood: np.ndarray) -> Belief:
        """Posterior b'(θ) ∝ b(θ)·L(θ), given log L(θ) = log P(observation | θ)."""
        log_likelihood = np.asarray(log_likelihood, dtype=np.float64)
        if log_likelihood.shape != self._log.shape:
            raise ValueError(
                f"belief update: likelihood has shape {log_likelihood.shape}, belief {self._log.shape}"
            )
        if not (log_likelihood < np.inf).all():
            raise ValueError("belief update: log-likelihood must not be NaN or +inf")
        posterior = self._log + log_likelihood
        if posterior.max() == -np.inf:
            raise ImpossibleObservationError(
                "the observation has probability zero under every θ the belief allows"
            )
        return Belief._checked(posterior)

    def update_with_probs(self, likelihood: np.ndarray) -> Belief:
        """As `update`, for a likelihood given in probability space (zeros allowed)."""
        likelihood = np.asarray(likelihood, dtype=np.float64)
        if not (likelihood >= 0).all():  # false for a negative and for NaN
            raise ValueError("belief update: likelihoods must be non-negative numbers (not NaN)")
        # log 0 = -inf without a warning, and without errstate's cost on this hot path
        positive = likelihood > 0
        return self.update(np.log(likelihood, out=np.full(likelihood.shape, -np.inf), where=positive))
