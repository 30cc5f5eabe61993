"""Apprenticeship CIRL (docs/theory.md §5): a learning round where H acts, then deployment where R acts.

The tools here are exact on the game's finite Θ and work on any `CIRLGame` with that structure:
round 0 is the learning round (only H's action matters: rewards and transitions do not depend on
a_R in the states P0 can start in), rounds 1..horizon-1 are deployment (only R's action matters).

A human *decision rule* is an array rule[s, θ, a_H] of action probabilities for round 0. From it:
- `robot_best_response` is R's optimal reply: after seeing (s0, a_H) it updates its belief by
  Bayes' rule and, by Theorem 2, plays the optimal policy of the MDP whose reward is the posterior
  mean of R. Classic IRL is the robot best response to the expert rule π_E.
- `human_best_response` is H's optimal reply to a robot policy: for each θ, the a_H that maximises
  its immediate reward plus the deployment value R's response to a_H earns under that θ.
So br(π_E) and br(br(π_E)) are computed, never written down.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cirl_mujoco.core.belief import Belief
from cirl_mujoco.core.game import CIRLGame, GameSpecError

_TIE_TOL = 1e-12
ROBOT_NOOP = 0  # R's action in the learning round, and H's in deployment: any index is equivalent


def check_apprenticeship(game: CIRLGame) -> None:
    """Raise GameSpecError unless round 0 is H's alone and later rounds are R's alone."""
    start = np.flatnonzero(game.initial.sum(axis=1) > 0)
    T, R = game.transition, game.reward
    for s in start:
        if not (np.allclose(R[s], R[s, :, :1]) and np.allclose(T[s], T[s, :, :1])):
            raise GameSpecError(f"apprenticeship: start state {game.state_names[s]} depends on a_R")
    reachable = _reachable_after_learning(game)
    for s in np.flatnonzero(reachable):
        if not (np.allclose(R[s], R[s, :1]) and np.allclose(T[s], T[s, :1])):
            raise GameSpecError(f"apprenticeship: deployment state {game.state_names[s]} depends on a_H")


def _reachable_after_learning(game: CIRLGame) -> np.ndarray:
    """States with positive probability at some round t ≥ 1 under any actions."""
    T = game.transition
    frontier = game.initial.sum(axis=1) > 0
    seen = np.zeros(game.num_states, dtype=bool)
    for _ in range(game.horizon - 1):
        frontier = (T[frontier].sum(axis=(0, 1, 2)) > 0) & ~seen
        seen |= frontier
        if not frontier.any():
            break
    return seen


def _argmax_rule(values: np.ndarray, preference: np.ndarray | None) -> np.ndarray:
    """One-hot (or tie-split) rule over the last axis of `values`.

    Ties within _TIE_TOL (relative) go to the first action in `preference` (a priority order of
    action indices); with no preference they split uniformly, which is the unbiased choice.
    """
    best = values.max(axis=-1, keepdims=True)
    tied = values >= best - _TIE_TOL * np.maximum(1.0, np.abs(best))
    if preference is None:
        return tied / tied.sum(axis=-1, keepdims=True)
    rank = np.empty(values.shape[-1], dtype=np.int64)
    rank[np.asarray(preference)] = np.arange(len(preference))
    masked_rank = np.where(tied, rank, np.iinfo(np.int64).max)
    choice = masked_rank.argmin(axis=-1)
    return np.eye(values.shape[-1])[choice]


def expert_rule(game: CIRLGame, tie_preference: list[int] | None = None) -> np.ndarray:
    """Demonstration by expert π_E: H maximises its immediate reward, ignoring what R learns."""
    immediate = np.moveaxis(game.reward[:, :, ROBOT_NOOP, :], 1, 2)  # [s, θ, a_H]
    return _argmax_rule(immediate, _preference(game, tie_preference))


def _preference(game: CIRLGame, tie_preference):
    if tie_preference is None:
        return None
    pref = [int(a) for a in tie_preference]
    if sorted(pref) != list(range(game.num_human_actions)):
        raise GameSpecError(f"tie_preference: must order every human action once, got {pref}")
    return np.asarray(pref)


@dataclass(frozen=True)
class RobotPolicy:
    """R's deployment behaviour for every possible learning-round observation (s0, a_H).

    beliefs[(s0, a_H)] is R's posterior; plans[(s0, a_H)] is an int array [horizon-1, S] of robot
    actions (the optimal policy of the posterior-mean MDP). An observation the assumed human rule
    gives probability zero leaves R at its prior: any reply is optimal there, and the prior is the
    one that assumes least.
    """

    beliefs: dict
    plans: dict

    def action(self, s0: int, a_h: int, t: int, s: int) -> int:
        return int(self.plans[(s0, a_h)][t - 1, s])


def posterior(game: CIRLGame, rule: np.ndarray, s0: int, a_h: int) -> Belief:
    """R's belief after seeing H play a_h in start state s0, under the decision rule `rule`."""
    prior = Belief.from_probs(game.initial[s0])
    return prior.update_with_probs(rule[s0, :, a_h])


def state_likelihood(game: CIRLGame, rule: np.ndarray, s0: int, s1: int) -> np.ndarray:
    """P(s1 | s0, θ) under the rule: what R learns from seeing the world state H's action produced.

    In physics R does not see a_H itself but the state it left behind; where the transition is
    deterministic and one-to-one (the office game) this is the likelihood of a_H.
    """
    return rule[s0] @ game.transition[s0, :, ROBOT_NOOP, s1]


def deployment_plan(game: CIRLGame, belief: Belief) -> np.ndarray:
    """Theorem 2: optimal deployment policy of the MDP with reward E_b[R] (ties: lowest index)."""
    reward = np.tensordot(game.reward[:, ROBOT_NOOP, :, :], belief.probs, axes=(2, 0))  # [s, a_R]
    T = game.transition[:, ROBOT_NOOP]  # [s, a_R, s']
    steps = game.horizon - 1
    plan = np.zeros((steps, game.num_states), dtype=np.int64)
    value = np.zeros(game.num_states)
    for k in reversed(range(steps)):
        q = reward + game.discount * T @ value
        plan[k] = q.argmax(axis=1)
        value = q.max(axis=1)
    return plan


def robot_best_response(game: CIRLGame, rule: np.ndarray) -> RobotPolicy:
    """R's optimal deployment reply to a human who plays the decision rule `rule` in round 0."""
    check_apprenticeship(game)
    _check_rule(game, rule)
    beliefs, plans = {}, {}
    for s0 in np.flatnonzero(game.initial.sum(axis=1) > 0):
        for a_h in range(game.num_human_actions):
            likelihood = rule[s0, :, a_h] * game.initial[s0]
            belief = posterior(game, rule, s0, a_h) if likelihood.any() else Belief.from_probs(game.initial[s0])
            beliefs[(int(s0), a_h)] = belief
            plans[(int(s0), a_h)] = deployment_plan(game, belief)
    return RobotPolicy(beliefs=beliefs, plans=plans)


def _check_rule(game: CIRLGame, rule: np.ndarray) -> None:
    expected = (game.num_states, game.num_theta, game.num_human_actions)
    if rule.shape != expected:
        raise GameSpecError(f"decision rule: expected shape {expected}, got {rule.shape}")
    if np.any(rule < 0) or np.max(np.abs(rule.sum(axis=-1) - 1)) > 1e-9:
        raise GameSpecError("decision rule: each rule[s, θ, :] must be a probability vector")


def deployment_values(game: CIRLGame, plan: np.ndarray) -> np.ndarray:
    """Value under each θ of following `plan` from round 1: array [S, Θ] at round 1."""
    T = game.transition[:, ROBOT_NOOP]
    R = game.reward[:, ROBOT_NOOP]  # [s, a_R, θ]
    states = np.arange(game.num_states)
    value = np.zeros((game.num_states, game.num_theta))
    for k in reversed(range(plan.shape[0])):
        a = plan[k]
        value = R[states, a] + game.discount * T[states, a] @ value
    return value


def human_action_values(game: CIRLGame, robot: RobotPolicy) -> np.ndarray:
    """Q_H[s0, θ, a_H]: H's return from playing a_H in s0 when R replies with `robot`."""
    T0 = game.transition[:, :, ROBOT_NOOP]  # [s, a_H, s']
    q = np.full((game.num_states, game.num_theta, game.num_human_actions), -np.inf)
    for (s0, a_h), plan in robot.plans.items():
        future = T0[s0, a_h] @ deployment_values(game, plan)  # [θ]
        q[s0, :, a_h] = game.reward[s0, a_h, ROBOT_NOOP] + game.discount * future
    return q


def human_best_response(
    game: CIRLGame, robot: RobotPolicy, tie_preference: list[int] | None = None
) -> np.ndarray:
    """H's optimal decision rule given R's deployment reply to each of its actions."""
    q = human_action_values(game, robot)
    rule = _argmax_rule(np.where(np.isfinite(q), q, 0.0), _preference(game, tie_preference))
    unreachable = ~np.isfinite(q).any(axis=-1)
    rule[unreachable] = np.eye(game.num_human_actions)[0]  # start states P0 never uses
    return rule


def best_response_chain(
    game: CIRLGame, tie_preference: list[int] | None = None
) -> tuple[np.ndarray, RobotPolicy, np.ndarray]:
    """(π_E, br(π_E), br(br(π_E))): the expert, classic IRL's robot, and H's best response to it."""
    expert = expert_rule(game, tie_preference)
    irl_robot = robot_best_response(game, expert)
    return expert, irl_robot, human_best_response(game, irl_robot, tie_preference)


def pair_value(game: CIRLGame, rule: np.ndarray, robot: RobotPolicy) -> float:
    """Expected return under P0 of H playing `rule` and R replying with `robot`."""
    q = human_action_values(game, robot)
    q = np.where(np.isfinite(q), q, 0.0)
    return float(np.sum(game.initial[:, :, None] * rule * q))


@dataclass(frozen=True)
class Interval:
    action: int
    theta_from: float
    theta_to: float


def rule_intervals(game: CIRLGame, rule: np.ndarray, s0: int, values: np.ndarray | None = None) -> list[Interval]:
    """A deterministic rule over a 1-D Θ as maximal θ intervals in increasing order.

    Where `values` (Q[θ, a_H] that the rule maximises) are affine in θ, each switching point is the
    exact crossing of the two actions' lines; otherwise it is the midpoint of the neighbouring grid
    points, which is within the grid resolution.
    """
    theta = np.asarray(game.theta_values, dtype=np.float64)
    if theta.ndim != 1 or np.any(np.diff(theta) <= 0):
        raise GameSpecError("rule_intervals: needs a 1-D increasing theta grid")
    choice = rule[s0].argmax(axis=-1)
    if np.any(rule[s0].max(axis=-1) < 1.0):
        raise GameSpecError("rule_intervals: the rule splits ties at some θ; intervals need one action per θ")
    lines = _affine_fit(theta, values) if values is not None else None
    intervals, start = [], float(theta[0])
    for i in np.flatnonzero(choice[1:] != choice[:-1]):
        a, b = choice[i], choice[i + 1]
        cut = 0.5 * (theta[i] + theta[i + 1])
        if lines is not None and lines[a][0] != lines[b][0]:
            crossing = (lines[b][1] - lines[a][1]) / (lines[a][0] - lines[b][0])
            if theta[i] <= crossing <= theta[i + 1]:
                cut = float(crossing)
        intervals.append(Interval(int(a), start, float(cut)))
        start = float(cut)
    intervals.append(Interval(int(choice[-1]), start, float(theta[-1])))
    return intervals


def _affine_fit(theta: np.ndarray, values: np.ndarray):
    """Per action (slope, intercept) if every column of values[θ, a] is affine in θ, else None."""
    design = np.stack([theta, np.ones_like(theta)], axis=1)
    coef, *_ = np.linalg.lstsq(design, values, rcond=None)
    scale = max(1.0, float(np.abs(values).max()))
    if np.max(np.abs(design @ coef - values)) > 1e-9 * scale:
        return None
    return [(float(coef[0, a]), float(coef[1, a])) for a in range(values.shape[1])]
