"""Renders each task's MuJoCo scene at its home state to PNG (offscreen, MUJOCO_GL=egl).

`python scripts/render_scenes.py [--out docs]` writes office.png, kitchen.png and reach.png: the
pictures in the README, and a quick look that a scene edit still composes as intended.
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

from cirl_mujoco.sim.kitchen import build_kitchen_scene, default_kitchen_config  # noqa: E402
from cirl_mujoco.sim.reach import build_reach_scene, default_reach_config  # noqa: E402
from cirl_mujoco.sim.scene import build_scene, default_scene_config  # noqa: E402


def scenes() -> dict:
    centres, theta = np.array([[2.0, 3.0], [7.0, 5.0], [5.0, 8.0]]), np.array([0.8, -0.6, 0.3])
    return {
        "office": build_scene(default_scene_config()),
        "kitchen": build_kitchen_scene(default_kitchen_config(4, 6)),
        "reach": build_reach_scene(default_reach_config(centres=centres, theta=theta)),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    camera = mujoco.MjvCamera()
    camera.lookat[:], camera.distance, camera.azimuth, camera.elevation = [0.5, 0.0, 0.05], 1.6, 200, -40
    for name, scene in scenes().items():
        with mujoco.Renderer(scene.model, 360, 480) as renderer:
            renderer.update_scene(scene.data, camera)
            imsave(out / f"{name}.png", renderer.render())
        print(f"wrote {out / f'{name}.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
