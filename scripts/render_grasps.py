"""Renders the Jaco's grasp of each class of the mixed object sets (offscreen, MUJOCO_GL=egl).

`python scripts/render_grasps.py [--out docs]` writes `grasp_<class>.png` for box, cylinder and
sphere: the office scene with `scene.objects = "mixed"` at the first seed whose draw makes one of
R's picks of (90,0) (the 50-unit paperclip crate) an item of that class, captured when the item
has risen 2 cm in the fingers; and `grasp_side.png`, the same with `scene.objects = "mixed-tall"`
at the first seed that draws that crate a tall box the planner takes from the side (`--classes`
renders some of them). Nothing is posed by hand: the frame is physics as the executor ran R's plan,
grasp chosen by sim/grasp_planner.py. Prints each item's size, mass and chosen grasp.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from render_scenes import render_png  # noqa: E402 (scripts/, beside this one)

from cirl_mujoco.domains.office.scene import build_office_scene, default_scene_config, robot_plan  # noqa: E402
from cirl_mujoco.sim.executor import Executor  # noqa: E402
from cirl_mujoco.sim.grasp_planner import SIDE_HEIGHT, estimate_shape, plan_grasp  # noqa: E402
from cirl_mujoco.sim.objects import CLASSES, draw_objects  # noqa: E402
from cirl_mujoco.sim.randomization import Perception, Ranges, stream  # noqa: E402

ITEM = "paperclip_crate_50"  # R's first pick of (90, 0)
RISE = 0.02  # m: the item's rise in the fingers at the captured frame


class _Captured(Exception):
    """Stops the plan once the frame is taken."""


def _seed_for(shape: str, object_set: str, limit: int = 200) -> int:
    for seed in range(limit):
        draw = draw_objects(seed, [ITEM], object_set)[ITEM]
        if shape == "side" and draw.label == "tall box" and 2 * draw.size[2] > SIDE_HEIGHT:
            return seed
        if draw.shape == shape and draw.label is None:
            return seed
    raise RuntimeError(f"no seed below {limit} draws a {shape} for {ITEM}")


def render_grasp(shape: str, path: Path) -> None:
    """`shape` a class of the mixed set, or "side" (a tall box of the mixed-tall set)."""
    config = default_scene_config()
    config["objects"] = "mixed-tall" if shape == "side" else "mixed"
    seed = _seed_for(shape, config["objects"])
    scene = build_office_scene(config, seed)
    item = scene.item(ITEM)
    start_z = scene.item_pos(item)[2]
    seen = Perception(scene, Ranges.of(config["randomization"]), stream(seed, "perception"))

    def observer(executor):
        held = executor.carried.get("arm")
        if held is not None and held.item is item and scene.item_pos(item)[2] > start_z + RISE:
            raise _Captured

    plan = robot_plan(scene, (90, 0), seen)
    try:
        result = Executor(scene, observer=observer).run(plan)
    except _Captured:
        pass
    else:
        raise RuntimeError(f"{shape}: the pick never lifted {ITEM} ({result.status}: {result.detail})")
    estimate = estimate_shape(scene, item)
    grasp = plan_grasp(estimate, scene.item_pos(item), scene.item_yaw(item), config["plan"]["grasp_yaw"],
                       config["layout"]["arm_base"])
    drawn = scene.extra.draws["objects"][ITEM]
    print(f"{shape} (seed {seed}): size {[round(2 * s * 100, 1) for s in drawn['size']]} cm (diameters / sides), "
          f"{drawn['mass'] * 1000:.0f} g; grasp {grasp.rule}, {grasp.opening * 100:.1f} cm across"
          f"{' (its first side option)' if grasp.approach == 'side' else ''}")
    camera = mujoco.MjvCamera()
    camera.lookat[:] = scene.ee_pos()
    camera.lookat[2] -= 0.01
    camera.distance, camera.azimuth, camera.elevation = 0.3, 20, -10
    if shape == "side":
        # Seen square to the approach axis, so the tool's tilt shows.
        approach = scene.data.site_xmat[scene.ee_site_id].reshape(3, 3)[:, 2]
        camera.distance, camera.elevation = 0.4, -5
        camera.azimuth = float(np.degrees(np.arctan2(approach[1], approach[0]))) + 90.0
    render_png(scene, camera, path)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs")
    parser.add_argument("--classes", nargs="+", choices=(*CLASSES, "side"), default=(*CLASSES, "side"))
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for shape in args.classes:
        render_grasp(shape, out / f"grasp_{shape}.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
