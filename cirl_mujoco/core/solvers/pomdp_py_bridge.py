"""A CIRL game's coordination POMDP (Theorem 1) as pomdp-py models, for its exact value iteration.

This is the comparison the solver benchmark times: the same M_C that `naive` solves, handed to the
pomdp-py package as a generic POMDP. Hidden state (s, θ); action (δ_H, a_R) with δ_H a decision rule
over Θ; observation (a_H, s'). pomdp-py's `ValueIteration` enumerates policy trees without pruning,
so only tiny games or horizons finish.

pomdp-py (1.3.5) discounts a policy tree's subtree at depth d by γ^d, compounding, so its values are
only the finite-horizon return for horizons ≤ 2 (or γ = 1); longer horizons are refused here rather
than compared with a different quantity. It also keeps γ in single precision, so its values agree
with the exact ones to about 1e-7, not to machine precision. pomdp-py is a development dependency:
it is imported on use.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from cirl_mujoco.core.game import CIRLGame
from cirl_mujoco.errors import UserError


def policy_trees_log10(game: CIRLGame) -> float:
    """log10 of how many policy trees pomdp-py builds per start state: N_1 = |A|, N_d = |A|·N_{d-1}^|Z|.

    In logarithms because the count itself outgrows any memory within a few steps of horizon.
    """
    log_actions = math.log10(game.num_robot_actions) + game.num_theta * math.log10(game.num_human_actions)
    observations = game.num_human_actions * game.num_states
    log_count = log_actions
    for _ in range(game.horizon - 1):
        log_count = log_actions + observations * log_count
    return log_count


def pomdp_py_value(game: CIRLGame) -> float:
    """pomdp-py's optimal value under P0.

    The CIRL coordinator sees s0 before it acts, a POMDP agent does not see its initial state, so
    the POMDP is solved once per start state s0 with belief P0(s0, ·) (weights summing to P(s0)),
    and Σ_s0 max over policy trees of Σ_θ P0(s0, θ)·value(s0, θ) is the value.
    """
    if game.horizon > 2 and game.discount != 1.0:
        raise UserError(
            f"pomdp-py's value iteration compounds discounts past depth 2; horizon {game.horizon} with "
            f"γ = {game.discount} would not be the same quantity"
        )
    import pomdp_py

    total = 0.0
    for s0 in np.flatnonzero(game.initial.sum(axis=1) > 0):
        agent = _agent(game, pomdp_py, int(s0))
        planner = pomdp_py.ValueIteration(horizon=game.horizon, discount_factor=game.discount)
        trees = planner._build_policy_trees(1, agent)
        belief = agent.cur_belief
        total += max(math.fsum(belief[x] * tree.values[x] for x in agent.all_states) for tree in trees)
    return total


def _agent(game: CIRLGame, pomdp_py, s0: int):
    """The M_C agent started in the observed state s0, with belief P0(s0, θ) (unnormalised)."""
    T, R = game.transition, game.reward

    class Item:
        """A hashable tuple wrapped as the pomdp-py state, action or observation type."""

        def __init__(self, key: tuple):
            self.key = key

        def __hash__(self):
            return hash(self.key)

        def __eq__(self, other):
            return self.key == other.key

    class State(Item, pomdp_py.State):  # key (s, θ)
        pass

    class Action(Item, pomdp_py.Action):  # key (δ_H, a_R)
        pass

    class Observation(Item, pomdp_py.Observation):  # key (a_H, s')
        pass

    states = [State((s, k)) for s in range(game.num_states) for k in range(game.num_theta)]
    actions = [
        Action((rule, a_r))
        for rule in itertools.product(range(game.num_human_actions), repeat=game.num_theta)
        for a_r in range(game.num_robot_actions)
    ]
    observations = [
        Observation((a_h, s)) for a_h in range(game.num_human_actions) for s in range(game.num_states)
    ]

    class TransitionModel(pomdp_py.TransitionModel):
        def probability(self, next_state, state, action):
            (s, k), (s2, k2), (rule, a_r) = state.key, next_state.key, action.key
            return float(T[s, rule[k], a_r, s2]) if k == k2 else 0.0

        def get_all_states(self):
            return states

    class ObservationModel(pomdp_py.ObservationModel):
        def probability(self, observation, next_state, action):
            (a_h, s_seen), (s2, k2), (rule, _) = observation.key, next_state.key, action.key
            return 1.0 if a_h == rule[k2] and s_seen == s2 else 0.0

        def get_all_observations(self):
            return observations

    class RewardModel(pomdp_py.RewardModel):
        def sample(self, state, action, next_state):
            (s, k), (rule, a_r) = state.key, action.key
            return float(R[s, rule[k], a_r, k])

    belief = pomdp_py.Histogram({x: float(game.initial[x.key]) if x.key[0] == s0 else 0.0 for x in states})
    return pomdp_py.Agent(
        belief, pomdp_py.UniformPolicyModel(actions), TransitionModel(), ObservationModel(), RewardModel()
    )
