"""The physical kitchen seen through ChefWorld's abstraction, as an episode's World.

When turns alternate, a joint step runs the mover's plan (its add or its wait) and then, should the
other player act out of turn, the other's. When both move at every step (Malik et al.'s setting,
`first = "both"`), it runs H's plan and then R's (one after the other in physics, one step in the
game); nobody is out of turn. Everything R observes is read back from physics:
- H's action is what the pot gained during H's own plan: WAIT when nothing, "add i" when one unit
  of ingredient i, nothing recognisable otherwise. A unit R knocks in during its own plan is R's, not
  H's: R knows its own actions, so its physical effects are never read as H's.
- The dish is ruined, as in the game, when a unit enters the pot during the plan of the player not
  on turn (an attempt that put nothing in ruins nothing), or when the pot holds something no recipe
  can still become.
- The state is the pot's contents read back, with the turn as the world's clock.
The reward is 1 on the step the pot, not ruined, first holds exactly H's recipe.
"""

from __future__ import annotations

import numpy as np

from cirl_mujoco.domains.kitchen.game import TURNS, WAIT, ChefWorld
from cirl_mujoco.domains.kitchen.scene import action_plan, pot_contents
from cirl_mujoco.domains.physical_world import PlanRunner
from cirl_mujoco.episode import StepOutcome


class KitchenWorld:
    def __init__(self, chef: ChefWorld, scene, theta_index: int, seed: int, recorder, first: str, observer=None):
        self.chef, self.scene, self.theta = chef, scene, theta_index
        names = scene.extra.ingredient_names
        self.runner = PlanRunner(
            scene, seed, recorder, lambda: dict(zip(names, pot_contents(scene).tolist(), strict=True)), observer
        )
        self.steps = 0
        self._both = first == "both"
        self._first = 0 if self._both else TURNS.index(first)
        self.ruined = False
        self.completed = False

    @property
    def results(self):
        return self.runner.results

    def contents(self) -> np.ndarray:
        return pot_contents(self.scene)

    def _turn(self) -> str:
        return "both" if self._both else TURNS[(self._first + self.steps) % 2]

    def _state(self) -> int:
        return self.chef.ruined if self.ruined else self.chef.state(self.contents(), self._turn())

    def start(self) -> int | None:
        return self._state() if not self.contents().any() else None

    def _run(self, actor: str, action: int):
        runner = self.runner
        before = self.contents()
        execution = runner.run(
            actor, action, lambda: action_plan(self.scene, actor, action, runner.hand, runner.perception)
        )
        return execution, self.contents() - before

    def step(self, human_action: int, robot_action: int) -> StepOutcome:
        mover = self._turn()
        before = self.contents()
        order = [("human", human_action), ("robot", robot_action)]
        if mover == "robot":
            order.reverse()
        executions, gained = [], {}
        for index, (actor, action) in enumerate(order):
            if index == 1 and action == WAIT:
                break  # the second player waits: nothing more to run
            if self._both and index == 0 and action == WAIT and order[1][1] != WAIT:
                continue  # both move: H waits while R adds, so only R's plan runs
            execution, delta = self._run(actor, action)
            executions.append(execution)
            gained[actor] = delta
            if self.runner.broken:
                break
        self.steps += 1
        human_delta = gained.get("human", np.zeros_like(before))
        observed = self._human_action(human_delta)
        other = order[1][0]
        if not self._both and np.any(gained.get(other, np.zeros_like(before)) > 0):
            self.ruined = True
        state = self._state()
        if state == self.chef.ruined:
            self.ruined = True
        after = self.contents()
        recipe = self.chef.recipes[self.theta]
        reward = float(not self.ruined and np.array_equal(after, recipe) and not np.array_equal(before, recipe))
        self.completed |= reward > 0
        return StepOutcome(state, observed, reward, executions, stop=self.runner.broken)

    @staticmethod
    def _human_action(delta: np.ndarray) -> int | None:
        """H's action as the pot's gain during H's plan shows it: WAIT, 1 + i, or None."""
        if np.any(delta < 0) or delta.sum() > 1:
            return None
        return WAIT if delta.sum() == 0 else 1 + int(np.argmax(delta))
