"""Renders each task's MuJoCo scene to PNG (offscreen, MUJOCO_GL=egl): the README's pictures.

`python scripts/render_scenes.py [--out docs]` writes, for the office and the kitchen, the scene as
built (seed 0, nominal randomization) at the moment the Jaco carries its first item, held in its
fingers, mid-carry (`<task>.png`, an overview, and `<task>_grasp.png`, a close-up of the hand), and
the goal-reaching scene at its home state (`reach.png`). Nothing is posed by hand: the frame is
physics as the executor ran it.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.image import imsave  # noqa: E402

from cirl_mujoco.domains.goal_reaching.scene import build_reach_scene, default_reach_config  # noqa: E402
from cirl_mujoco.domains.kitchen.scene import add_plan, build_kitchen_scene, default_kitchen_config  # noqa: E402
from cirl_mujoco.domains.office.scene import build_office_scene, default_scene_config, robot_plan  # noqa: E402
from cirl_mujoco.sim.executor import Executor  # noqa: E402
from cirl_mujoco.sim.randomization import HandNoise, Perception, Ranges, stream  # noqa: E402

CARRY_HEIGHT = 0.10  # m: the carried item's height at the captured frame


def _mid_carry(scene, plan_for) -> np.ndarray:
    """Run the first plan and return the full state when the Jaco's item first rises CARRY_HEIGHT."""
    captured = {}

    def observer(executor):
        held = executor.carried.get("arm")
        if held is not None and "state" not in captured and scene.item_pos(held.item)[2] > CARRY_HEIGHT:
            captured["state"] = (scene.data.qpos.copy(), scene.data.mocap_pos.copy())

    executor = Executor(scene, observer=observer)
    ranges = Ranges.of(scene.config["randomization"])
    hand, seen = HandNoise(ranges, stream(0, "hand")), Perception(scene, ranges, stream(0, "perception"))
    result = executor.run(plan_for(hand, seen))
    if "state" not in captured:
        raise RuntimeError(f"the {scene.kind} plan never carried an item ({result.status}: {result.detail})")
    return captured["state"]


def scenes() -> dict:
    office = build_office_scene(default_scene_config(), seed=0)
    kitchen = build_kitchen_scene(default_kitchen_config(), 4, seed=0)
    centres, theta = np.array([[2.0, 3.0], [7.0, 5.0], [5.0, 8.0]]), np.array([0.8, -0.6, 0.3])
    reach = build_reach_scene(default_reach_config(centres=centres, theta=theta))
    return {
        "office": (office, _mid_carry(office, lambda hand, seen: robot_plan(office, (50, 50), seen))),
        "kitchen": (kitchen, _mid_carry(kitchen, lambda hand, seen: add_plan(kitchen, "robot", 1, hand, seen))),
        "reach": (reach, None),
    }


def render_png(scene, camera, path: Path) -> None:
    """The scene as `camera` sees it now, 480 x 360, written to `path` (render_grasps uses it too)."""
    with mujoco.Renderer(scene.model, 360, 480) as renderer:
        renderer.update_scene(scene.data, camera)
        imsave(path, renderer.render())
    print(f"wrote {path}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name, (scene, state) in scenes().items():
        if state is not None:
            scene.data.qpos[:], scene.data.mocap_pos[:] = state
        mujoco.mj_forward(scene.model, scene.data)
        camera = mujoco.MjvCamera()
        camera.lookat[:], camera.distance, camera.azimuth, camera.elevation = [0.5, 0.0, 0.05], 1.6, 200, -40
        render_png(scene, camera, out / f"{name}.png")
        if state is not None:
            camera.lookat[:] = scene.ee_pos()
            camera.distance, camera.azimuth, camera.elevation = 0.35, 150, -15
            render_png(scene, camera, out / f"{name}_grasp.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
