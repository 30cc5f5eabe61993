"""Picks and places one object of a given class, size and mass in the office scene, over seeds.

`python scripts/bench_objects.py --shape sphere --size 0.02 --mass 0.1 --seeds 5 [--level hard]`
builds the office scene with `scene.objects = "mixed"` at each seed, but with every one of R's
crates replaced by the object given (MuJoCo size: box half extents x y z, cylinder radius and half
height, sphere radius; mass in kg), and runs R's (90, 0): two picks and places, grasps chosen by
sim/grasp_planner.py from the object's geom. Prints the statuses. `--pinch-offset M` moves every
chosen pinch point M metres up (negative: down) from where the planner put it, for measuring the
planner's height rule. `--approach top|side` takes every item that way whatever the planner's rule
(sim/grasp_planner.approach_for) would choose, for measuring the rule. For measuring the sizes,
heights and approaches the planner uses (docs/physics.md §7); the objects the sets draw come from
sim/objects.py.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")

import cirl_mujoco.domains.office.scene as office  # noqa: E402
import cirl_mujoco.sim.grasp_planner as planner  # noqa: E402
from cirl_mujoco.sim.executor import Executor, PlanError  # noqa: E402
from cirl_mujoco.sim.grasp_planner import plan_grasp  # noqa: E402
from cirl_mujoco.sim.objects import ObjectDraw  # noqa: E402
from cirl_mujoco.sim.randomization import Perception, Ranges, stream  # noqa: E402


def _offset_planner(offset: float):
    """The planner's grasps with the pinch point `offset` m higher (the place follows: lift too)."""

    def plan(estimate, position, item_yaw, preferred, base):
        grasp = plan_grasp(estimate, position, item_yaw, preferred, base)
        point = grasp.point.copy()
        point[2] += offset
        return dataclasses.replace(grasp, point=point, lift=grasp.lift + offset)

    return plan


def trial(draw: ObjectDraw, seed: int, level: str, offset: float) -> str:
    config = office.default_scene_config()
    config["objects"] = "mixed"
    config["randomization"]["level"] = level
    names = [e["name"] for e in config["layout"]["items"] if e["owner"] == "robot"]
    real = office.draw_objects
    office.draw_objects = lambda seed, names_, object_set: {name: draw for name in names}
    try:
        scene = office.build_office_scene(config, seed)
    finally:
        office.draw_objects = real
    seen = Perception(scene, Ranges.of(config["randomization"]), stream(seed, "perception"))
    office.plan_grasp = _offset_planner(offset)
    try:
        plan = office.robot_plan(scene, (90, 0), seen)
    except PlanError as err:
        return f"refused ({err})"
    finally:
        office.plan_grasp = plan_grasp
    result = Executor(scene).run(plan)
    return result.status if result.status == "ok" else f"{result.status} ({result.detail[:80]})"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shape", choices=("box", "cylinder", "sphere"), required=True)
    parser.add_argument("--size", type=float, nargs="+", required=True)
    parser.add_argument("--mass", type=float, required=True)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--level", default="nominal", choices=("none", "nominal", "hard"))
    parser.add_argument("--pinch-offset", type=float, default=0.0)
    parser.add_argument("--approach", choices=("planned", "top", "side"), default="planned")
    args = parser.parse_args(argv)
    if args.approach != "planned":
        # The planner and the office's plan both ask approach_for; both get the forced answer.
        planner.approach_for = office.approach_for = lambda estimate: args.approach
    draw = ObjectDraw(args.shape, tuple(args.size), args.mass)
    statuses = [trial(draw, seed, args.level, args.pinch_offset) for seed in range(args.seeds)]
    ok = sum(s == "ok" for s in statuses)
    print(f"{args.shape} {args.size} {args.mass} kg, {args.level}, pinch offset {args.pinch_offset} m, "
          f"approach {args.approach}: "
          f"{ok}/{len(statuses)} actions ok (two picks each); {[s for s in statuses if s != 'ok']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
