"""What the friction knobs do to R's finger grasps, in each scene, measured.

`python scripts/bench_friction.py [--frictions 1 0.1 0.03 0.02 0.01 0.005] [--mass-scales 1 4]`
runs, at randomization level none (every item exactly as configured), R's (90,0) in the office (two
crate picks) and R's adds of ingredients 0 and 1 in the kitchen (two unit picks), for every value of
`scene.items.friction` × `scene.items.mass_scale`, and prints the picks that held to the place,
the statuses, and what the fingers did: the median total normal force of the finger contacts on a
held item while it is carried (N), the item's weight (N), and the friction that weight needs from
that grip, weight / normal force (a two-sided pinch holds while μ · N > m g).

Items have contact priority, so `scene.items.friction` is the μ of every finger contact on an item;
the randomization's friction_scale multiplies it per item (0.8-1.2 nominal, 0.4-1.2 hard), so its
effect is this table's at the scaled value.
"""

from __future__ import annotations

import argparse
import sys

import mujoco
import numpy as np

from cirl_mujoco.domains.kitchen.scene import add_plan, build_kitchen_scene, default_kitchen_config
from cirl_mujoco.domains.office.scene import build_office_scene, default_scene_config, robot_plan
from cirl_mujoco.sim.executor import Executor
from cirl_mujoco.sim.randomization import HandNoise, Perception, Ranges, stream


def _grip_normal(executor) -> float | None:
    """Total normal force (N) of the finger contacts on the item the Jaco holds, or None."""
    held = executor.carried.get("arm")
    if held is None:
        return None
    scene, d = executor.scene, executor.scene.data
    item_geoms, force, total = set(held.item.geoms), np.zeros(6), 0.0
    for i in range(d.ncon):
        c = d.contact[i]
        pair = {int(c.geom1), int(c.geom2)}
        if pair & item_geoms and pair & scene.finger_geoms:
            mujoco.mj_contactForce(scene.model, d, i, force)
            total += abs(force[0])
    return total


def run(scene_name: str, friction: float, mass_scale: float) -> dict:
    config = default_scene_config() if scene_name == "office" else default_kitchen_config()
    config["randomization"]["level"] = "none"
    config["items"]["friction"], config["items"]["mass_scale"] = friction, mass_scale
    scene = build_office_scene(config, 0) if scene_name == "office" else build_kitchen_scene(config, 4, 0)
    normals: list[float] = []

    def observe(executor):
        if executor.phase == "place":
            n = _grip_normal(executor)
            if n is not None:
                normals.append(n)

    executor = Executor(scene, observer=observe)
    ranges = Ranges.of(config["randomization"])
    hand, seen = HandNoise(ranges, stream(0, "hand")), Perception(scene, ranges, stream(0, "perception"))
    if scene_name == "office":
        results = [executor.run(robot_plan(scene, (90, 0), seen))]
        held = [it for it in scene.items if it.kind == "paperclip" and it.owner == "robot"]
    else:
        results = [executor.run(add_plan(scene, "robot", i, hand, seen)) for i in (0, 1)]
        held = [it for it in scene.items if it.name in {o.item for r in results for o in r.outcomes}]
    picks = [o for r in results for o in r.outcomes if o.kind == "pick"]
    places = [o for r in results for o in r.outcomes if o.kind == "place"]
    mass = float(np.mean([scene.model.body_subtreemass[it.body_id] for it in held]))
    weight = mass * float(-scene.model.opt.gravity[2])
    grip = float(np.median(normals)) if normals else float("nan")
    return {
        "scene": scene_name, "friction": friction, "mass_scale": mass_scale,
        "picks": len(picks), "picked": sum(o.success for o in picks), "placed": sum(o.success for o in places),
        "statuses": [r.status for r in results], "weight_n": weight, "grip_n": grip,
        "needed_mu": weight / grip if normals else float("nan"),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frictions", type=float, nargs="+", default=[1.0, 0.1, 0.03, 0.02, 0.01, 0.005])
    parser.add_argument("--mass-scales", type=float, nargs="+", default=[1.0])
    parser.add_argument("--scenes", nargs="+", default=["office", "kitchen"], choices=["office", "kitchen"])
    args = parser.parse_args(argv)
    print("scene    μ       mass×  picks held  placed  statuses                 weight N  grip N  μ needed")
    for scene_name in args.scenes:
        for mass_scale in args.mass_scales:
            for friction in args.frictions:
                r = run(scene_name, friction, mass_scale)
                print(f"{r['scene']:8s} {r['friction']:<7g} {r['mass_scale']:<6g} {r['picked']}/{r['picks']}"
                      f"        {r['placed']}/{r['picks']}     {','.join(r['statuses']):24s} "
                      f"{r['weight_n']:7.3f}  {r['grip_n']:6.1f}  {r['needed_mu']:.4f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
