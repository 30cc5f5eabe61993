"""Finger-grasp reliability under the contact settings that matter, measured on the office scene.

`python scripts/bench_grasp.py [--seeds 20] [--level nominal]` runs R's (90,0), (0,90) and
(50,50) actions (two crate picks each, each from the scene as built) on `--seeds` seeded scenes for
each variant and prints the Jaco's pick success, the statuses and the largest tool-point deviation
from its straight segments:
  shipped          the settings the scenes use (elliptic cones, impratio 10, native collision,
                   the spring grip of controllers.Fingers)
  libccd           MuJoCo's legacy libccd collider, as dm_control's Jaco files select it
  full-force grip  fingers held at their force limit instead of the spring grip
  pyramidal cone   pyramidal friction cones, impratio 1 (MuJoCo's defaults)
  4.5 cm crates    crates 4.5 cm wide instead of 4 cm (finger 2 then touches them too)
These are the measurements behind the choices in docs/physics.md; every variant runs in this same
process on the same seeds, so the rates compare.
"""

from __future__ import annotations

import argparse
import sys
import time
from contextlib import contextmanager

import mujoco
import numpy as np

from cirl_mujoco.domains.office.scene import build_office_scene, default_scene_config, robot_plan
from cirl_mujoco.sim import controllers
from cirl_mujoco.sim.executor import Executor
from cirl_mujoco.sim.randomization import Perception, Ranges, stream


@contextmanager
def full_force_grip():
    original = controllers.Fingers.grip
    controllers.Fingers.grip = lambda self: self.set(self.scene.config["fingers"]["close"])
    try:
        yield
    finally:
        controllers.Fingers.grip = original


def _widen_crates(scene, half: float) -> None:
    """Make every crate's colliding box `half` m in half-width (its mass and inertia unchanged)."""
    m = scene.model
    for item in scene.items:
        if item.owner == "robot":
            for g in item.geoms:
                m.geom_size[g, :2] = half
                m.geom_rbound[g] = float(np.linalg.norm(m.geom_size[g]))
    mujoco.mj_forward(m, scene.data)


def run_variant(name: str, seeds: int, level: str) -> dict:
    picks = failed = 0
    statuses: dict[str, int] = {}
    deviation = 0.0
    start = time.perf_counter()
    for seed in range(seeds):
        config = default_scene_config()
        config["randomization"]["level"] = level
        if name == "pyramidal cone":
            config["physics"]["cone"], config["physics"]["impratio"] = "pyramidal", 1.0
        scene = build_office_scene(config, seed)
        if name == "libccd":
            scene.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_NATIVECCD)
        if name == "4.5 cm crates":
            _widen_crates(scene, 0.0225)
        executor = Executor(scene)
        seen = Perception(scene, Ranges.of(config["randomization"]), stream(seed, "perception"))
        for action in ((90, 0), (0, 90), (50, 50)):
            executor.reset()
            if name == "full-force grip":
                with full_force_grip():
                    result = executor.run(robot_plan(scene, action, seen))
            else:
                result = executor.run(robot_plan(scene, action, seen))
            statuses[result.status] = statuses.get(result.status, 0) + 1
            deviation = max(deviation, result.max_deviation)
            for outcome in result.outcomes:
                if outcome.kind == "pick":
                    picks += 1
                    failed += not outcome.success
    return {"variant": name, "picks": picks, "failed": failed, "statuses": statuses,
            "max_deviation_m": deviation, "wall_s": time.perf_counter() - start}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--level", default="nominal")
    args = parser.parse_args(argv)
    for name in ("shipped", "libccd", "full-force grip", "pyramidal cone", "4.5 cm crates"):
        row = run_variant(name, args.seeds, args.level)
        rate = 1 - row["failed"] / row["picks"] if row["picks"] else float("nan")
        print(f"{name:16s} picks {row['picks']:3d}  success {rate:6.1%}  statuses {row['statuses']}  "
              f"max deviation {row['max_deviation_m'] * 1000:.1f} mm  ({row['wall_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
