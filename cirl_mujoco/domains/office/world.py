"""The physical office scene seen through the office game's abstraction, as an episode's World.

H's rounds come first (one in the paper's game, several in office-supplies-rounds): the hand proxy
carries tokens for H's action and R's action is ignored, as in the game. Then R's round: the Jaco
carries crates for R's action (H's is ignored). What R observes of H is what H added to the trays
during H's plan, read back from physics: it is H's action when the counts H added match one, and
nothing otherwise. The state after an H round is the game's successor under that action, or, when
physics matches none, under the nearest one by counts (flagged inexact) so R has a state to act in;
R's round leads to the sink whatever it made. The reward is H's, paid on what physics left in the
trays: θ·(paperclips added) + (1 − θ)·(staples added) in each round.
"""

from __future__ import annotations

import numpy as np

from cirl_mujoco.domains.office.game import START, reward_of_counts
from cirl_mujoco.domains.office.scene import human_plan, robot_plan, tray_counts
from cirl_mujoco.domains.physical_world import PlanRunner
from cirl_mujoco.episode import StepOutcome


class OfficeWorld:
    def __init__(self, scene, game, human_actions, robot_actions, theta: float, seed: int, recorder, observer=None):
        self.scene, self.game, self.theta = scene, game, float(theta)
        self.human_actions, self.robot_actions = tuple(human_actions), tuple(robot_actions)
        self.runner = PlanRunner(scene, seed, recorder, lambda: tray_counts(scene), observer)
        self.round, self.human_rounds = 0, game.horizon - 1
        self.state = START
        self._ties = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0x7E1,)))

    @property
    def results(self):
        return self.runner.results

    def counts(self) -> tuple[int, int]:
        c = tray_counts(self.scene)
        return c["paperclips"], c["staples"]

    def start(self) -> int | None:
        return START if self.counts() == (0, 0) else None

    def _nearest(self, added: tuple[int, int]) -> int:
        """H's action nearest by counts to what H's plan added; ties (a dropped token is as far from
        a paperclip as from a staple) drawn from the world's own stream, never always the first."""
        distance = np.array([abs(added[0] - p) + abs(added[1] - q) for p, q in self.human_actions])
        tied = np.flatnonzero(distance == distance.min())
        return int(tied[0] if tied.size == 1 else self._ties.choice(tied))

    def step(self, human_action: int, robot_action: int) -> StepOutcome:
        runner, actions = self.runner, self.human_actions
        before = np.array(self.counts())
        human_round = self.round < self.human_rounds
        if human_round:
            action = actions[human_action]
            execution = runner.run("human", human_action, lambda: human_plan(self.scene, action, runner.hand))
        else:
            action = self.robot_actions[robot_action]
            execution = runner.run("robot", robot_action, lambda: robot_plan(self.scene, action, runner.perception))
        added = tuple(int(v) for v in np.array(self.counts()) - before)
        reward = reward_of_counts(self.theta, *added)
        self.round += 1
        if human_round:
            observed = actions.index(added) if added in actions else None
            used, exact = (self._nearest(added), False) if observed is None else (observed, True)
        else:
            observed, used, exact = None, 0, True
        self.state = int(self.game.transition[self.state, used, robot_action].argmax())
        return StepOutcome(self.state, observed, reward, [execution], stop=runner.broken, exact=exact)
