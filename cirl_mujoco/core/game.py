"""The finite CIRL game M = (S, A_H, A_R, T, Θ, R, P0, γ) over a finite horizon (docs/theory.md §1).

Everything the solvers, belief updates and ACIRL tools compute is a function of these tensors, so
they are validated once, here, with errors that name the offending field. Θ is finite: a continuous
parameter space is represented by a grid whose points are kept in ``theta_values`` so that means and
intervals over Θ can be reported in the parameter's own units.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

_PROB_TOL = 1e-8


class GameSpecError(ValueError):
    """A CIRL game's tensors are inconsistent; the message names the field."""


def _names(given: Sequence[str] | None, count: int, prefix: str, field_name: str) -> tuple[str, ...]:
    if given is None:
        return tuple(f"{prefix}{i}" for i in range(count))
    names = tuple(str(n) for n in given)
    if len(names) != count:
        raise GameSpecError(f"{field_name}: {len(names)} names for {count} entries")
    return names


@dataclass(frozen=True, eq=False)
class CIRLGame:
    """A finite two-player CIRL game with identical payoffs.

    transition[s, a_H, a_R, s']  probability of s' after both act in s
    reward[s, a_H, a_R, θ]       shared reward, indexed by the human's private parameter
    initial[s, θ]                the joint P0 (the prior over θ is its marginal; common knowledge)
    discount                     γ in [0, 1]
    horizon                      number of decision steps; the return is Σ_{t<horizon} γ^t r_t
    theta_values                 optional coordinates of each θ (shape [K] or [K, d]); default 0..K-1
    """

    transition: np.ndarray
    reward: np.ndarray
    initial: np.ndarray
    discount: float
    horizon: int
    theta_values: np.ndarray | None = None
    state_names: Sequence[str] | None = None
    human_action_names: Sequence[str] | None = None
    robot_action_names: Sequence[str] | None = None

    def __post_init__(self):
        set_ = object.__setattr__
        T = np.asarray(self.transition, dtype=np.float64)
        R = np.asarray(self.reward, dtype=np.float64)
        P0 = np.asarray(self.initial, dtype=np.float64)
        if T.ndim != 4:
            raise GameSpecError(f"transition: expected 4 axes [s, a_H, a_R, s'], got shape {T.shape}")
        n_s, n_h, n_r, n_s2 = T.shape
        if n_s2 != n_s:
            raise GameSpecError(f"transition: next-state axis has {n_s2} entries for {n_s} states")
        if min(T.shape) < 1:
            raise GameSpecError(f"transition: empty axis in shape {T.shape}")
        if not np.all(np.isfinite(T)) or T.min() < 0:
            raise GameSpecError("transition: entries must be finite and non-negative")
        sums = T.sum(axis=-1)
        if np.max(np.abs(sums - 1.0)) > _PROB_TOL:
            s, h, r = np.unravel_index(np.argmax(np.abs(sums - 1.0)), sums.shape)
            raise GameSpecError(
                f"transition: T[{s}, {h}, {r}, :] sums to {sums[s, h, r]:.6g}, not 1"
            )
        if R.ndim != 4 or R.shape[:3] != (n_s, n_h, n_r):
            raise GameSpecError(
                f"reward: expected shape ({n_s}, {n_h}, {n_r}, |Θ|) matching transition, got {R.shape}"
            )
        n_theta = R.shape[3]
        if n_theta < 1:
            raise GameSpecError("reward: Θ axis is empty")
        if not np.all(np.isfinite(R)):
            raise GameSpecError("reward: entries must be finite")
        if P0.shape != (n_s, n_theta):
            raise GameSpecError(f"initial: expected shape ({n_s}, {n_theta}) = (|S|, |Θ|), got {P0.shape}")
        if not np.all(np.isfinite(P0)) or P0.min() < 0:
            raise GameSpecError("initial: entries must be finite and non-negative")
        if abs(P0.sum() - 1.0) > _PROB_TOL:
            raise GameSpecError(f"initial: P0 sums to {P0.sum():.6g}, not 1")
        gamma = float(self.discount)
        if not 0.0 <= gamma <= 1.0:
            raise GameSpecError(f"discount: γ = {gamma} is outside [0, 1]")
        if isinstance(self.horizon, bool) or int(self.horizon) != self.horizon or self.horizon < 1:
            raise GameSpecError(f"horizon: must be an integer ≥ 1, got {self.horizon!r}")
        if self.theta_values is None:
            theta_values = np.arange(n_theta, dtype=np.float64)
        else:
            theta_values = np.asarray(self.theta_values, dtype=np.float64)
            if theta_values.ndim not in (1, 2) or theta_values.shape[0] != n_theta:
                raise GameSpecError(
                    f"theta_values: expected {n_theta} rows (one per θ), got shape {theta_values.shape}"
                )
        for arr in (T, R, P0, theta_values):
            arr.setflags(write=False)
        set_(self, "transition", T)
        set_(self, "reward", R)
        set_(self, "initial", P0)
        set_(self, "discount", gamma)
        set_(self, "horizon", int(self.horizon))
        set_(self, "theta_values", theta_values)
        set_(self, "state_names", _names(self.state_names, n_s, "s", "state_names"))
        set_(self, "human_action_names", _names(self.human_action_names, n_h, "h", "human_action_names"))
        set_(self, "robot_action_names", _names(self.robot_action_names, n_r, "r", "robot_action_names"))

    @property
    def num_states(self) -> int:
        return self.transition.shape[0]

    @property
    def num_human_actions(self) -> int:
        return self.transition.shape[1]

    @property
    def num_robot_actions(self) -> int:
        return self.transition.shape[2]

    @property
    def num_theta(self) -> int:
        return self.reward.shape[3]

    @property
    def prior(self) -> np.ndarray:
        """Marginal prior over θ, P(θ) = Σ_s P0(s, θ)."""
        return self.initial.sum(axis=0)

    def summary(self) -> dict:
        return {
            "states": self.num_states,
            "human_actions": self.num_human_actions,
            "robot_actions": self.num_robot_actions,
            "theta": self.num_theta,
            "horizon": self.horizon,
            "discount": self.discount,
        }
