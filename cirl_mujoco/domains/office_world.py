"""The physical office scene seen through the office game's abstraction, as an episode's World.

Round 0 is H's: the hand proxy carries tokens for H's action (R's action is ignored, as in the
game). Round 1 is R's: the Jaco carries crates for R's action (H's is ignored). What R observes of
H is what H added to the trays during H's plan, read back from physics: it is H's action when the
counts H added match one, and nothing otherwise. The state after round 0 is the after-H state of
that action, or, when physics matches none, the nearest one by counts (flagged inexact) so R has a
state to act in; round 1 leads to the sink whatever it made. The reward is H's, paid on what physics
left in the trays: θ·(paperclips added) + (1 − θ)·(staples added) in each round.
"""

from __future__ import annotations

import numpy as np

from cirl_mujoco.domains.office_game import HUMAN_ACTIONS, ROBOT_ACTIONS, SINK, START, after_human, reward_of_counts
from cirl_mujoco.domains.office_scene import human_plan, robot_plan, tray_counts
from cirl_mujoco.domains.physical_world import PlanRunner
from cirl_mujoco.episode import StepOutcome


class OfficeWorld:
    def __init__(self, scene, theta: float, seed: int, recorder, observer=None):
        self.scene, self.theta = scene, float(theta)
        self.runner = PlanRunner(scene, seed, recorder, lambda: tray_counts(scene), observer)
        self.round = 0

    @property
    def results(self):
        return self.runner.results

    def counts(self) -> tuple[int, int]:
        c = tray_counts(self.scene)
        return c["paperclips"], c["staples"]

    def start(self) -> int | None:
        return START if self.counts() == (0, 0) else None

    def step(self, human_action: int, robot_action: int) -> StepOutcome:
        runner = self.runner
        before = np.array(self.counts())
        if self.round == 0:
            action = HUMAN_ACTIONS[human_action]
            execution = runner.run("human", human_action, lambda: human_plan(self.scene, action, runner.hand))
        else:
            action = ROBOT_ACTIONS[robot_action]
            execution = runner.run("robot", robot_action, lambda: robot_plan(self.scene, action, runner.perception))
        added = tuple(int(v) for v in np.array(self.counts()) - before)
        reward = reward_of_counts(self.theta, *added)
        self.round += 1
        if self.round == 1:
            observed = HUMAN_ACTIONS.index(added) if added in HUMAN_ACTIONS else None
            nearest = int(np.argmin([abs(added[0] - p) + abs(added[1] - q) for p, q in HUMAN_ACTIONS]))
            state, exact = after_human(nearest if observed is None else observed), observed is not None
        else:
            observed, state, exact = None, SINK, True
        return StepOutcome(state, observed, reward, [execution], stop=runner.broken, exact=exact)
