"""Physics throughput of the office scene: executor steps/s inside whole episodes vs bare mj_step.

Runs each of the three (human, robot) action pairs a few times on one compiled scene without any
logging and prints, for that same model in the same process: the median episode wall time, executor
physics steps per second (physics steps / wall time of Executor.run, so IK and control are charged to
it), raw mj_step steps per second, and their ratio (issue floor: >= 0.5; episode floor: < 5 s).
"""

import argparse
import json
import statistics
import time

from cirl_mujoco.sim.executor import Executor, raw_steps_per_second
from cirl_mujoco.sim.office import human_plan, robot_plan
from cirl_mujoco.sim.scene import build_scene

PAIRS = [((0, 2), (90, 0)), ((1, 1), (50, 50)), ((2, 0), (0, 90))]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", help="also write the figures here")
    args = parser.parse_args()

    executor = Executor(build_scene())
    walls, steps, run_wall, statuses = [], 0, 0.0, []
    for _ in range(args.repeats):
        for human, robot in PAIRS:
            executor.reset()
            start = time.perf_counter()
            results = [
                executor.run(human_plan(executor.scene, human)),
                executor.run(robot_plan(executor.scene, robot)),
            ]
            walls.append(time.perf_counter() - start)
            steps += sum(r.steps for r in results)
            run_wall += sum(r.wall_seconds for r in results)
            statuses += [r.status for r in results]
    executor.reset()
    raw = statistics.median(raw_steps_per_second(executor.scene, steps=4000) for _ in range(3))
    figures = {
        "episode_wall_s": statistics.median(walls),
        "executor_steps_per_s": steps / run_wall,
        "raw_steps_per_s": raw,
        "executor_to_raw": steps / run_wall / raw,
        "episodes": len(walls),
        "all_ok": all(s == "ok" for s in statuses),
        "timestep": executor.scene.model.opt.timestep,
    }
    for key, value in figures.items():
        print(f"{key:>22}: {value:.4g}" if isinstance(value, float) else f"{key:>22}: {value}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(figures, fh, indent=2)


if __name__ == "__main__":
    main()
