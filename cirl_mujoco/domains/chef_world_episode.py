"""One physical ChefWorld episode (issue 4): the solved CIRL policy played out in the kitchen.

`KitchenWorld` is the abstraction in both directions. An abstract step (a_H, a_R) becomes the
mover's pick-and-place (and the other player's too, should it act out of turn); the abstract state
is read back from the units physics shows in the pot, with the turn as the world's clock; and what
R observes of H is inferred from how the pot changed, not taken from the decision. A unit added by
the player not on turn (R's own action, or H's as the pot shows it) is a move out of turn, which the
game calls ruined.
"""

from __future__ import annotations

import numpy as np

from cirl_mujoco.domains.chef_world_game import TURNS, WAIT, ChefWorld
from cirl_mujoco.episode import Execution, JointOutcome


class KitchenWorld:
    """The kitchen scene seen through ChefWorld's abstraction (see the module docstring)."""

    def __init__(self, chef: ChefWorld, scene, recorder, first: str):
        from cirl_mujoco.sim.executor import Executor

        self.chef, self.scene, self.recorder = chef, scene, recorder
        self.executor = Executor(scene)
        self.results = []  # ExecutionResult per executed plan
        self.steps = 0
        self._first = TURNS.index(first)
        self._ruined = False

    @property
    def ruined(self) -> bool:
        """Whether a move out of turn has ruined the dish (the game's sink, for good)."""
        return self._ruined

    def contents(self) -> np.ndarray:
        from cirl_mujoco.sim.kitchen import pot_contents

        return pot_contents(self.scene)

    def _turn(self) -> str:
        return TURNS[(self._first + self.steps) % 2]

    def observe_state(self) -> int | None:
        if self._ruined:
            return self.chef.ruined
        return self.chef.state(self.contents(), self._turn())

    def _run(self, actor: str, action: int) -> Execution:
        from cirl_mujoco.sim.kitchen import action_plan

        result = self.executor.run(action_plan(self.scene, actor, action), self.recorder)
        self.results.append(result)
        return Execution(actor, action, result.status, float(self.scene.data.time), result.steps)

    def step(self, a_h: int, a_r: int) -> JointOutcome:
        mover = self._turn()
        before = self.contents()
        order = [("human", a_h), ("robot", a_r)] if mover == "human" else [("robot", a_r), ("human", a_h)]
        executions = [self._run(mover, order[0][1])]
        if order[1][1] != WAIT:  # the other player acts out of turn: physics shows it, the dish is ruined
            executions.append(self._run(*order[1]))
        self.steps += 1
        delta = self.contents() - before
        observed = self._observed_human_action(delta, a_r)
        if observed is None:
            return JointOutcome(executions, None, None)
        # As in the game: whoever is not on turn and did not wait ruins the dish. R knows its own
        # action; H's is the one the pot shows.
        if (a_r if mover == "human" else observed) != WAIT:
            self._ruined = True
        return JointOutcome(executions, self.observe_state(), observed)

    @staticmethod
    def _observed_human_action(delta: np.ndarray, a_r: int) -> int | None:
        """H's action as the pot's change shows it, once R's own unit (when it added one, on turn or
        not) is taken off: the unit H added (1 + i) or WAIT; None when the change is not something
        the two players' actions could have made (a unit lost or dropped)."""
        human_part = delta.copy()
        if a_r != WAIT:
            human_part[a_r - 1] -= 1
        if np.any(human_part < 0) or human_part.sum() > 1:
            return None
        return WAIT if human_part.sum() == 0 else 1 + int(np.argmax(human_part))
