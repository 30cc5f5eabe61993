"""Fitting and scoring human models on H's decisions (play/decisions.py).

Scores. A model's negative log-likelihood is the mean over decisions of −log P(chosen action), in
nats (uniform over |A_H| actions scores log |A_H|); its accuracy is the mean over decisions of how
often its most probable action is the one chosen, ties split evenly (uniform scores 1/|A_H|, and
no model gains by a tie it cannot break).

Boltzmann. P(a) ∝ exp(β · v_a), v the decision's full-information action values scaled by their
spread (agents/finite.softmax_over_range, what the softmax human model plays). The log-likelihood
ℓ(β) = Σ_i [β v_{i,a_i} − log Σ_b exp(β v_{i,b})] is concave in β (a log-sum-exp is convex), so
ℓ'(β) = Σ_i (v_{i,a_i} − E_β[v_i]) falls from positive to negative once, and the maximum-likelihood
β is its root in BETA_BOUNDS; where it has none the bound is the answer and `at_bound` says so (a
participant who never left the best action has β̂ = ∞; one who chose against the values, β̂ < 0).
The standard error is 1/√(−ℓ''(β̂)), −ℓ''(β) = Σ_i Var_β(v_i), the observed Fisher information
(null at a bound, where it says nothing).

Deterministic references. The expert and the rational teacher put probability 1 on one action, so
one departure from it would be an infinite NLL; as robots do (agents/protocol.noisy_likelihood),
each is scored as (1 − ε)·P + ε/|A_H| with ε fitted by maximum likelihood on the same training
decisions as the model it is compared with (ε ≥ EPSILON_MIN): the ε-noisy expert, and the ε-noisy teacher.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq
from scipy.special import logsumexp

BETA_BOUNDS = (1e-3, 1e3)
EPSILON_MIN = 1e-4


def score(log_probs: np.ndarray, action: np.ndarray) -> dict:
    """{"nll", "accuracy"} of per-decision log-distributions [n, A] on the chosen `action` [n]
    (log-probabilities, so a confident model's rare choice is a large number, not log 0)."""
    rows = np.arange(action.size)
    best = log_probs >= log_probs.max(axis=1, keepdims=True) - 1e-12
    hit = best[rows, action] / best.sum(axis=1)
    return {"nll": float(-log_probs[rows, action].mean()), "accuracy": float(hit.mean())}


def boltzmann_log_probs(values: np.ndarray, beta: float) -> np.ndarray:
    """log P(a), P(a) ∝ exp(β · values[a]) per decision (values [n, A] scaled to [−1, 0])."""
    logits = beta * values
    return logits - logsumexp(logits, axis=1, keepdims=True)


def boltzmann_probs(values: np.ndarray, beta: float) -> np.ndarray:
    return np.exp(boltzmann_log_probs(values, beta))


def fit_beta(values: np.ndarray, action: np.ndarray) -> dict:
    """The maximum-likelihood β of decisions (values [n, A], chosen action [n]) in BETA_BOUNDS,
    with its standard error and whether it is at a bound (see the module docstring)."""
    chosen = values[np.arange(action.size), action]

    def slope(beta: float) -> float:
        return float((chosen - (boltzmann_probs(values, beta) * values).sum(axis=1)).sum())

    low, high = BETA_BOUNDS
    if slope(high) >= 0:
        beta, at_bound = high, "upper"
    elif slope(low) <= 0:
        beta, at_bound = low, "lower"
    else:
        beta, at_bound = brentq(slope, low, high, xtol=1e-10, rtol=1e-12), None
    probs = boltzmann_probs(values, beta)
    mean = (probs * values).sum(axis=1)
    information = float((probs * values**2).sum(axis=1).sum() - (mean**2).sum())
    se = float(1.0 / np.sqrt(information)) if information > 0 and at_bound is None else None
    return {"beta": float(beta), "beta_se": se, "at_bound": at_bound}


def fit_epsilon(probs: np.ndarray, action: np.ndarray) -> float:
    """The maximum-likelihood ε ≥ EPSILON_MIN of (1 − ε)·probs + ε/|A| on the chosen actions: the
    log-likelihood is concave in ε, so its slope's root (or a bound)."""
    p = probs[np.arange(action.size), action]
    uniform = 1.0 / probs.shape[1]

    def slope(eps: float) -> float:
        return float(((uniform - p) / (p + eps * (uniform - p))).sum())

    if slope(EPSILON_MIN) <= 0:
        return EPSILON_MIN
    if slope(1.0) >= 0:
        return 1.0
    return float(brentq(slope, EPSILON_MIN, 1.0, xtol=1e-12))


def smoothed_log_probs(probs: np.ndarray, epsilon: float) -> np.ndarray:
    """log of (1 − ε)·probs + ε/|A| (finite for ε > 0)."""
    return np.log((1.0 - epsilon) * probs + epsilon / probs.shape[1])
