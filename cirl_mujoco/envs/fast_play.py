"""The abstraction at a learner's pace: RobotEnvironment's episodes, bit for bit, from tables.

RobotEnvironment plays an abstract episode as evaluate does: a TaskInfo and a HumanInfo with their
agents' seeds, a human model reset and asked Observation by Observation, an episode.Session over an
AbstractWorld (or goal reaching's world and its CellArm) that reports Executions and StepOutcomes.
That is the reference, and a step of it costs hundreds of microseconds; a learner needs tens of
thousands of steps a second. `FastEpisodes` plays the same episodes (the same roots and θ, the same
human members, the same draws from the same streams, hence the same observations, rewards and
statuses; tests/test_fast_play.py plays both and compares every field) with what a step needs
built once per task:

- the world: a finite game's certain successors and rewards as lists (an uncertain transition or
  start is drawn by an AbstractWorld with the episode's seed, as the reference draws it); goal
  reaching's moves and what each shows of H, and the reward of a cell computed once an episode
  from the view's features;
- the human model, where its structure allows: an expert or best-response rule is a table of its
  action per (t, s, θ); a policy human (rational, boltzmann) is a tree of its belief tracking, one
  node per history it has met, so a history is tracked once per process and not once per episode
  (its stream is made, as its reset makes it, only when π_H is not sure); goal reaching's expert
  is its demonstration, planned by value iteration over the same rewards for 64 upcoming episodes
  at once. Every
  other model (noisy, fumbling, softmax, myopic, instructive, fitted, outside ones) is reset and
  asked exactly as the Session asks it: only the world and the bookkeeping are fast then;
- the seeds: θ is drawn for a thousand upcoming episodes at once (envs/prior_draws.py), and an
  episode's agent seeds are computed only where an agent is given them.

Physics is never played here (CIRLGymEnv steps it through the Session).
"""

from __future__ import annotations

import copy

import numpy as np

from cirl_mujoco.agents.finite import PolicyHuman, RuleHuman
from cirl_mujoco.agents.protocol import Observation
from cirl_mujoco.domains.finite_task import _PRIOR_STREAM
from cirl_mujoco.envs.prior_draws import ThetaDraws
from cirl_mujoco.episode import AbstractWorld, _certain_starts, _certain_successors, agent_label, checked_action

PLAN_BATCH = 64  # goal-reaching episodes prepared (and their expert demonstrations planned) at once
MAX_NODES = 500_000  # a policy human's tree is dropped and regrown past this many histories
OK = "ok"


class FastEpisodes:
    """The abstract episodes of `env` (a RobotEnvironment with physics off), its counter and human
    resolution shared: `begin()` starts the next one, `step(a_R)` returns (state, what R saw of H,
    reward, done, statuses)."""

    def __init__(self, env):
        self.env = env
        self.game = env.game
        self.done = True
        self.physics_failed = False  # the abstraction carries every plan out as meant
        self._rules: dict[int, object] = {}  # id(human) -> its table or tree

    def begin(self) -> None:
        env = self.env
        root = env.next_root()
        theta = self._theta_of(root)
        env._root, env._episode_theta = root, theta
        self.root, self.theta = root, theta
        self.human = env.human_of(root)
        self.t, self.h_seen, self.r_last, self.rewards, self.done = 0, None, None, [], False
        self._begin_world()

    def _theta_of(self, root: int):
        return self.env.episode_theta(root)

    @property
    def observation(self) -> Observation:
        """What R observes now, as the Session would hand it."""
        return Observation(t=self.t, state=self.state, human_action=self.h_seen, robot_action=self.r_last)

    def _generic_human(self) -> None:
        """Reset the human model as RobotEnvironment does, to be asked at every step."""
        self.human.reset(self.env.task.human_info(self.root, self.theta))
        self.slip = getattr(self.human, "slip", None)
        self.label = agent_label(self.human, "human model")

    def _ask(self, t: int) -> int:
        """What a generic human model's hand carries out: its action, checked and slipped as the Session
        does (the world executes that, and R sees it)."""
        a_h = checked_action(self.human.act(self.observation), self.game.num_human_actions, self.label, t)
        return a_h if self.slip is None else self.slip(a_h)


class FiniteEpisodes(FastEpisodes):
    def __init__(self, env):
        super().__init__(env)
        game = self.game
        self.reward = game.reward.tolist()  # [s][h][r][θ] as Python floats, as AbstractWorld pays them
        self.successor = _certain_successors(game).tolist()
        self.starts = _certain_starts(game).tolist()
        self.horizon = game.horizon
        self.draws = ThetaDraws(env.task, _PRIOR_STREAM)

    def _theta_of(self, root: int):
        if self.env._theta is not None:
            return self.env._theta
        return self.draws.theta(root, self.env.upcoming_roots)

    def _begin_world(self) -> None:
        self.world = None
        start = self.starts[self.theta]
        self.state = int(start) if start >= 0 else self._abstract_world().start()
        self.kind = self._way_of(self.human)
        if self.kind == "policy":
            self.node = self._tree(self.human).root(self.theta, self.state)
            self.rng = None
        elif self.kind == "generic":
            self._generic_human()

    def _abstract_world(self) -> AbstractWorld:
        if self.world is None:
            self.world = AbstractWorld(self.game, self.theta, self.root)
        return self.world

    def _way_of(self, human) -> str:
        """Which way this human model is played: a rule table, a policy tree, or asked."""
        kind = type(human)
        if kind is not RuleHuman and kind is not PolicyHuman:
            return "generic"
        if id(human) not in self._rules:
            info = self.env.task.human_info(self.root, self.theta)
            self._rules[id(human)] = _RuleTable(human, info) if kind is RuleHuman else _PolicyTree(human, info)
        return "rule" if kind is RuleHuman else "policy"

    def _tree(self, human) -> _PolicyTree:
        return self._rules[id(human)]

    def step(self, a_r: int):
        t, s, theta = self.t, self.state, self.theta
        if self.kind == "rule":
            executed = self._rules[id(self.human)].action[t][s][theta]
        elif self.kind == "policy":
            executed = self._policy_action()
        else:
            executed = self._ask(t)
        reward = self.reward[s][executed][a_r][theta]
        following = self.successor[s][executed][a_r]
        if following < 0:
            world = self._abstract_world()
            world.state = s
            following = world.step(executed, a_r).state
        self.t, self.state, self.h_seen, self.r_last = t + 1, following, executed, a_r
        self.rewards.append(reward)
        self.done = self.t >= self.horizon
        if self.kind == "policy" and not self.done:
            self.node = self._tree(self.human).child(self.node, self.observation)
        return following, executed, reward, self.done, [OK, OK]

    def _policy_action(self) -> int:
        sure, probs = self.node[1], self.node[2]
        if sure is not None:
            return sure
        if self.rng is None:  # the stream PolicyHuman.reset makes, made only when a draw needs it
            drawer = copy.copy(self.human)
            drawer.reset(self.env.task.human_info(self.root, self.theta))
            self.rng = drawer.rng
        return int(self.rng.choice(probs.size, p=probs))


class _RuleTable:
    """A RuleHuman's action at every (t, s, θ): the argmax of its rule, as its `act` takes it."""

    def __init__(self, human: RuleHuman, info):
        probe = copy.copy(human)
        probe.reset(info)
        self.action = [np.argmax(rule, axis=2).tolist() for rule in probe.rule]


class _PolicyTree:
    """A PolicyHuman's belief tracking, one node per history of observations it has met.

    A node is [the human after the history (its follower's belief and plan), the sure action or
    None, π_H there, children by the next observation]. A PolicyHuman's π_H depends on θ and on
    the observations' states and H's moves only (its seed feeds its draws alone; its tracking never
    reads R's actions, which it sees through the states they lead to), so one copy tracks a history
    for every episode that meets it."""

    def __init__(self, human: PolicyHuman, info):
        self.human, self.info = human, info
        self.roots: dict[tuple[int, int], list] = {}
        self.nodes = 0

    def root(self, theta: int, state: int) -> list:
        key = (theta, state)
        if key not in self.roots:
            probe = copy.copy(self.human)
            probe.reset(_with_theta(self.info, theta))
            self.roots[key] = self._node(probe, Observation(t=0, state=state, human_action=None, robot_action=None))
        return self.roots[key]

    def child(self, node: list, observation: Observation) -> list:
        key = (observation.state, observation.human_action)  # what its tracking reads (not R's action)
        found = node[3].get(key)
        if found is None:
            if self.nodes >= MAX_NODES:
                self.roots.clear()
                self.nodes = 0
            probe = copy.copy(node[0])
            probe.follower = copy.copy(probe.follower)
            found = node[3][key] = self._node(probe, observation)
        return found

    def _node(self, probe: PolicyHuman, observation: Observation) -> list:
        self.nodes += 1
        probs = probe.distribution(observation)
        return [probe, int(np.argmax(probs)) if probs.max() == 1.0 else None, probs, {}]


def _with_theta(info, theta: int):
    from dataclasses import replace

    return replace(info, theta_index=int(theta))


class NavigationEpisodes(FastEpisodes):
    def __init__(self, env):
        super().__init__(env)
        game = self.game
        navigation = game.navigation
        self.navigation = navigation
        next_cell = navigation.mdp.next_state.numpy()
        self.next_t, self.invalid_t = next_cell.T.copy(), ~navigation.mdp.valid.numpy().T  # [A, S]: moves outer
        self.moves = next_cell.tolist()
        cells, actions = next_cell.shape
        self.shown = [[game.move_between(c, self.moves[c][m]) for m in range(actions)] for c in range(cells)]
        self.learning, self.horizon = game.learning_steps, game.horizon
        self.statuses = [[OK] * (1 + (t == 0) + (t == self.learning - 1)) for t in range(self.horizon)]
        self.upcoming: dict[int, _Prepared] = {}
        self.planned = False

    def _theta_of(self, root: int):
        if root not in self.upcoming:
            self.upcoming = {r: _Prepared(self.env.task, r) for r in [root, *self.env.upcoming_roots(PLAN_BATCH - 1)]}
            self.planned = False
        self.prepared = self.upcoming.pop(root)
        return self.prepared.trial.theta

    def _begin_world(self) -> None:
        from cirl_mujoco.agents.navigation import DemonstratingHuman

        prepared = self.prepared
        self.view = self.game = prepared.view  # the episode's game: its centres are in the observation
        self.features, self.deploy_start = prepared.features, prepared.trial.deploy_start
        self.cell_reward = {}
        self.state = self.navigation.start
        human = self.human
        if type(human) is DemonstratingHuman and human.kind == "expert":
            if not self.planned:
                self._plan([prepared, *self.upcoming.values()])
            self.plan = prepared.expert_moves
        else:
            self.plan = None
            self._generic_human()

    def _plan(self, batch: list[_Prepared]) -> None:
        """The expert's demonstration moves in every episode of the batch: expert_paths' value
        iteration over the same rewards (φᵀθ by the batched product its torch einsum computes them
        with, one episode at a time: a batch of them rounds differently), in numpy over the batch
        at once (sums and maxima, elementwise: the same numbers). An unavailable move's value is
        −inf, as its masked_fill makes it; ties go to the lowest move, as torch's max takes them."""
        rewards = np.stack([_rewards(p) for p in batch])  # [B, S]
        arrive = np.where(self.invalid_t, -np.inf, rewards[:, self.next_t])  # [B, A, S]: r(s') of (s, a)
        value, q_by_step = np.zeros(rewards.shape), []
        for _ in range(self.learning):
            q = arrive + value[:, self.next_t]
            q_by_step.append(q)
            value = q.max(axis=1)
        q_by_step.reverse()
        for b, prepared in enumerate(batch):
            cell, moves = self.navigation.start, []
            for q in q_by_step:
                move = int(q[b, :, cell].argmax())
                moves.append(move)
                cell = self.moves[cell][move]
            prepared.expert_moves = moves
        self.planned = True

    def step(self, a_r: int):
        t, cell = self.t, self.state
        learning = t < self.learning
        if self.plan is not None:
            executed = self.plan[t] if learning else None
        else:
            executed = self._ask(t)
        if learning:
            following = self.moves[cell][executed]
            shown, reward = self.shown[cell][executed], 0.0
        else:
            following, shown = self.moves[cell][a_r], None
            reward = self._reward(following)
        statuses = self.statuses[t]
        self.t = t + 1
        if self.t == self.learning:
            following = self.deploy_start
        self.state, self.h_seen, self.r_last = following, shown, a_r
        self.rewards.append(reward)
        self.done = self.t >= self.horizon
        return following, shown, reward, self.done, statuses

    def _reward(self, cell: int) -> float:
        """view.reward_at of the cell's centre, φ(x)ᵀθ: φ is the row of the view's features (the same
        elementwise computation on the same centre), the product the same vector dot."""
        if cell not in self.cell_reward:
            self.cell_reward[cell] = float(self.features[cell] @ self.theta)
        return self.cell_reward[cell]


class SessionEpisodes:
    """The reference behind the same interface: RobotEnvironment's Session (physics, and the
    abstraction with `fast=False`)."""

    def __init__(self, env):
        self.env, self.game = env, env.game

    def begin(self) -> None:
        self.env.begin()
        self.game, self.session = self.env.game, self.env.session
        self.state = self.session.observation.state

    @property
    def done(self) -> bool:
        return self.env.session is None or self.env.session.done

    @property
    def observation(self) -> Observation:
        return self.session.observation

    @property
    def rewards(self) -> list[float]:
        return self.session.trace.rewards

    @property
    def physics_failed(self) -> bool:
        """A plan that did not come out as meant, or physics that stopped the episode."""
        trace = self.session.trace
        return trace.stopped_early is not None or any(e.status != OK for e in trace.executions)

    def step(self, a_r: int):
        trace = self.session.trace
        before = len(trace.executions)
        observation, reward, done = self.session.step(a_r)
        return (observation.state, observation.human_action, reward, done,
                [e.status for e in trace.executions[before:]])


def _rewards(prepared: _Prepared) -> np.ndarray:
    """φᵀθ on every cell [S], as expert_paths computes it for one episode."""
    import torch

    theta = torch.from_numpy(prepared.trial.theta.reshape(1, -1, 1))  # the floats HumanInfo.theta holds
    return torch.bmm(torch.from_numpy(prepared.features)[None], theta)[0, :, 0].numpy()


class _Prepared:
    """One goal-reaching episode ahead of its start: its trial (centres, θ, R's deployment start),
    its view and φ on every cell; `expert_moves` once planned."""

    def __init__(self, task, root: int):
        from cirl_mujoco.core.features import rbf_features
        from cirl_mujoco.domains.goal_reaching.view import NavigationView

        game = task.game
        self.trial = task.trial_of(root)  # θ comes with the trial: drawn once an episode
        self.view = NavigationView(game, self.trial.centres, task.config)
        self.features = rbf_features(game.positions, self.trial.centres, game.sigma)  # [S, k]: view.features' values
        self.expert_moves: list[int] | None = None


def fast_episodes(env) -> FastEpisodes:
    """The fast path for `env`'s task family (env: a RobotEnvironment on the abstraction)."""
    if env.physics:
        raise ValueError("the fast path plays the abstraction only")
    return FiniteEpisodes(env) if env.task.family == "finite" else NavigationEpisodes(env)
