"""What every physical world does around one abstract action: plan it, run it, read the counts back.

`PlanRunner` owns a scene's executor and the episode's noise streams (H's placement noise, R's pose
estimates), runs each plan with the frame recorder, keeps every executor result, logs the read-back
counts after each plan (for the Rerun plots), and turns a plan that cannot be made (an empty bin, a
full tray) into an Execution with status "refused" instead of an exception: the world could not do
it, which is a fact about physics, not a bug. After an "unstable" result the physics state cannot
be trusted; `broken` then says why and the episode must stop.
"""

from __future__ import annotations

from collections.abc import Callable

from cirl_mujoco.episode import Execution
from cirl_mujoco.sim.executor import ExecutionResult, Executor, Plan, PlanError
from cirl_mujoco.sim.randomization import HandNoise, Perception, Ranges, stream
from cirl_mujoco.sim.scene import Scene

REFUSED = "refused"


class PlanRunner:
    def __init__(self, scene: Scene, seed: int, recorder, counts: Callable[[], dict[str, int]], observer=None):
        self.scene = scene
        self.executor = Executor(scene, observer=observer)
        self.recorder = recorder
        ranges = Ranges.of(scene.config["randomization"])
        self.hand = HandNoise(ranges, stream(seed, "hand"))
        self.perception = Perception(scene, ranges, stream(seed, "perception"))
        self.counts = counts
        self.results: list[ExecutionResult] = []
        self.count_log: list[tuple[float, dict[str, int]]] = [(float(scene.data.time), counts())]
        self.broken: str | None = None

    def run(self, actor: str, action: int, make_plan: Callable[[], Plan]) -> Execution:
        """Plan (from the scene as it is now) and execute one abstract action."""
        d = self.scene.data
        try:
            plan = make_plan()
        except PlanError as err:
            return Execution(actor, action, REFUSED, float(d.time), 0, str(err))
        before = self.count_log[-1][1]
        result = self.executor.run(plan, self.recorder)
        self.results.append(result)
        after = self.counts()
        self.count_log.append((float(d.time), after))
        if result.status == "unstable":
            self.broken = f"physics became unstable ({result.detail})"
        effect = {name: after[name] - before[name] for name in after if after[name] != before[name]}
        return Execution(actor, action, result.status, float(d.time), result.steps, result.detail, effect)
