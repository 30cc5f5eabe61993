"""Independent references for the CIRL solvers: random games, exact policy evaluation, brute force.

Nothing here uses α-vectors, beliefs over supports or pruning: policies are evaluated by recursion
over what the policy object says it does, and optima are found by enumerating every robot
conditional plan and evaluating the human's response to it.
"""

import itertools

import numpy as np
from hypothesis import strategies as st

from cirl_mujoco.core import Belief, CIRLGame
from cirl_mujoco.core.random_games import stochastic_game


@st.composite
def small_games(draw, max_states=3, max_human=3, max_robot=2, max_theta=3, max_horizon=3):
    """Random finite CIRL games: sparse T, signed R, P0 with zeros, any γ in [0, 1]."""
    n_s = draw(st.integers(1, max_states))
    n_h = draw(st.integers(1, max_human))
    n_r = draw(st.integers(1, max_robot))
    k = draw(st.integers(1, max_theta))
    horizon = draw(st.integers(1, max_horizon))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    T = rng.random((n_s, n_h, n_r, n_s)) * (rng.random((n_s, n_h, n_r, n_s)) < 0.6)
    T[..., 0] += T.sum(axis=-1) == 0
    T /= T.sum(axis=-1, keepdims=True)
    R = rng.normal(size=(n_s, n_h, n_r, k)).round(draw(st.sampled_from([1, 3, 12])))
    P0 = rng.random((n_s, k)) * (rng.random((n_s, k)) < 0.7)
    P0[0, 0] += P0.sum() == 0
    P0 /= P0.sum()
    gamma = draw(st.sampled_from([0.0, 0.5, 0.9, 1.0]))
    return CIRLGame(T, R, P0, gamma, horizon)


def random_game(seed, n_s=3, n_h=3, n_r=2, k=3, horizon=3, gamma=0.9):
    """A dense random game (every transition stochastic over all states, rewards in [0, 1))."""
    return stochastic_game(seed, n_s, n_h, n_r, k, horizon, gamma)


def policy_return(result, game):
    """Exact expected return of `result.policy` as the episode loop plays it: R acts on (t, s, b), H of
    type θ draws from π_H(· | t, s, b, θ), R updates b with what H did, and the next step goes on
    from the belief update_belief returned."""

    def go(t, s, belief, k):
        if t == game.horizon:
            return 0.0
        a_r = result.policy.robot_action(t, s, belief)
        total = 0.0
        for a_h, p in enumerate(result.policy.human_distribution(t, s, belief, k)):
            if p == 0:
                continue
            posterior = result.policy.update_belief(t, s, belief, a_h)
            future = sum(
                game.transition[s, a_h, a_r, s2] * go(t + 1, s2, posterior, k)
                for s2 in np.flatnonzero(game.transition[s, a_h, a_r])
            )
            total += p * (game.reward[s, a_h, a_r, k] + game.discount * future)
        return total

    value = 0.0
    for s in np.flatnonzero(game.initial.sum(axis=1) > 0):
        belief = Belief.from_probs(game.initial[s])
        value += sum(game.initial[s, k] * go(0, s, belief, k) for k in np.flatnonzero(game.initial[s]))
    return value


def conditional_plans(game, t, s):
    """Every robot conditional plan from (t, s): a robot action and a sub-plan for each observation
    (a_H, s') that action allows; None once the horizon is reached."""
    if t == game.horizon:
        yield None
        return
    for a_r in range(game.num_robot_actions):
        observations = [
            (a_h, int(s2))
            for a_h in range(game.num_human_actions)
            for s2 in np.flatnonzero(game.transition[s, a_h, a_r])
        ]
        subplans = [list(conditional_plans(game, t + 1, s2)) for _, s2 in observations]
        for children in itertools.product(*subplans):
            yield a_r, dict(zip(observations, children, strict=True))


def plan_return(game, plan, t, s, k, beta=None):
    """The human's expected return for type θ_k under a robot plan: it best-responds to the plan
    (beta None), or plays softmax(β·Q) with Q its action values under the plan."""
    if plan is None:
        return 0.0
    a_r, children = plan
    q = np.array(
        [
            game.reward[s, a_h, a_r, k]
            + game.discount
            * sum(
                game.transition[s, a_h, a_r, s2] * plan_return(game, children[(a_h, int(s2))], t + 1, s2, k, beta)
                for s2 in np.flatnonzero(game.transition[s, a_h, a_r])
            )
            for a_h in range(game.num_human_actions)
        ]
    )
    if beta is None:
        return float(q.max())
    weights = np.exp(beta * (q - q.max()))
    return float(weights @ q / weights.sum())


def brute_force_value(game, beta=None):
    """max over every robot conditional plan of the human's return, per start state: a rational human
    best-responds (with identical payoffs, the optimum over joint deterministic policies), a Boltzmann
    one plays softmax(β·Q). No α-vectors and no beliefs involved."""
    total = 0.0
    for s in np.flatnonzero(game.initial.sum(axis=1) > 0):
        total += max(
            sum(game.initial[s, k] * plan_return(game, plan, 0, int(s), k, beta) for k in range(game.num_theta))
            for plan in conditional_plans(game, 0, int(s))
        )
    return total
