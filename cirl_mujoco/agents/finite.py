"""Built-in robots and human models for tasks whose game is a finite CIRLGame (office, ChefWorld).

Robots (see agents/protocol.py for what each may know):
  random       uniform over A_R, from its own seeded stream
  oracle       knows θ (privileged: the upper reference): plays the full-information team optimum
  irl          classic IRL: assumes H is an expert (plays the full-information optimum for θ,
               ignoring what R learns), updates its belief by Bayes' rule with execution noise ε, and
               acts on the posterior (Σ_θ b(θ) Q*_θ; in an apprenticeship game this is Theorem 2's
               posterior-mean deployment)
  aware        as irl, but assumes H plays its best response to the irl robot, br(br(π_E))
               (apprenticeship games only)
  bayes        as irl, but assumes a Boltzmann-rational H (softmax over Q*, β = 5 in units of the
               spread of H's action values at that step): one surprising action moves its belief,
               it does not settle it
  prior        infers nothing: acts on the prior over θ alone (Σ_θ b₀(θ) Q*_θ), the score a robot
               gets without inferring θ; every honest robot should beat it
  cirl-exact   the generalized Bellman update's optimal policy (rational human), belief updated
               with ε
  point-based  the point-based solver's policy, likewise
Humans (they know θ):
  expert         demonstration by expert: the full-information optimum for θ
  best-response  br(br(π_E)), H's best response to the irl robot (apprenticeship games only)
  rational       the CIRL coordination optimum's π_H (generalized solver, rational human)
  boltzmann      the Boltzmann-rational π_H of the generalized solver with rationality β
Every agent that plans on a belief tracks the belief R holds, updated with what physics showed of
H's actions (the same observation R gets), so a human model and the robot it was solved with stay
in step even when physics garbles an action.
"""

from __future__ import annotations

import numpy as np

from cirl_mujoco.agents.protocol import HumanInfo, Observation, TaskInfo, noisy_likelihood
from cirl_mujoco.core import acirl
from cirl_mujoco.core.belief import Belief
from cirl_mujoco.core.game import CIRLGame, GameSpecError
from cirl_mujoco.core.solvers.result import PlanBelief
from cirl_mujoco.errors import UserError

_TIE_TOL = 1e-12


def full_information_q(game: CIRLGame) -> list[np.ndarray]:
    """Q_t[s, a_H, a_R, θ] for t = 0..horizon-1 when both players know θ (joint control)."""
    q = [None] * game.horizon
    values = np.zeros((game.num_states, game.num_theta))
    for t in reversed(range(game.horizon)):
        q[t] = game.reward + game.discount * np.einsum("shrn,nk->shrk", game.transition, values)
        values = q[t].max(axis=(1, 2))
    return q


def _first_best(values: np.ndarray, preference=None) -> int:
    """Index of the best entry of a vector; ties (relative _TIE_TOL) to the first in `preference`
    (an order of indices), else to the lowest index."""
    best = values.max()
    tied = np.flatnonzero(values >= best - _TIE_TOL * max(1.0, abs(best)))
    if preference is None:
        return int(tied[0])
    return int(min(tied, key=list(preference).index))


def _first_best_along_last(values: np.ndarray, preference=None) -> np.ndarray:
    """_first_best of every vector along the last axis at once (the same ties, the same choice)."""
    best = values.max(axis=-1, keepdims=True)
    tied = values >= best - _TIE_TOL * np.maximum(1.0, np.abs(best))
    n = values.shape[-1]
    rank = np.arange(n) if preference is None else np.argsort(np.asarray(list(preference)))
    return np.where(tied, rank, n).argmin(axis=-1)


def expert_rule(game: CIRLGame, q: list[np.ndarray], preference=None) -> list[np.ndarray]:
    """rule_t[s, θ, a_H]: the expert's one-hot action, the a_H of the full-information optimum."""
    rules = []
    eye = np.eye(game.num_human_actions)
    for qt in q:
        best_h = qt.max(axis=2).transpose(0, 2, 1)  # [s, θ, a_H]
        rules.append(eye[_first_best_along_last(best_h, preference)])
    return rules


class _Tracker:
    """R's belief over Θ, updated after each step with the likelihood of what physics showed of H."""

    def __init__(self, info: TaskInfo):
        self.info = info
        self.game = info.game
        self.belief: Belief | None = None
        self.previous: tuple[int, int | None] | None = None  # (t, state) of the last act
        self.ignored = 0  # observations the model could not explain (likelihood zero everywhere)

    def start(self, state: int | None) -> None:
        column = self.game.initial[state] if state is not None else self.game.initial.sum(axis=0)
        self.belief = Belief.from_probs(column)
        self.previous = None
        self.ignored = 0

    def observe(self, observation: Observation, likelihood) -> None:
        """Update with H's previous action (skipped when physics showed none). `likelihood(t, s,
        belief, a_H)` gives P(a_H | θ) under the assumed human model."""
        if self.previous is None or observation.human_action is None:
            return
        t, s = self.previous
        if s is None:
            return
        raw = likelihood(t, s, self.belief, observation.human_action)
        weights = noisy_likelihood(raw, self.info.epsilon, self.game.num_human_actions)
        if not np.any(weights * self.belief.probs > 0):
            self.ignored += 1
            return
        self.belief = self.belief.update_with_probs(weights)

    def acted(self, observation: Observation) -> None:
        self.previous = (observation.t, observation.state)


class RandomRobot:
    """Uniform over A_R, from a stream seeded by the episode."""

    def reset(self, info: TaskInfo) -> None:
        self.rng = np.random.default_rng(np.random.SeedSequence(info.seed, spawn_key=(0x52,)))
        self.actions = info.game.num_robot_actions

    def act(self, observation: Observation) -> int:
        return int(self.rng.integers(self.actions))


class FixedPlanRobot:
    """Plays a fixed sequence of actions whatever it observes (`blind:A0,A1,...`): the best such plan
    against a human model is the floor's third θ-blind reference (experiments/blind.py)."""

    def __init__(self, plan: tuple[int, ...]):
        self.plan = tuple(int(a) for a in plan)

    def reset(self, info: TaskInfo) -> None:
        if len(self.plan) != info.game.horizon or not all(0 <= a < info.game.num_robot_actions for a in self.plan):
            raise UserError(f"blind plan {self.plan} is not {info.game.horizon} actions in "
                            f"0..{info.game.num_robot_actions - 1}")

    def act(self, observation: Observation) -> int:
        return self.plan[observation.t]


_PER_GAME: dict[tuple, tuple] = {}  # (id(game), what) -> (game, value): see per_game


def per_game(game, what: tuple, compute):
    """compute(), once per game object and `what` in this process, for every agent that asks: the
    tasks share one game object per config (domains/*: _game, _world), so every robot and human
    built for them reuses one solve instead of redoing it per agent object. The game is kept with
    the value, so an id reused by a later object is never mistaken for it."""
    key = (id(game), *what)
    hit = _PER_GAME.get(key)
    if hit is None or hit[0] is not game:
        hit = _PER_GAME[key] = (game, compute())
    return hit[1]


def shared_full_information_q(game: CIRLGame) -> list[np.ndarray]:
    """full_information_q(game), once per game object in this process (per_game)."""
    return per_game(game, ("full-information q",), lambda: full_information_q(game))


class OracleRobot:
    """Knows θ: plays its part of the full-information team optimum at (t, s) (ties: lowest a_R).
    Privileged, so it is an upper reference, not an entrant."""

    def reset(self, info: HumanInfo) -> None:
        self.q, self.theta = shared_full_information_q(info.game), info.theta_index

    def act(self, observation: Observation) -> int:
        if observation.state is None or observation.t >= len(self.q):
            return 0
        joint = self.q[observation.t][observation.state, :, :, self.theta]
        return _first_best(joint.max(axis=0))


class _Rules:
    """The full-information Q and an assumed human rule, built once per game and reused."""

    def __init__(self, rules):
        self._rules = rules

    def of(self, info: TaskInfo) -> tuple[list[np.ndarray], list[np.ndarray]]:
        game = info.game
        q = shared_full_information_q(game)
        rules = per_game(game, ("rules", self._rules.__name__, info.human_tie_preference),
                         lambda: self._rules(info, q))
        return q, rules


def _expert_rules(info: TaskInfo, q):
    return expert_rule(info.game, q, info.human_tie_preference)


def _best_response_rules(info: TaskInfo, q):
    """br(br(π_E)) in round 0, the expert's rule after it (where H's action does not matter)."""
    game = info.game
    try:
        rule0 = acirl.best_response_chain(game, info.human_tie_preference)[2]
    except GameSpecError as err:
        raise UserError(f"br(br(π_E)), the rule of the aware robot and the best-response human, needs an "
                        f"apprenticeship game: {err}") from None
    rules = expert_rule(game, q, info.human_tie_preference)
    rules[0] = rule0
    return rules


class AssumedRuleRobot:
    """R assumes H plays a fixed rule (rule_t[s, θ, a_H]) and acts on its posterior: argmax over a_R
    of Σ_θ b(θ) max_{a_H} Q*_t(s, a_H, a_R; θ)."""

    def __init__(self, rules):
        self._rules = _Rules(rules)

    def reset(self, info: TaskInfo) -> None:
        self.q, self.rule = self._rules.of(info)
        self.tracker = _Tracker(info)

    @property
    def belief(self) -> Belief | None:
        return self.tracker.belief

    def act(self, observation: Observation) -> int:
        tracker = self.tracker
        if observation.t == 0:
            tracker.start(observation.state)
        else:
            tracker.observe(observation, lambda t, s, b, a: self.rule[t][s, :, a])
        tracker.acted(observation)
        if observation.state is None:
            return 0
        q = self.q[observation.t][observation.state].max(axis=0)  # [a_R, θ]
        return _first_best(q @ tracker.belief.probs)


def softmax_over_range(values: np.ndarray, beta: float) -> np.ndarray:
    """P(a) ∝ exp(β · (v_a − max v) / (max v − min v)) along the last axis: β in units of the spread
    of this decision's values, so it means the same at every state and on every task (uniform
    where every action ties)."""
    top = values.max(axis=-1, keepdims=True)
    spread = top - values.min(axis=-1, keepdims=True)
    scaled = np.divide(values - top, spread, out=np.zeros_like(values), where=spread > 0)
    weights = np.exp(beta * scaled)
    return weights / weights.sum(axis=-1, keepdims=True)


def softmax_policy(game: CIRLGame, beta: float) -> list[np.ndarray]:
    """A Boltzmann-rational H's policy [t][s, θ, a_H] = softmax_over_range(max_{a_R} Q*_t, β), once
    per game and β in this process: the bayes robot's likelihood and the softmax human's play."""

    def compute():
        return [softmax_over_range(qt.max(axis=2).transpose(0, 2, 1), beta) for qt in shared_full_information_q(game)]

    return per_game(game, ("softmax policy", beta), compute)


def _softmax_rules(info: TaskInfo, q, beta: float = 5.0):
    """A Boltzmann-rational H (the bayes robot's model of H)."""
    del q  # the same Q*, shared: softmax_policy
    return softmax_policy(info.game, beta)


def _uninformative_rules(info: TaskInfo, q):
    """An H whose actions say nothing of θ: every action equally likely whatever θ."""
    game = info.game
    return [np.full((game.num_states, game.num_theta, game.num_human_actions), 1.0 / game.num_human_actions)] * len(q)


def irl_robot() -> AssumedRuleRobot:
    return AssumedRuleRobot(_expert_rules)


def bayes_robot() -> AssumedRuleRobot:
    return AssumedRuleRobot(_softmax_rules)


def prior_robot() -> AssumedRuleRobot:
    return AssumedRuleRobot(_uninformative_rules)


def aware_robot() -> AssumedRuleRobot:
    return AssumedRuleRobot(_best_response_rules)


class _Solved:
    """One solve per (game, method, human model) per process, reused across episodes and agents."""

    def __init__(self, method: str, human: str, beta: float | None):
        self.method, self.human, self.beta = method, human, beta

    def policy(self, game: CIRLGame):
        from cirl_mujoco.core.solvers import solve

        return per_game(game, ("solve", self.method, self.human, self.beta),
                        lambda: solve(game, method=self.method, human=self.human, beta=self.beta))


class _PlanFollower:
    """What a robot and a human model playing a solved policy share: R's belief, updated with what
    physics showed of H and the execution noise ε, and the committed plan it follows.

    After each step the policy's `update_belief` gives the plan's continuation at every next state
    the step can lead to (core/solvers/result.py); while physics lands in one of those states the
    plan goes on, which earns exactly the solver's value. When physics leaves the plan (a state it
    did not foresee, an action it ruled out, nothing recognisable of H) the belief is kept without a
    plan, and the best vector at it is played from there. The belief itself is always the noisy
    posterior (1 − ε)·π_H + ε/|A_H|, so no observation is impossible.
    """

    def __init__(self, info: TaskInfo, policy):
        self.info, self.policy = info, policy
        self.belief: Belief | None = None
        self.previous: tuple[int, int | None] | None = None
        self.off_policy = 0  # steps at a (t, s) the policy never reached: a_R = 0 was played
        self.off_plan = 0  # steps where the plan was dropped and the best vector re-chosen

    def step(self, observation: Observation, choose) -> int:
        game, policy, t = self.info.game, self.policy, observation.t
        if t == 0:
            state = observation.state
            self.belief = Belief.from_probs(game.initial[state] if state is not None else game.initial.sum(axis=0))
        else:
            self._observe(observation)
        self.previous = (t, observation.state)
        if observation.state is None or observation.state not in policy.sets[t]:
            self.off_policy += 1
            self.previous = (t, None)
            return 0
        if isinstance(self.belief, PlanBelief) and observation.state not in self.belief.continuations:
            self.off_plan += 1
            self.belief = Belief(self.belief.log_probs)
        return choose(t, observation.state, self.belief)

    def _observe(self, observation: Observation) -> None:
        t, s = self.previous
        action = observation.human_action
        if s is None or action is None:
            self.belief = Belief(self.belief.log_probs)
            return
        raw = self.policy.human_likelihood(t, s, self.belief, action)
        weights = noisy_likelihood(raw, self.info.epsilon, self.info.game.num_human_actions)
        posterior = self.belief.update_with_probs(weights)
        if np.any(raw * self.belief.probs > 0):
            plan = self.policy.update_belief(t, s, self.belief, action)
            self.belief = PlanBelief(posterior, plan.step, plan.continuations)
        else:
            self.belief = posterior


class PolicyRobot:
    """R plays a solved CIRL policy's π_R(t, s, b), following its committed plan (_PlanFollower).
    A (t, s) the policy never reached (physics left the abstraction's reachable set) gets a_R = 0
    and is counted in `off_policy`."""

    def __init__(self, method: str):
        self.solved = _Solved(method, "rational", None)

    def reset(self, info: TaskInfo) -> None:
        self.result = self.solved.policy(info.game)
        self.policy = self.result.policy
        self.follower = _PlanFollower(info, self.policy)

    @property
    def belief(self) -> Belief | None:
        return self.follower.belief

    def act(self, observation: Observation) -> int:
        return self.follower.step(observation, self.policy.robot_action)


class RuleHuman:
    """H plays a fixed rule for its θ: `expert` (the full-information optimum, ignoring R's
    learning, ties in the task's preference order) or `best-response` (br(br(π_E)))."""

    def __init__(self, rules):
        self._rules = _Rules(rules)

    def reset(self, info: HumanInfo) -> None:
        _, self.rule = self._rules.of(info)
        self.theta = info.theta_index

    def act(self, observation: Observation) -> int:
        return int(np.argmax(self.distribution(observation)))

    def distribution(self, observation: Observation) -> np.ndarray:
        """P(a_H) at this step: one-hot on the rule's action (on 0 where no state was read back),
        what a fit scores this model by (play/models.py)."""
        if observation.state is None:
            return np.eye(self.rule[0].shape[2])[0]
        return self.rule[observation.t][observation.state, self.theta]


def expert_human() -> RuleHuman:
    return RuleHuman(_expert_rules)


def best_response_human() -> RuleHuman:
    return RuleHuman(_best_response_rules)


class PolicyHuman:
    """H plays π_H(t, s, b, θ) of a solved policy (rational: the coordination optimum; boltzmann:
    softmax over its action values with rationality β), drawing from its seeded stream and tracking
    R's belief and plan exactly as R does (_PlanFollower), from the same observations."""

    def __init__(self, human: str, beta: float | None = None):
        self.solved = _Solved("generalized", human, beta)

    def reset(self, info: HumanInfo) -> None:
        self.policy = self.solved.policy(info.game).policy
        self.follower = _PlanFollower(info, self.policy)
        self.theta, self.info_actions = info.theta_index, info.game.num_human_actions
        self.rng = np.random.default_rng(np.random.SeedSequence(info.seed, spawn_key=(0x48,)))

    def act(self, observation: Observation) -> int:
        probs = self.distribution(observation)
        return int(np.argmax(probs)) if probs.max() == 1.0 else int(self.rng.choice(probs.size, p=probs))

    def distribution(self, observation: Observation) -> np.ndarray:
        """π_H at this step, tracking R's belief and plan from the observation as `act` does (so
        call one or the other once a step): one-hot on 0 where the policy never reached the state,
        which is what `act` plays there. What a fit scores this model by (play/models.py)."""
        probs = None

        def choose(t, s, b):
            nonlocal probs
            probs = self.policy.human_distribution(t, s, b, self.theta)
            return 0

        self.follower.step(observation, choose)
        return np.eye(self.info_actions)[0] if probs is None else probs
