"""What every physical world does around one abstract action: plan it, run it, read the counts back.

`PlanRunner` owns a scene's executor and the episode's noise streams (H's placement noise, R's pose
estimates; none in a scene without a randomization table, the goal-reaching one; and whether H's
hand fumbles a take, at `scene.human.fumble_rate`, in a scene with a hand proxy), runs each plan
with the frame recorder, keeps every executor result, logs the read-back
counts after each plan (for the Rerun plots), and turns a plan that cannot be made (an empty bin, a
full tray) into an Execution with status "refused" instead of an exception: the world could not do
it, which is a fact about physics, not a bug. After an "unstable" result the physics state cannot
be trusted; `broken` then says why and the episode must stop. `physics_figures` is what every
physical episode reports of its plans.
"""

from __future__ import annotations

from collections.abc import Callable

from cirl_mujoco.episode import Execution
from cirl_mujoco.sim.executor import ExecutionResult, Executor, Plan, PlanError
from cirl_mujoco.sim.randomization import ArmDraw, HandFumble, HandNoise, Perception, Ranges, stream
from cirl_mujoco.sim.scene import Scene

REFUSED = "refused"


class PlanRunner:
    def __init__(self, scene: Scene, seed: int, recorder, counts: Callable[[], dict[str, int]], observer=None):
        self.scene = scene
        ranges = Ranges.of(scene.config["randomization"]) if "randomization" in scene.config else Ranges()
        # The arm's dynamics for this episode (None: dm_control's Jaco as shipped), set before any
        # controller reads the model.
        self.arm_draw = ArmDraw.draw(ranges, stream(seed, "arm"), len(scene.arm_dof_adr))
        if self.arm_draw is not None:
            self.arm_draw.apply(scene)
        fumble = HandFumble(scene.config["human"]["fumble_rate"], stream(seed, "fumble")) if scene.has_hand else None
        self.executor = Executor(scene, observer=observer, fumble=fumble)
        self.recorder = recorder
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


def physics_figures(executions: list[Execution], results: list[ExecutionResult], scene: Scene) -> dict:
    """An episode's figures from its executions (in order; refused ones ran no plan) and the executor
    results of the plans that ran: each primitive's outcome with the actor of its plan, the largest
    deviation of the tool point from its straight segments, the fewest finger geoms on each carried
    item, simulated seconds, and physics steps per wall second of every plan and of R's."""
    actors = [e.actor for e in executions if e.status != REFUSED]
    steps = sum(r.steps for r in results)
    wall = sum(r.wall_seconds for r in results)
    robot_steps = sum(r.steps for a, r in zip(actors, results, strict=True) if a == "robot")
    robot_wall = sum(r.wall_seconds for a, r in zip(actors, results, strict=True) if a == "robot")
    return {
        "primitives": [
            {"actor": actor, "kind": o.kind, "item": o.item, "success": o.success, "detail": o.detail,
             **({} if o.approach is None else {"approach": o.approach})}
            for actor, r in zip(actors, results, strict=True)
            for o in r.outcomes
        ],
        "max_deviation_m": max((r.max_deviation for r in results), default=0.0),
        "carry_contacts": {name: c for r in results for name, c in r.carry_contacts.items()},
        "sim_seconds": float(scene.data.time),
        "steps_per_second": steps / wall if wall > 0 else 0.0,
        "robot_steps_per_second": robot_steps / robot_wall if robot_wall > 0 else 0.0,
    }
